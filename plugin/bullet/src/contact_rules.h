// The rods' contact rules and geometry shared by the world's stages (private to the plugin):
// which objects are fixed and how fast they move, the nearest point of a surface triangle, and
// the rules of rod_body.h's contacts (their memory from one substep to the next, depth
// continuity, the held force, a node's damping). The collision detection that finds contacts is
// rod_collision.cpp, the stages that step them rod_world.cpp.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <array>
#include <functional>
#include <vector>

#include "cgarods/bullet/rod_body.h"
#include "contact_cache.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {
namespace detail {

/// Static and not kinematic (Bullet keeps CF_STATIC_OBJECT on a mass-0 body made kinematic).
bool isFixed(const btCollisionObject* object);
/// Fastest point of a rigid body (linear speed plus spin times its bounding radius), m/s.
double bodySpeed(const btCollisionObject* object);

/// The point of a rod's surface triangle nearest to x, its barycentric weights, the distance
/// (negative behind the triangle) and the contact normal.
struct SurfacePoint {
    cga::Vec3 point, normal;
    std::array<double, 3> weights;
    double distance;  // negative behind the triangle
};
SurfacePoint closestOnTriangle(const Rod& rod, const SurfaceTriangle& tri, const cga::Vec3& x);

/// A rod-rod contact of an edge against a face (PendingContact::edgeCrossing), where it is now:
/// the edge's point and the face's (each rod's triangle by its weights), the face's unit outward
/// normal, and the edge point's height above the face (negative inside), m.
struct EdgeCrossing {
    cga::Vec3 onEdge, onFace, normal;
    double height;
};
EdgeCrossing edgeCrossing(const RodBody& rod, const PendingContact& p);

/// The key of a contact's memory and friction anchor (see ContactMemory).
int memoryKey(const RodBody& rod, const PendingContact& p);
/// Depth continuity: the forgiven depth and the held force of a new coupling from its memory;
/// `objectPose` is the body's pose as the rods see it (RodSystem::seenTransform).
void forgiveNewGeometry(const RodBody& rod, const RodContactState& state, const PendingContact& p, NodeCoupling& c,
                        const btTransform& objectPose);
/// Remembers a contact's true plane, what it still forgives and the force it holds.
void rememberContact(const RodBody& rod, RodContactState& state, const PendingContact& p, const NodeCoupling& c,
                     double dt);
/// Rod-rod contacts on a node together no harder than eight times the rod's contact hardness: each
/// node's factor on its rod-rod contacts' hardness (1 where they are within it).
void nodeHardnessScales(const RodBody& rod, const std::vector<NodeCoupling>& couplings, std::vector<double>& scales);
/// Scales each rod-rod contact's hardness by the least factor of the nodes of both rods it acts
/// on (its damping by the root: the same ratio), so that its action and reaction stay equal.
void limitRodRodHardness(std::vector<NodeCoupling>& couplings, const std::vector<double>& scales,
                         const std::function<const std::vector<double>*(const Rod*)>& otherScales);
/// A node's contacts together damped no more than twice critical: each node's factor on its
/// contacts' damping (1 where they are within it).
void nodeDampingScales(const RodBody& rod, const std::vector<NodeCoupling>& couplings, std::vector<double>& scales);
/// Scales each contact's damping by the least factor of the nodes it acts on; a rod-rod
/// contact's by the other rod's nodes' too (`otherScales`: that rod's factors, or null), so that
/// its action and its reaction stay equal.
void limitNodeDamping(std::vector<NodeCoupling>& couplings, const std::vector<double>& scales,
                      const std::function<const std::vector<double>*(const Rod*)>& otherScales);
/// The effective lever of a coupling on its body, 1/kg.
double bodyWeight(const CouplingBody& b, const cga::Vec3& point);

}  // namespace detail
}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
