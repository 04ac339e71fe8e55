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
//   - surface nodes of one rod, and points along its surface edges, inside another rod's closed
//     surface;
//   - the obstacles outside Bullet (an FclEnvironment) registered with the rods' RodSystem, by
//     their own RodObstacles::deepestOverlap, the same measures with their back-end's queries.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <string>

#include "cgarods/bullet/config.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

class RodBody;
class CosseratBody;

/// The deepest overlap found, and where.
struct Penetration {
    double depth = 0;  ///< m, >= 0 (0: nothing overlaps)
    const RodBody* rod = nullptr;
    const CosseratBody* cosserat = nullptr;  ///< or the Cosserat rod
    const btCollisionObject* object = nullptr;  ///< the body (or the other rod)
    const void* obstacle = nullptr;             ///< or an obstacle's key (RodContact::obstacle)
    btVector3 point{0, 0, 0};                  ///< world, m
    /// "rod node inside body", "rod surface across body", "body inside rod", "rod inside rod";
    /// with an obstacle, the same with "obstacle" for "body".
    std::string kind;
};

class RodSystem;

/// The deepest overlap of any rod in the world with anything it may collide with: its objects and,
/// in a RodDynamicsWorld, its rod system's obstacles.
Penetration measurePenetration(const btCollisionWorld& world);
/// The deepest overlap of one rod with anything in the world it may collide with (as above).
Penetration measurePenetration(const btCollisionWorld& world, const RodBody& rod);
/// The same with the obstacles of `rods` (the RodSystem of a RodAction on a plain world).
Penetration measurePenetration(const btCollisionWorld& world, const RodSystem& rods);
Penetration measurePenetration(const btCollisionWorld& world, const RodSystem& rods, const RodBody& rod);
/// The deepest overlap of a Cosserat rod with the objects it may touch: each segment's capsule
/// along its chord against their shapes by GJK/EPA (triangles of meshes, a plane by the
/// capsule's ends). Included in measurePenetration(world).
Penetration measurePenetration(const btCollisionWorld& world, const CosseratBody& rod);
/// The least distance between the rod's surface and an object, m (negative: they overlap that
/// deep): the gap a resting rod leaves. Convex shapes by GJK against every surface triangle,
/// planes by the nodes' distance, meshes and heightfields by the nodes' distance to the nearest
/// triangle; another rod by GJK between the two rods' triangles (0 where they overlap).
/// INFINITY when they are farther apart than the rod's extent.
double surfaceGap(const RodBody& rod, const btCollisionObject& object);

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
