// A rod as a Bullet body: a btCollisionObject of its own internal type (CO_USER_TYPE, with its
// own upcast, as btSoftBody and btRigidBody have), carrying a cgarods::Rod, a bounding-sphere tree
// over its surface and a collision shape whose AABB follows the rod.
//
// Add it to a RodDynamicsWorld (or a RodAction) like a soft body to a btSoftRigidDynamicsWorld:
//
//     auto settings = std::make_shared<cgarods::RodSettings>(mesh, material);
//     cgarods::RodBody rod(settings, placement);
//     world.addRod(&rod);
//
// The body owns its rod and its shape; the app owns the body and removes it from the world
// before deleting it (removeCollisionObject or removeRod), as with any Bullet object.
//
// Contact: the rod's ContactSettings::hardness (N/m per node) is set, when the body is made, to
// m_min omega_max^2 / 2 (m_min the lightest node, omega_max the rod's highest frequency): half as
// hard as the rod's own stiffest mode, which shortens the rod's stable step by 18% at most while
// it touches something (contacts with a light body are softer still: RodSystem scales them so
// that together they stay within a tenth of omega_max^2). Damping is contactDampingRatio() of critical for each node; friction is
// Bullet's combined friction of the two objects, as its manifolds take it: gCalculateCombinedFrictionCallback
// (btManifoldResult.h; by default the product of their getFriction(), 0.5 each by default,
// clamped to 10).
//
// Settings in a world (none is overwritten in silence; each is honoured or refused):
// - ContactSettings::hardness: honoured. The body sets the default above when it is made; a
//   hardness set afterwards with rod().setContact(...) is what all the rod's contacts use.
// - ContactSettings::damping, ::friction, ::threshold: refused. In a world, contact damping is
//   setContactDampingRatio(), friction Bullet's (setFriction and the combined-friction callback),
//   the contact's reach setContactRadius(): one setting each, as Bullet users know them. These
//   three must stay as the body made them (1 N s/m, 0.5, 0); a rod whose values differ is refused
//   with std::invalid_argument naming the field, by addRod and by every substep (stepSimulation
//   throws before the rods step). Limitation: a rod's own planes (Rod::addPlane) in a world
//   therefore use those values too; use a btStaticPlaneShape instead.
// - Gravity: the world's, as for a btRigidBody, until the rod has its own: setGravity() below, or
//   rod().setGravity(g) with g other than what the world last gave it (noticed at the next
//   substep; the same value cannot be told apart, use setGravity() for that). Its own is then
//   kept: later changes of the world's gravity do not reach it.
// - The world transform: a rod's nodes are in world coordinates and its transform is always the
//   identity. setWorldTransform() throws std::invalid_argument for any other; one set through a
//   btCollisionObject pointer (Bullet's setWorldTransform is not virtual) is refused at the next
//   substep the same way. Place a rod when it is made (the placement), or move its nodes with
//   rod().applyMotor.
//
// Contact geometry: the rod's surface, both ways. Every surface node is a contact sphere of
// contactRadius() (a skin: the gap the rod rests at, 1% of the section by default), and every
// surface triangle is asked of Bullet's closest-point algorithms too, so a collider's edge or
// corner that comes between nodes presses on the triangle, its force shared by the triangle's
// nodes by their barycentric weights and its reaction on the body at the contact point.
//
// Depth continuity: collision detection re-evaluates the geometry every substep (a box turning
// onto an edge, a node sliding round a corner give a new plane). A contact found deeper than its
// spring ended the last substep, for that reason alone, would hold energy nobody put in; the part
// that is new geometry, not motion (the old plane is kept in the body's frame, so a body that
// moves into the rod is resisted in full), is forgiven at first and recedes at
// penetrationRecoverySpeed(): the plane comes back to the true surface like a wall moving at that
// speed. A rod spawned inside a body is pushed out the same way.
//
// Resting on the surface: a contact found again holds the force it carried (an augmented
// Lagrangian: each substep adds half of k times the depth its spring ended with), so a steady
// load, a heavy box on a soft rod, rests with the spring nearly relaxed: at the surface, whatever
// the hardness that the rod's stable step allows.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cgarods/bullet/config.h"
#include "cgarods/rod/rod.h"
#include "cgarods/rod/sphere_tree.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

class RodBody;

/// The collision shape of a rod body: concave (CUSTOM_CONCAVE_SHAPE_TYPE), its AABB the rod's
/// present bounds (grown by the contact radius and the substep's look-ahead), its triangles the
/// rod's surface. Bullet's rayTest, convexSweepTest (so CCD) and debug drawing go through
/// processAllTriangles; contact goes through the rod's collision algorithm (RodDynamicsWorld).
class RodShape : public btConcaveShape {
public:
    explicit RodShape(const RodBody& body);
    /// The rod's bounds, in world coordinates: a rod body's transform is always the identity.
    void getAabb(const btTransform& t, btVector3& aabbMin, btVector3& aabbMax) const override;
    /// The surface triangles whose tree leaves overlap the box (world coordinates).
    void processAllTriangles(btTriangleCallback* callback, const btVector3& aabbMin,
                             const btVector3& aabbMax) const override;
    /// Only (1, 1, 1): a rod is scaled through its mesh.
    void setLocalScaling(const btVector3& scaling) override;
    const btVector3& getLocalScaling() const override { return m_scaling; }
    /// A rod's mass lives in its nodes; the shape has none.
    void calculateLocalInertia(btScalar mass, btVector3& inertia) const override;
    const char* getName() const override { return "cgarods::RodShape"; }

private:
    const RodBody& m_body;
    btVector3 m_scaling{1, 1, 1};
};

/// A node set held to a rigid body (two-way: the body feels the rod) or to fixed points, by
/// stiff springs evaluated at the rod's own step.
struct RodAttachment {
    std::vector<int> nodes;
    btRigidBody* body = nullptr;        ///< null: held at fixed world points
    std::vector<btVector3> localPoints; ///< in the body's frame (world when body is null)
    double stiffness = 0;               ///< N/m per node
    double damping = -1;                ///< N s/m per node; < 0: critical for each node
};

/// A contact of a rod node found in the last substep (world frame). Transient: do not store.
struct RodContact {
    const btCollisionObject* object = nullptr;  ///< what the node touched (a RodBody for rod-rod)
    const void* obstacle = nullptr;             ///< or, outside Bullet, the obstacle (RodObstacles)
    int node = -1;
    /// A contact on a surface triangle between nodes (sphereTree().triangles()), or -1 for the
    /// node's own; `node` is then the triangle's first.
    int triangle = -1;
    /// The rod's nodes that share the contact and their weights (the node alone: {node, -1, -1},
    /// {1, 0, 0}); the contact point on the rod is sum weights[k] x[nodes[k]].
    std::array<int, 3> nodes{-1, -1, -1};
    std::array<double, 3> weights{1, 0, 0};
    btVector3 pointOnObject{0, 0, 0};  ///< at the substep start
    btVector3 normal{0, 0, 0};         ///< unit, from the object towards the node
    double penetration = 0;            ///< deepest during the substep, m (> 0: touching)
    btVector3 impulse{0, 0, 0};        ///< on the node over the substep, N s (the object gets -impulse)
};

class RodBody : public btCollisionObject {
public:
    /// A rod at rest in its mesh's shape placed by `placement` (its rest shape too). Throws
    /// std::invalid_argument on null settings or a non-finite placement.
    explicit RodBody(std::shared_ptr<const RodSettings> settings,
                     const btTransform& placement = btTransform::getIdentity());
    ~RodBody() override;
    RodBody(const RodBody&) = delete;
    RodBody& operator=(const RodBody&) = delete;

    /// The rod body of a collision object, or null (like btRigidBody::upcast).
    static const RodBody* upcast(const btCollisionObject* object);
    static RodBody* upcast(btCollisionObject* object);

    /// The simulated rod: positions, loads, pins, drives, diagnostics.
    Rod& rod() { return *m_rod; }
    const Rod& rod() const { return *m_rod; }

    // --- Contact -----------------------------------------------------------------------------

    /// Radius of each surface node's contact sphere and the skin of the surface triangles, m,
    /// > 0: the rod rests this far from what it lies on (less the contact's compression).
    /// Usually 1% of the section, at most 0.5 mm; that is the default.
    void setContactRadius(double radius);
    double contactRadius() const { return m_contactRadius; }
    /// The rod's section: the smallest extent of its rest mesh, m.
    double section() const { return m_section; }
    /// Damping of each node's contact as a ratio of critical, 2 ratio sqrt(k m_node) with k the
    /// rod's contact hardness (Rod::contact()), >= 0. Usually 1 (no bounce, like Bullet's
    /// default restitution 0); that is the default.
    void setContactDampingRatio(double ratio);
    double contactDampingRatio() const { return m_dampingRatio; }
    /// The speed at which a forgiven depth recedes (see the top of this file), m/s, > 0. Usually
    /// 0.5; that is the default.
    void setPenetrationRecoverySpeed(double speed);
    double penetrationRecoverySpeed() const { return m_recoverySpeed; }
    /// Contact with the rod itself (surface nodes whose rest distance exceeds
    /// selfContactExclusion()). Off by default.
    void setSelfCollision(bool on) { m_selfCollision = on; }
    bool selfCollision() const { return m_selfCollision; }
    /// Rest distance below which two nodes of this rod never touch each other, m.
    double selfContactExclusion() const { return m_selfExclusion; }
    /// Contacts of the last substep (all colliders, the rod itself included). Transient.
    const std::vector<RodContact>& contacts() const { return m_contacts; }

    // --- Gravity and placement in a world (see the top of this file) ---------------------------

    /// The rod's own gravity, m/s^2 (world), in place of the world's from now on (as
    /// btRigidBody::setGravity); zero makes it weightless. Throws std::invalid_argument if not finite.
    void setGravity(const btVector3& gravity);
    /// True when the rod falls with its own gravity rather than the world's.
    bool hasOwnGravity() const { return m_ownGravity; }
    /// Only the identity: hides btCollisionObject::setWorldTransform, which would not move the
    /// rod. Throws std::invalid_argument for any other transform.
    void setWorldTransform(const btTransform& transform);

    // --- Attachments --------------------------------------------------------------------------

    /// Holds nodes to a rigid body where they are now relative to it (two-way), or with a null
    /// body to where they are now in the world. stiffness in N/m per node (0: the rod's contact
    /// hardness), damping in N s/m per node (< 0: critical for each node's mass). With
    /// disableCollision (usually), the rod and the body do not collide, as with Bullet's
    /// disableCollisionsBetweenLinkedBodies. Returns the attachment's index. Throws
    /// std::invalid_argument on a bad node or value, naming it.
    int attach(const std::vector<int>& nodes, btRigidBody* body, double stiffness = 0, double damping = -1,
               bool disableCollision = true);
    /// Removes an attachment (its index stays taken).
    void detach(int attachment);
    /// Detaches everything from `body` (the world calls it when a body leaves; the world's
    /// contact state forgets the body too).
    void detachAll(const void* body);
    const std::vector<RodAttachment>& attachments() const { return m_attachments; }

    // --- Sleeping -----------------------------------------------------------------------------

    /// The rod wants to sleep after Bullet's deactivation time (gDeactivationTime, 2 s) with no
    /// node faster than this, m/s, >= 0. Usually 0.01; that is the default.
    void setSleepingThreshold(double speed);
    double sleepingThreshold() const { return m_sleepingThreshold; }

    // --- What the world uses --------------------------------------------------------------

    /// The sphere tree over the surface, refit by refit().
    const SphereTree& sphereTree() const { return m_tree; }
    /// Refits the sphere tree and the AABB to the nodes; the AABB is grown by the contact radius
    /// and by what the rod's fastest node and a body at `otherSpeed` (m/s) cover in dt (s).
    void refit(double dt = 0, double otherSpeed = 0);
    const btVector3& aabbMin() const { return m_aabbMin; }
    const btVector3& aabbMax() const { return m_aabbMax; }
    /// Largest node speed at the last refit, m/s.
    double maxNodeSpeed() const { return m_maxSpeed; }

    /// Throws std::invalid_argument, naming the field, when a setting that a world controls was
    /// changed (the top of this file): ContactSettings damping, friction or threshold, or the
    /// world transform. Called by addRod and every substep.
    void checkWorldSettings() const;
    /// Gives the rod the world's gravity (m/s^2) unless it has its own (noticing a
    /// rod().setGravity since the last call). Called every substep.
    void takeWorldGravity(const btVector3& gravity);
    /// The world's record of the last error of this rod (empty when fine).
    const std::string& error() const { return m_rod->error(); }

private:
    friend class RodSystem;  // writes contacts() after each substep

    std::unique_ptr<Rod> m_rod;
    RodShape m_shape;
    SphereTree m_tree;
    btVector3 m_aabbMin{0, 0, 0}, m_aabbMax{0, 0, 0};
    double m_contactRadius = 0, m_section = 0, m_selfExclusion = 0, m_sleepingThreshold = 0.01, m_maxSpeed = 0;
    double m_dampingRatio = 1.0, m_recoverySpeed = 0.5;
    bool m_selfCollision = false;
    ContactSettings m_madeContact;          // as the body set it: checkWorldSettings
    cga::Vec3 m_worldGravity{0, 0, 0};      // what the world last gave the rod (its own before)
    bool m_ownGravity = false;
    std::vector<RodAttachment> m_attachments;
    std::vector<RodContact> m_contacts;
};

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
