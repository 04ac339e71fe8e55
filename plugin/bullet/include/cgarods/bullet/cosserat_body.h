// A Cosserat rod (cgarods/rod/cosserat.h) as a Bullet body: a btCollisionObject of its own
// (CO_USER_TYPE, with its own upcast) whose shape is a compound of one capsule per segment (a
// box for a rectangular section) that follows the rod: Bullet's rayTest, convexSweepTest,
// contactTest and debug drawing see the rod through it, and its AABB is the broadphase's.
//
//     cgarods::CosseratSettings s;  s.segments = 20;  s.section = CosseratSection::circle(0.012);
//     cgarods::CosseratBody cable(cgarods::CosseratRod::between(a, b, s));
//     cable.rod().clamp(0);
//     cable.attach(cable.rod().nodeCount() - 1, box);   // a box hanging from its end
//     world.addCosserat(&cable);                         // a RodDynamicsWorld
//
// Stepping: one implicit step of the rod per Bullet substep (CosseratIntegrator::Implicit: stable
// at 1/60 s for any stiffness), with its contacts and holds inside the step's Newton solve
// (cgarods/rod/cosserat_couplings.h), before Bullet's rigid solve of the same substep.
//
// Contact: spheres of the section's radius along the segments' chords, no further apart than
// the radius (a gap of at most 13% of the radius between them), each asked of Bullet's
// closest-point algorithms against every object whose AABB the broadphase finds near the rod (any
// Bullet shape: plane, box, sphere, capsule, convex hull, compound, triangle mesh, heightfield).
// A contact is a penalty spring (contactStiffness(), damped at contactDampingRatio() of critical
// for the sphere's share of the rod's mass) in series with the touched body's compliance at the
// point: its reply there to the push of all its contacts pressing in that substep (the Schur
// complement of its mass and inertia, each contact taken to push as hard), so a light body on a
// stiff rod or a heavy one on a soft rod needs no small steps. A body that Bullet has resting
// against the push (a box on the ground pressed from above) does not yield: Bullet's solve of
// the substep passes the push on. A contact found again carries its force (an augmented
// Lagrangian: half of k times the depth measured at each substep's start is added), so a
// resting load sits at the surface. Friction is Coulomb's with Bullet's combined friction of
// the two objects, the body's tangential reply in series. The touched body gets the opposite
// impulse at the contact point, so momentum passes exactly. A rod at rest sleeps
// (setSleepingThreshold). An attachment is a stiff spring in
// series with the body's whole 6 x 6 compliance at the point (a weld's torque and force
// coupled through the lever).
//
// Cosserat rods collide with each other: each sphere of one against the other's chords, the rod
// added later taking the pair's contacts in its step against where the earlier one has just
// stepped to, the earlier one given the opposite impulses at its next substep (staggered).
//
// Limits (issue 16, in progress): a rectangular section collides as spheres of half its smaller
// side; Cosserat rods do not collide with tetrahedral rods or FCL obstacles yet (the pairs are
// skipped), nor with themselves; the rods step on one thread; a rod attached to or touching a
// body is stepped before the body's solve and sees its other constraints only as "supported"
// (above). Every rod steps against the bodies' velocities of the substep's start; the bodies get
// all the rods' impulses after the last one.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "cgarods/bullet/config.h"
#include "cgarods/rod/cosserat.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

/// A node of a Cosserat rod held to a rigid body (two-way): its location at a point of the
/// body, and with `orientation` its section's frame to the body's frame.
struct CosseratAttachment {
    int node = 0;
    btRigidBody* body = nullptr;
    btTransform local;  ///< the node's motor in the body's frame when attached
    bool orientation = true;
};

/// A contact of the rod found in the last substep (world frame). Transient: do not store.
struct CosseratBodyContact {
    const btCollisionObject* object = nullptr;
    int segment = -1;
    double u = 0;                ///< the point (1 - u) x_s + u x_{s+1} of the segment's chord
    btVector3 pointOnObject{0, 0, 0};
    btVector3 normal{0, 0, 0};   ///< unit, from the object towards the rod
    double gap = 0;              ///< at the substep's start, m (< 0: overlap)
    double force = 0;            ///< normal force at the substep's end, N
    btVector3 impulse{0, 0, 0};  ///< on the rod over the substep, N s (the object got -impulse)
};

class CosseratBody : public btCollisionObject {
public:
    /// Takes the rod (placed and held as the app made it). Throws std::invalid_argument if its
    /// state is not finite.
    explicit CosseratBody(CosseratRod rod);
    ~CosseratBody() override;
    CosseratBody(const CosseratBody&) = delete;
    CosseratBody& operator=(const CosseratBody&) = delete;

    /// The Cosserat body of a collision object, or null (like btRigidBody::upcast).
    static const CosseratBody* upcast(const btCollisionObject* object);
    static CosseratBody* upcast(btCollisionObject* object);

    CosseratRod& rod() { return m_rod; }
    const CosseratRod& rod() const { return m_rod; }

    // --- Contact -----------------------------------------------------------------------------

    /// The contact spheres' radius, m: the section's radius (half the smaller side of a
    /// rectangle).
    double contactRadius() const { return m_radius; }
    /// Each contact sphere's spring, N/m, > 0; 0 (the default) chooses 1000 times the sphere's
    /// share of the rod's mass over the substep squared: for a static obstacle a depth of 1e-3
    /// of what gravity covers in a substep (0.3 um at 1/60 s) before the carried force takes
    /// over, and impacts met by a spring 30 times faster than the substep.
    void setContactStiffness(double k);
    double contactStiffness() const { return m_stiffness; }
    /// Damping as a ratio of critical for the sphere's share of the mass, >= 0. Usually 1.
    void setContactDampingRatio(double ratio);
    double contactDampingRatio() const { return m_dampingRatio; }
    /// Contacts of the last substep.
    const std::vector<CosseratBodyContact>& contacts() const { return m_contacts; }

    // --- Attachments --------------------------------------------------------------------------

    /// Holds a node to a rigid body where it is now relative to it, two-way: its location, and
    /// with `orientation` its section's frame (a weld; without it, a ball joint). The rod and the
    /// body then do not collide. Returns the attachment's index. Throws std::invalid_argument on a
    /// bad node or a null body.
    int attach(int node, btRigidBody* body, bool orientation = true);
    /// Removes an attachment (its index stays taken).
    void detach(int attachment);
    /// Detaches everything from `body` (the world calls it when a body leaves).
    void detachAll(const btCollisionObject* body);
    const std::vector<CosseratAttachment>& attachments() const { return m_attachments; }

    // --- Sleeping -----------------------------------------------------------------------------

    /// The rod sleeps (is not stepped, nor its contacts found) after Bullet's deactivation time
    /// (gDeactivationTime, 2 s; never with gDisableDeactivation) with no node faster than this,
    /// m/s, >= 0. Usually 0.01; that is the default. It wakes when an awake dynamic body, a moving
    /// kinematic one or an awake Cosserat rod comes into its box, when a body it is attached to
    /// moves, or when another rod's contact pushes it.
    void setSleepingThreshold(double speed);
    double sleepingThreshold() const { return m_sleepingThreshold; }
    bool isSleeping() const { return m_sleeping; }
    /// Wakes the rod (its still time starts again).
    void wake() {
        m_sleeping = false;
        m_still = 0;
    }

    // --- Gravity -----------------------------------------------------------------------------

    /// The rod's own gravity in place of the world's, m/s^2 (world). Throws if not finite.
    void setGravity(const btVector3& gravity);
    bool hasOwnGravity() const { return m_ownGravity; }

    // --- What the world uses --------------------------------------------------------------

    /// Moves the compound's children to the rod's segments and the AABB to the rod, grown by
    /// `margin` (m).
    void refit(double margin = 0);
    /// The rod's last error (a step that failed: the rod stopped there); empty when fine.
    const std::string& error() const { return m_error; }
    /// Puts the rod back to its state when the body was made and lets it step again.
    void reset();
    /// A collision object's test that Bullet's narrow phase asks: never, for a Cosserat rod, whose
    /// contacts are its own (cosserat_world.cpp); rayTest and contactTest still see its shape.
    bool checkCollideWithOverride(const btCollisionObject* other) const override;

private:
    friend class CosseratSystem;

    CosseratRod m_rod, m_made;
    btCompoundShape m_shape{false, 0};  // no AABB tree: it would be rebuilt at every refit, and a ray walks the children
    std::vector<std::unique_ptr<btConvexShape>> m_children;
    cga::Vec3 m_nodesMin{0, 0, 0}, m_nodesMax{0, 0, 0};  // the nodes' box (boxNodes)
    double m_fastest = 0;                                 // its fastest node's speed, m/s (boxNodes)
    void boxNodes();
    double m_radius = 0, m_stiffness = 0, m_dampingRatio = 1, m_sleepingThreshold = 0.01, m_still = 0;
    bool m_ownGravity = false, m_sleeping = false;
    std::vector<CosseratAttachment> m_attachments;
    std::vector<CosseratBodyContact> m_contacts;
    // The carried force of each contact (object, sphere) of the last substep.
    struct Carried {
        const btCollisionObject* object;
        int sphere;
        double force;
        static bool before(const Carried& a, const Carried& b) {
            return a.object != b.object ? std::less<const btCollisionObject*>()(a.object, b.object) : a.sphere < b.sphere;
        }
    };
    std::vector<Carried> m_carried;
    // Other rods' contact impulses on this rod's nodes, given at its next substep's start.
    std::vector<std::pair<int, cga::Vec3>> m_pending;
    std::string m_error;
};

/// The Cosserat rods of one Bullet world (used by RodDynamicsWorld and RodAction).
class CosseratSystem {
public:
    explicit CosseratSystem(btCollisionWorld* world);
    ~CosseratSystem();
    CosseratSystem(const CosseratSystem&) = delete;
    CosseratSystem& operator=(const CosseratSystem&) = delete;
    void addRod(CosseratBody* rod);
    void removeRod(CosseratBody* rod);
    /// Forgets an object leaving the world (attachments to it, carried contact forces).
    void objectRemoved(const btCollisionObject* object);
    const std::vector<CosseratBody*>& rods() const { return m_rods; }
    /// Steps every rod over dt (contacts found now, holds, one implicit step each) and gives
    /// the bodies they touch or hold their impulses.
    void step(double dt, const btVector3& gravity);
    /// Messages of rods that stopped during the last step (also in CosseratBody::error()).
    const std::vector<std::string>& errors() const { return m_errors; }
    /// Steps the rods that touch no other Cosserat rod in a substep on this many threads (1, the
    /// default: the calling thread; 0: one per hardware thread), then the others one after
    /// another in their order; the bodies' impulses, the rods' pushes on each other and their
    /// AABBs after, in the rods' order: the same bits for any number of threads. Throws
    /// std::invalid_argument below 0.
    void setThreads(int threads);
    int threads() const;

private:
    struct Found;
    void collide(CosseratBody& rod, double dt, std::vector<Found>& found);
    void collideObject(CosseratBody& rod, btCollisionObject* object, double dt, std::vector<Found>& found);
    void collideRods(CosseratBody& a, CosseratBody& b, double dt, std::vector<Found>& found) const;
    static btVector3 otherRodVelocity(const Found& f);
    static void pushOtherRod(const Found& f, const btVector3& J);
    static void applyPending(CosseratBody& rod);
    bool wakes(const CosseratBody& rod) const;
    static void settle(CosseratBody& rod, double dt);
    void contactReplies(std::vector<std::vector<Found>>& found, double dt) const;
    static double carriedForce(const CosseratBody& rod, const Found& f);
    CosseratContact contactOf(const CosseratBody& rod, const Found& f, double dt) const;
    CosseratHold holdOf(const CosseratBody& rod, const CosseratAttachment& a, double dt, int share, btVector3& lever) const;
    // What one rod's step gives the others and the bodies, kept until every rod has stepped.
    struct BodyImpulse {
        btRigidBody* body;
        btVector3 linear, at, angular;
    };
    struct RodOutcome {
        std::vector<BodyImpulse> impulses;
        std::vector<std::pair<const Found*, btVector3>> pushes;  // on other Cosserat rods
        std::string error;
    };
    // Touches nothing but the rod and `out` (CosseratSystem::step may call it on many threads).
    void stepRod(CosseratBody& rod, double dt, const btVector3& gravity, const std::vector<Found>& found,
                 const std::unordered_map<const btCollisionObject*, int>& shares, RodOutcome& out) const;
    void stepRods(double dt, const btVector3& gravity, const std::vector<std::vector<Found>>& found,
                  const std::unordered_map<const btCollisionObject*, int>& shares, std::vector<RodOutcome>& outcomes);

    btCollisionWorld* m_world;
    std::vector<CosseratBody*> m_rods;
    std::vector<std::string> m_errors;
    struct Pool;
    std::unique_ptr<Pool> m_pool;
};

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
