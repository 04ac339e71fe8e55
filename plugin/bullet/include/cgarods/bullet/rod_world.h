// Rods in a Bullet world.
//
// RodDynamicsWorld is a btDiscreteDynamicsWorld, as Bullet's btSoftRigidDynamicsWorld is: make it
// with the usual dispatcher, broadphase, solver and configuration, add rigid bodies and rods, call
// stepSimulation(dt, maxSubSteps, fixedTimeStep). In every fixed internal substep:
//   1. Bullet integrates the rigid bodies' velocities (gravity, forces);
//   2. collision detection: the broadphase pairs each rod's AABB with other objects; the rod's
//      collision algorithm (registered on the dispatcher for CUSTOM_CONCAVE_SHAPE_TYPE) descends
//      the rod's sphere tree against each object and asks Bullet's own closest-point algorithms
//      (sphere against plane, box, convex hull, compound, triangle mesh, heightfield, ...) for
//      every candidate node's contact sphere; rod-rod pairs descend both trees;
//   3. the rods step (several rod steps per substep when their stable step is shorter), their
//      contacts and attachments acting as penalty springs (eq. 20) whose opposite impulse changes
//      the touched rigid bodies' velocities at every rod step;
//   4. Bullet's rigid solve runs with those velocities (the same substep), then integrates.
// Linear and angular momentum pass between a rod and a rigid body exactly (the impulse acts on
// the body along the line of the node's force).
//
// RodAction is the same coupling for an app that keeps its own world class: a btActionInterface
// that steps the rods in updateActions, after that substep's rigid solve and integration. The
// coupling is then staggered: the rods' impulses reach the rigid bodies' solve one substep late.
// Contact points are held in each body's frame, so a body that moved since detection keeps them.
//
// Fast bodies: a contact is found when the node's sphere is within the substep's look-ahead
// (relative speed times the substep) of an object, so a body at speed v against a rod of
// thickness t needs a substep below about t / v, i.e. maxSubSteps and fixedTimeStep chosen so
// (20 m/s against a 2 cm rod: fixedTimeStep 1/1000 s). Bullet's CCD (setCcdMotionThreshold)
// also sweeps against a rod's surface triangles, stopping a body at the rod's surface.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <array>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "cgarods/bullet/config.h"
#include "cgarods/bullet/cosserat_body.h"
#include "cgarods/bullet/rod_body.h"
#include "cgarods/rod/obstacles.h"

class btManifoldResult;

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace detail {
struct ObjectPass;
struct PendingContact;
struct RodContactState;
class ContactCache;
}  // namespace detail

/// The rods of one Bullet world and their coupling with it (used by RodDynamicsWorld and
/// RodAction; an app rarely needs it directly). One per dispatcher: it registers the rods'
/// collision algorithm there, and restores Bullet's own when it goes. Obstacles outside Bullet
/// (cgarods/rod/obstacles.h) are registered here: their contacts get the same response as
/// Bullet's.
class RodSystem : public ObstacleHost {
public:
    /// Registers the rods' collision algorithm on the world's dispatcher (which must be a
    /// btCollisionDispatcher; std::invalid_argument otherwise).
    explicit RodSystem(btCollisionWorld* world);
    ~RodSystem();
    RodSystem(const RodSystem&) = delete;
    RodSystem& operator=(const RodSystem&) = delete;

    /// Adds a rod (it must also be in the collision world).
    void addRod(RodBody* rod);
    void removeRod(RodBody* rod);
    /// Forgets everything that refers to an object leaving the world (attachments, anchors);
    /// also for an obstacle's key.
    void objectRemoved(const void* object) override;
    /// Geometry outside Bullet to collide the rods with (not owned; remove it before it goes).
    void addObstacles(RodObstacles* obstacles) override;
    void removeObstacles(RodObstacles* obstacles) override;
    const std::vector<RodObstacles*>& obstacles() const { return m_obstacles; }
    const std::vector<RodBody*>& rods() const { return m_rods; }

    /// Steps every awake rod over dt with its contacts and attachments, and gives the touched
    /// rigid bodies their impulses. Gravity: the world's.
    void step(btScalar dt, const btVector3& gravity);
    /// Sleeping as Bullet's rigid bodies do (after the world's own update).
    void updateActivation(btScalar dt);
    /// Refits every active rod's sphere tree and AABB for the next collision detection.
    void refit(btScalar dt);

    /// Called by the rods' collision algorithm: finds the contacts of a rod with an object.
    void collide(RodBody& rod, const btCollisionObjectWrapper* other, const btDispatcherInfo& info);
    /// Called by the rods' collision algorithm: contacts between two rods.
    void collideRods(RodBody& a, RodBody& b, const btDispatcherInfo& info);
    /// Called by the rods' collision algorithm for a query (contactTest, contactPairTest): the
    /// pair's touching contacts (closer than result.m_closestPointDistanceThreshold) reported to
    /// `result` as Bullet's algorithms report theirs; nothing of the simulation changes.
    void reportQuery(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                     const btDispatcherInfo& info, btManifoldResult& result);
    /// Asks obstacles outside Bullet for the rod's contacts and queues them as the rod's pending
    /// contacts (waking the rod when a moving obstacle touched it).
    void collideObstacles(RodBody& rod, RodObstacles& obstacles, double dt);

    /// The most rod steps one substep may take: the budget. Rods (a group that shares bodies or
    /// contacts) whose stable steps would need more take one implicit step for the substep
    /// instead (Rod::step with Integrator::Implicit: contacts, couplings and bodies inside its
    /// solve; a coarser, damped solve, not a stopped rod), and go back to their own integrator
    /// when they fit again. Usually 1000; that is the default.
    void setMaxRodSteps(int steps);
    int maxRodSteps() const { return m_maxRodSteps; }
    /// The rod steps of the last substep (the largest over all rods).
    int lastRodSteps() const { return m_lastRodSteps; }
    /// The rods that took the coarser implicit step in the last substep (setMaxRodSteps).
    int lastCoarseRods() const { return m_lastCoarseRods; }
    /// Threads that step the rods: groups of rods that share nothing (no rigid body they touch
    /// or are attached to, no contact with each other) step in parallel on a oneTBB arena of
    /// this many threads. 1, the default, steps on the calling thread only, as Bullet does
    /// without a task scheduler; 0 means one per hardware thread. The results are bit-identical
    /// for any number of threads: each group steps on one thread, its rods in a fixed order.
    void setThreads(int threads);
    int threads() const;
    /// Groups of rods that stepped independently in the last substep.
    int lastGroups() const { return static_cast<int>(m_groups.size()); }
    /// Puts a rod of this world back where it was made and lets it step again, if it had
    /// stopped (Rod::reset): a game's respawn of a failed rod. Its contacts start afresh (their
    /// friction anchors and held forces forgotten, other rods' with it too); it wakes up; its
    /// attachments stay. Call it between steps. Throws std::invalid_argument for a null rod or
    /// one not in this world.
    void reset(RodBody* rod);
    /// Messages of rods that stopped unstable during the last step (also in Rod::error()).
    const std::vector<std::string>& errors() const { return m_errors; }

    btCollisionWorld* world() const { return m_world; }

private:
    // Awake rods that share bodies or touch, stepped together (see groupRods).
    struct RodGroup {
        std::vector<size_t> rods;  // indices into m_rods, in order
        std::vector<int> bodies;   // indices into m_bodies
        int steps = 1;
        double stepSize = 0;
        bool coarse = false;  // one implicit step: its stable steps exceed the budget
        std::vector<std::string> errors;
    };
    struct Pool;

    // The substep's stages, in order (step()).
    void beginSubstep(double dt);
    void collideObstacles(double dt);
    void buildCouplings();
    void softenLightBodies();
    void limitContactSprings();
    void stepGroups(const btVector3& gravity);
    void groupRods();
    void applyImpulses();
    void reportContacts();
    // Parts of the stages.
    int couplingBody(const btCollisionObject* object);
    void findSupports();
    double precisionHardness(const btCollisionObject* object) const;
    bool contactCoupling(RodBody& rod, const detail::RodContactState& state, const detail::PendingContact& p,
                         NodeCoupling& c);
    void attachmentCouplings(RodBody& rod, std::vector<NodeCoupling>& couplings);
    void selfCollide(RodBody& rod, btScalar dt);
    void collideInto(RodBody& rod, const btCollisionObjectWrapper* other, const btDispatcherInfo& info,
                     std::vector<detail::PendingContact>& out);
    void collideRodsInto(RodBody& a, RodBody& b, const btDispatcherInfo& info, std::vector<detail::PendingContact>& outA,
                         std::vector<detail::PendingContact>& outB);
    struct TriangleProbe;
    bool nodeContacts(detail::ObjectPass& pass);
    bool triangleContacts(detail::ObjectPass& pass);
    void triangleContact(detail::ObjectPass& pass, TriangleProbe& probe, int t);
    bool gjkTriangleContacts(detail::ObjectPass& pass, TriangleProbe& probe, int t, const btVector3* v, const btVector3& face,
                             const std::array<double, 3>& cornerGaps);
    static void collideCorners(const detail::ObjectPass& pass, const btCollisionShape* shape, const btTransform& T);
    static void collideMeshFeatures(const detail::ObjectPass& pass, const btConcaveShape* shape, const btTransform& T);
    void contactsAdded(RodBody& rod, const btCollisionObjectWrapper* other, std::vector<detail::PendingContact>& pending,
                       size_t first);
    double lookahead(const RodBody& rod, const btCollisionObject* other, btScalar dt) const;
    // Kinematic bodies where the rods see them this substep, on their way through the frame
    // (kinematic_bodies.cpp); any other object where it is.
    void followKinematicBodies(double dt);
    btTransform seenTransform(const btCollisionObject* object) const;

    btCollisionWorld* m_world;
    btCollisionDispatcher* m_dispatcher;
    struct CreateFunc;
    CreateFunc* m_createFunc;  // the contact-points table's (the world's collision detection)
    CreateFunc* m_queryFunc;   // the closest-points table's (contactTest, contactPairTest)
    std::vector<RodBody*> m_rods;
    std::vector<RodObstacles*> m_obstacles;
    int m_maxRodSteps = 1000, m_lastRodSteps = 0, m_lastCoarseRods = 0;
    double m_maxRigidSpeed = 0;
    std::vector<std::string> m_errors;
    // Every rod's contacts between detection and its step, and from one substep to the next.
    std::unique_ptr<detail::ContactCache> m_cache;
    // Per substep, kept to avoid allocation.
    std::vector<CouplingBody> m_bodies;
    std::vector<btRigidBody*> m_bodyObjects;
    std::unordered_map<const btCollisionObject*, int> m_bodyIndex;  // into m_bodies
    std::vector<BodySupport> m_supports;                             // m_bodies' (findSupports)
    std::vector<std::pair<int, BodySupport>> m_foundSupports;
    std::vector<std::vector<NodeCoupling>> m_couplings;
    std::vector<std::vector<int>> m_sources;  // per rod: the pending contact of each contact coupling
    std::vector<char> m_awake;    // per rod, this substep
    std::vector<char> m_refused;  // per rod, this substep: a setting the world controls was refused
    std::vector<RodGroup> m_groups;
    std::unordered_map<const btCollisionObject*, double> m_bodyScales;  // softenLightBodies, last substep
    // Kinematic bodies' poses as the rods see them: this substep's start, and its end (the next
    // substep's start while the body is on its way).
    std::unordered_map<const btCollisionObject*, btTransform> m_seen, m_seenNext;
    std::vector<int> m_scratchNodes;     // collide: candidate nodes
    std::vector<double> m_scratchGaps;   // collide: each node's least gap to the object
    std::vector<std::vector<double>> m_nodeScales;  // limitContactSprings: each rod's nodes' factors
    double m_substep = 0;
    bool m_querying = false;       // collision detection for a query: it wakes nothing
    std::unique_ptr<Pool> m_pool;  // null: one thread
};

/// A btDiscreteDynamicsWorld that steps rods inside every fixed substep (see the top of this file).
class RodDynamicsWorld : public btDiscreteDynamicsWorld {
public:
    RodDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* pairCache, btConstraintSolver* constraintSolver,
                     btCollisionConfiguration* collisionConfiguration);
    ~RodDynamicsWorld() override;

    /// Adds a rod; group and mask as for addRigidBody (Bullet's filtering honours them).
    void addRod(RodBody* rod, int group = btBroadphaseProxy::DefaultFilter, int mask = btBroadphaseProxy::AllFilter);
    /// Removes a rod (also done by removeCollisionObject).
    void removeRod(RodBody* rod);
    /// Adds a Cosserat rod (cosserat_body.h), stepped in every substep before the rigid solve.
    /// Throws std::invalid_argument for a null rod or one added already.
    void addCosserat(CosseratBody* rod, int group = btBroadphaseProxy::DefaultFilter, int mask = btBroadphaseProxy::AllFilter);
    void removeCosserat(CosseratBody* rod);
    /// Removes any object; a rod or a body that rods are attached to is removed cleanly.
    void removeCollisionObject(btCollisionObject* object) override;
    void removeRigidBody(btRigidBody* body) override;

    int getNumRods() const { return static_cast<int>(m_rods.rods().size()); }
    RodBody* getRod(int index) { return m_rods.rods()[static_cast<size_t>(index)]; }
    RodSystem& rodSystem() { return m_rods; }
    const RodSystem& rodSystem() const { return m_rods; }
    CosseratSystem& cosseratSystem() { return m_cosserat; }
    const CosseratSystem& cosseratSystem() const { return m_cosserat; }

protected:
    /// Steps the rods (their impulses into the rigid bodies), then Bullet's rigid solve.
    void solveConstraints(btContactSolverInfo& solverInfo) override;
    void updateActivationState(btScalar timeStep) override;
    void internalSingleStepSimulation(btScalar timeStep) override;

private:
    RodSystem m_rods;
    CosseratSystem m_cosserat{this};
};

/// Rods for an app with its own world class: add it with world->addAction(&action). Staggered
/// coupling (see the top of this file). Call removeObject before deleting a rigid body that a
/// rod is attached to or touches.
class RodAction : public btActionInterface {
public:
    explicit RodAction(btDiscreteDynamicsWorld* world);
    ~RodAction() override;

    /// Adds a rod to the world (as a collision object with group and mask) and to this action.
    void addRod(RodBody* rod, int group = btBroadphaseProxy::DefaultFilter, int mask = btBroadphaseProxy::AllFilter);
    /// Removes a rod from this action and from the world.
    void removeRod(RodBody* rod);
    /// Adds a Cosserat rod to the world and to this action; removes it from both.
    void addCosserat(CosseratBody* rod, int group = btBroadphaseProxy::DefaultFilter, int mask = btBroadphaseProxy::AllFilter);
    void removeCosserat(CosseratBody* rod);
    /// Forgets an object leaving the world (attachments to it, friction anchors).
    void removeObject(const btCollisionObject* object) {
        m_rods.objectRemoved(object);
        m_cosserat.objectRemoved(object);
    }
    RodSystem& rodSystem() { return m_rods; }
    CosseratSystem& cosseratSystem() { return m_cosserat; }

    void updateAction(btCollisionWorld* world, btScalar deltaTimeStep) override;
    void debugDraw(btIDebugDraw*) override {}

private:
    btDiscreteDynamicsWorld* m_world;
    RodSystem m_rods;
    CosseratSystem m_cosserat;
};

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
