// What the rods' contacts carry between collision detection and the rods' step, and from one
// substep to the next (private to the plugin): owned by the RodSystem, one state a rod. The rules
// that read and write it are contact_rules.cpp; rod_body.h says what they do for a user.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <array>
#include <map>
#include <unordered_map>
#include <utility>
#include <vector>

#include "cgarods/bullet/config.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

class RodBody;

namespace detail {

/// A contact plane: point and normal in the object's frame (the world for an obstacle).
struct ContactPlane {
    btVector3 localPoint, localNormal;
};

/// A contact found by collision detection, waiting for the next rod step: point and normal in
/// the object's frame at detection (so a body that moves before the rods step, as with RodAction,
/// keeps it attached).
struct PendingContact {
    const btCollisionObject* object;    // null for an obstacle outside Bullet
    int node;
    btVector3 localPoint, localNormal;  // normal towards the node; world for an obstacle
    // Rod-rod: `node` against surface triangle `otherTriangle` of `otherRod`; or, with
    // otherNode >= 0, the reaction of otherRod's node `otherNode` on this rod's triangle
    // `otherTriangle` (`triangle` too, `node` its first corner), at the node's nearest point.
    const RodBody* otherRod;
    int otherTriangle;
    int otherNode;
    // An obstacle outside Bullet (RodObstacles): its key, its velocity at the point (world,
    // m/s, held over the substep).
    const void* obstacle = nullptr;
    btVector3 velocity{0, 0, 0};
    // An obstacle's Coulomb coefficient; or, with customFriction, the contact's own, which a
    // gContactAddedCallback set (otherwise a Bullet object's is its combined friction,
    // gCalculateCombinedFrictionCallback, taken when the couplings are built).
    double friction = 0;
    bool customFriction = false;
    ContactPlane obstaclePlane{};  // in the obstacle's frame, for keepContactPlane
    bool mainPlane = false;        // the node's first contact with this object
    // A point of surface triangle `triangle` (its nodes by `weights`; `node` its first) rather
    // than the node alone.
    int triangle = -1;
    std::array<double, 3> weights{1, 0, 0};
    // The body's point is a polyhedron's corner or a point of its edge pressing into the
    // triangle's face: its normal follows the face as it turns (NodeCoupling::followsFace).
    bool sharp = false;
    // Rod-rod, face against face: a point of a surface edge of one rod where it crosses a
    // triangle of the other between their nodes (rod_rod_collision.cpp).
    // This rod's point is `triangle` by `weights`, the other's `otherTriangle` by `otherWeights`.
    // The edge is this rod's (the normal the other's face's) unless `edgeOnOther`: then this
    // rod's triangle is the face and the contact is the reaction on it.
    bool edgeCrossing = false, edgeOnOther = false;
    std::array<double, 3> otherWeights{0, 0, 0};
};

/// What each contact (an object and a node, or nodeCount() + a node for the triangle contacts
/// nearest that node) ended the last substep with: its true plane in the object's frame (the
/// world for an obstacle, moved with it), the depth still forgiven and the force it holds
/// (rod_body.h, "Depth continuity" and "Resting on the surface").
struct ContactMemory {
    struct Plane {
        btVector3 localPoint, localNormal;
        double offset;    // m
        double pressure;  // N: the normal force the contact holds into the next substep
        int triangle;     // the surface triangle of a contact between nodes, or -1
    };
    Plane planes[4];  // one per distinct normal, as the contacts are found
    int count = 0;
};

using ContactKey = std::pair<const void*, int>;  // an object (or obstacle key) and a node

/// One rod's contact state.
struct RodContactState {
    std::vector<PendingContact> pending;
    /// Friction anchors kept from one substep to the next, in the object's frame.
    std::map<ContactKey, btVector3> anchors;
    /// The main contact plane each touching node had in the last substep (keepContactPlane).
    std::map<ContactKey, ContactPlane> planes;
    std::map<ContactKey, ContactMemory> memory;
    /// How far beyond their spheres the remembered contacts' held forces reach (pressure / k,
    /// the largest), m: collision detection looks that much further.
    double pressureReach = 0;

    /// Replaces a node's new main contact plane (point, normal in the frame where the object is
    /// still) by its last one when they differ only by round-off (5% of the contact radius or
    /// 0.1 mm, 1.8 degrees), so that a resting rod does not jitter (float Bullet's GJK wanders by
    /// 0.1 mm).
    void keepContactPlane(const void* object, int node, double contactRadius, btVector3& point, btVector3& normal) const;
    /// Forgets what refers to an object (or an obstacle's key) leaving the world.
    void forget(const void* object);
    /// Whether this is the first detection of the pair with `object` (a Bullet object or another
    /// rod) since the pending contacts were last cleared; a second one (an app's own
    /// performDiscreteCollisionDetection) must replace the first's contacts, not add to them.
    bool firstDetection(const void* object) {
        if (std::find(detected.begin(), detected.end(), object) != detected.end()) return false;
        detected.push_back(object);
        return true;
    }
    /// Forgets the pending contacts (a step's once consumed).
    void clearPending() {
        pending.clear();
        detected.clear();
    }
    std::vector<const void*> detected;  // the pairs detected since the last clearPending
};

/// The contact state of every rod of a RodSystem.
class ContactCache {
public:
    /// The rod's state, made empty on first use. References stay valid until erase(rod).
    RodContactState& of(const RodBody& rod) { return m_rods[&rod]; }
    void erase(const RodBody& rod) { m_rods.erase(&rod); }
    /// Every rod forgets what refers to `object`.
    void forget(const void* object) {
        for (auto& [rod, state] : m_rods) state.forget(object);
    }

private:
    std::unordered_map<const RodBody*, RodContactState> m_rods;
};

}  // namespace detail
}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
