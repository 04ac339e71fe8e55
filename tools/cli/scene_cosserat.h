// A scene's Cosserat rod ("model": "cosserat" in rods[], demos/README.md): read and checked in
// full, every error naming its JSON path, before the rod is made.
#pragma once

#include <functional>
#include <memory>

#include "cgarods/bullet/cosserat_body.h"
#include "scene_json.h"

namespace cgarods::scene {

/// The rod of entry `r` (its "model" already read). `body` finds a body by the name at a node
/// (or fails naming it). Throws SceneError.
std::unique_ptr<CosseratBody> readCosseratRod(const reading::Node& r, const std::function<btRigidBody*(const reading::Node&)>& body);

}  // namespace cgarods::scene
