// A Cosserat rod's surface for drawing: a tube skinned by the nodes' motors (private to the
// renderer).
#pragma once

#include <array>
#include <vector>

#include "cgarods/rod/cosserat.h"

namespace cgarods::render_detail {

/// The rod's tube as triangles, 9 floats a vertex (position, normal, colour): a ring around
/// each node in its section's plane (the motor's y and z axes, so the section turns with the
/// node: bending and twist both show), an ellipse of the section's width and height (a circle's
/// diameter), closed by flat caps at the ends. A stripe of `stripe` colour runs along each
/// section's +y side: a twisted rod shows it as a helix.
std::vector<float> cosseratTube(const CosseratRod& rod, const std::array<float, 3>& colour, const std::array<float, 3>& stripe);

}  // namespace cgarods::render_detail
