// How deep rods and the things they touch overlap, measured from the geometry alone: node
// positions, surface triangles, body shapes and transforms. It does not look at the contacts the
// rods' collision detection found, so it is the figure a user would measure from the frames: a
// contact that was missed, forgiven or resting deep still counts.
//
// Both ways, for every rod and every object that may collide with it (Bullet's filtering and
// ignore lists honoured):
//   - rod surface nodes inside a body (the signed distance of Bullet's GJK/EPA for convex shapes,
//     the plane's for planes, the nearest triangle's side for meshes and heightfields);
//   - rod surface triangles across a convex body (GJK/EPA penetration of the triangle and the
//     body: an edge or corner between nodes);
//   - body corners (polyhedral vertices), mesh vertices and points along mesh edges inside the
//     rod's closed surface (generalized winding number), as deep as their distance to it;
//   - surface nodes of one rod inside another rod's closed surface.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <string>

#include "cgarods/bullet/config.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

class RodBody;

/// The deepest overlap found, and where.
struct Penetration {
    double depth = 0;  ///< m, >= 0 (0: nothing overlaps)
    const RodBody* rod = nullptr;
    const btCollisionObject* object = nullptr;  ///< the body (or the other rod)
    btVector3 point{0, 0, 0};                  ///< world, m
    /// "rod node inside body", "rod surface across body", "body inside rod", "rod inside rod".
    std::string kind;
};

/// The deepest overlap of any rod in the world with anything it may collide with.
Penetration measurePenetration(const btCollisionWorld& world);
/// The deepest overlap of one rod with anything in the world it may collide with.
Penetration measurePenetration(const btCollisionWorld& world, const RodBody& rod);
/// The least distance between the rod's surface and an object, m (negative: they overlap that
/// deep): the gap a resting rod leaves. Convex shapes by GJK against every surface triangle,
/// planes by the nodes' distance, meshes and heightfields by the nodes' distance to the nearest
/// triangle. INFINITY when they are farther apart than the rod's extent.
double surfaceGap(const RodBody& rod, const btCollisionObject& object);

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
