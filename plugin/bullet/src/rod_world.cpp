// Rods in a Bullet world: the RodSystem's rods and obstacles, and the substep's pipeline that
// couples them to rigid bodies (see rod_world.h for the order of a substep). Elsewhere: the
// collision algorithm rod_collision_algorithm.cpp, the collision detection rod_collision.cpp,
// the couplings and the contact report rod_couplings.cpp, the contact rules contact_rules.cpp,
// the world and the action rod_dynamics_world.cpp.
#include "cgarods/bullet/rod_world.h"

#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionDispatch/btUnionFind.h>
#include <BulletCollision/CollisionShapes/btTriangleShape.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <new>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "contact_cache.h"
#include "contact_rules.h"
#include "convert.h"
#include "rod_pool.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

void RodSystem::addRod(RodBody* rod) {
    if (!rod) throw std::invalid_argument("RodSystem::addRod: the rod is null");
    if (std::find(m_rods.begin(), m_rods.end(), rod) != m_rods.end()) return;
    rod->checkWorldSettings();
    m_rods.push_back(rod);
    m_cache->of(*rod);
    rod->refit();
}

void RodSystem::removeRod(RodBody* rod) {
    m_rods.erase(std::remove(m_rods.begin(), m_rods.end(), rod), m_rods.end());
    m_cache->erase(*rod);
    objectRemoved(rod);
}

void RodSystem::reset(RodBody* rod) {
    if (!rod) throw std::invalid_argument("RodSystem::reset: the rod is null");
    if (std::find(m_rods.begin(), m_rods.end(), rod) == m_rods.end())
        throw std::invalid_argument("RodSystem::reset: the rod is not in this world");
    rod->rod().reset();
    // What its contacts carried (friction anchors, held forces) and what other rods' contacts
    // with it carried belong to the pose it left.
    m_cache->erase(*rod);
    m_cache->forget(rod);
    m_cache->of(*rod);
    rod->refit();
    rod->activate(true);
}

void RodSystem::objectRemoved(const void* object) {
    for (RodBody* rod : m_rods) rod->detachAll(object);
    m_cache->forget(object);
}

void RodSystem::addObstacles(RodObstacles* obstacles) {
    if (!obstacles) throw std::invalid_argument("RodSystem::addObstacles: null");
    if (std::find(m_obstacles.begin(), m_obstacles.end(), obstacles) == m_obstacles.end()) m_obstacles.push_back(obstacles);
}

void RodSystem::removeObstacles(RodObstacles* obstacles) {
    m_obstacles.erase(std::remove(m_obstacles.begin(), m_obstacles.end(), obstacles), m_obstacles.end());
}

void RodSystem::setThreads(int threads) { detail::setPoolThreads(m_pool, threads, "RodSystem::setThreads"); }

int RodSystem::threads() const { return m_pool ? m_pool->arena.max_concurrency() : 1; }

void RodSystem::setMaxRodSteps(int steps) {
    if (steps < 1) throw std::invalid_argument("RodSystem::setMaxRodSteps: steps must be >= 1");
    m_maxRodSteps = steps;
}

double RodSystem::lookahead(const RodBody& rod, const btCollisionObject* other, btScalar dt) const {
    const RodBody* otherRod = RodBody::upcast(other);
    const double otherSpeed = otherRod ? otherRod->maxNodeSpeed() : bodySpeed(other);
    // A little beyond what the two cover in the substep, so a contact exists before it is needed.
    // At least half a millimetre: a resting contact is still found after a substep's jitter.
    return 1.5 * std::max(0.0, double(dt)) * (rod.maxNodeSpeed() + otherSpeed) + std::max(rod.contactRadius(), 5e-4) +
           m_cache->of(rod).pressureReach;
}

void RodSystem::selfCollide(RodBody& rod, btScalar dt) {
    btDispatcherInfo info;
    info.m_timeStep = dt;
    collideRods(rod, rod, info);
}

void RodSystem::refit(btScalar dt) {
    BT_PROFILE("cgarods: refit");
    m_maxRigidSpeed = 0;
    const btCollisionObjectArray& objects = m_world->getCollisionObjectArray();
    for (int k = 0; k < objects.size(); ++k) m_maxRigidSpeed = std::max(m_maxRigidSpeed, bodySpeed(objects[k]));
    double fastestRod = 0;
    for (RodBody* rod : m_rods) fastestRod = std::max(fastestRod, rod->maxNodeSpeed());
    for (RodBody* rod : m_rods)
        if (rod->isActive()) rod->refit(double(dt), std::max(m_maxRigidSpeed, fastestRod));
}

// Groups of awake rods that share nothing: rods that touch or are attached to the same rigid
// body, or touch each other, are in one group (union-find). Each group takes as many rod steps
// as its least stable rod needs, all its rods in lockstep so that the bodies they share see
// every rod's impulses at every step; groups are independent of each other. The groups come in
// the order of their first rod, whatever root Bullet's union-find picks.
void RodSystem::groupRods() {
    const double dt = m_substep;
    btUnionFind sets;  // rods, then bodies
    sets.reset(static_cast<int>(m_rods.size() + m_bodies.size()));
    std::unordered_map<const Rod*, int> rodIndex;
    for (size_t k = 0; k < m_rods.size(); ++k) rodIndex.emplace(&m_rods[k]->rod(), static_cast<int>(k));
    const std::vector<char>& isAwake = m_awake;
    const int firstBody = static_cast<int>(m_rods.size());
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!isAwake[k]) continue;
        for (const NodeCoupling& c : m_couplings[k]) {
            if (c.body >= 0) sets.unite(static_cast<int>(k), firstBody + c.body);
            if (c.other) {
                auto other = rodIndex.find(c.other);
                if (other != rodIndex.end() && isAwake[static_cast<size_t>(other->second)])
                    sets.unite(static_cast<int>(k), other->second);
            }
        }
    }
    // Each body's side of its couplings: the sums of k and c, weighted by the body's inverse
    // mass plus its inverse inertia at the lever arm (bounded by the largest row sum of I^-1).
    std::vector<std::array<double, 2>> bodyRates(m_bodies.size(), {0.0, 0.0});
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!isAwake[k]) continue;
        for (const NodeCoupling& c : m_couplings[k]) {
            if (c.body < 0 || !c.reachable) continue;
            const double weight = bodyWeight(m_bodies[static_cast<size_t>(c.body)], c.point);
            bodyRates[static_cast<size_t>(c.body)][0] += c.hardness * weight;
            bodyRates[static_cast<size_t>(c.body)][1] += c.damping * weight;
        }
    }
    m_groups.clear();
    std::vector<int> groupOf(static_cast<size_t>(sets.getNumElements()), -1);
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!isAwake[k]) continue;
        const int root = sets.find(static_cast<int>(k));
        if (groupOf[static_cast<size_t>(root)] < 0) {
            groupOf[static_cast<size_t>(root)] = static_cast<int>(m_groups.size());
            m_groups.emplace_back();
        }
        m_groups[static_cast<size_t>(groupOf[static_cast<size_t>(root)])].rods.push_back(k);
    }
    for (size_t b = 0; b < m_bodies.size(); ++b) {
        const int g = groupOf[static_cast<size_t>(sets.find(firstBody + static_cast<int>(b)))];
        if (g >= 0) m_groups[static_cast<size_t>(g)].bodies.push_back(static_cast<int>(b));
    }
    for (RodGroup& group : m_groups) {
        std::array<double, 2> bodyRate{0.0, 0.0};  // the group's most limiting body
        for (int b : group.bodies) {
            bodyRate[0] = std::max(bodyRate[0], bodyRates[static_cast<size_t>(b)][0]);
            bodyRate[1] = std::max(bodyRate[1], bodyRates[static_cast<size_t>(b)][1]);
        }
        for (size_t k : group.rods) {
            // Contact counts only when the rod has couplings this substep (an implicit rod alone
            // takes one step).
            const double stable = 0.9 * m_rods[k]->rod().maxStableTimeStep(!m_couplings[k].empty(), bodyRate[0], bodyRate[1]);
            if (!(stable < dt)) continue;
            const double needed = std::ceil(dt / stable);
            if (needed > m_maxRodSteps)
                group.coarse = true;
            else
                group.steps = std::max(group.steps, static_cast<int>(needed));
        }
        if (group.coarse) {
            group.steps = 1;
            m_lastCoarseRods += static_cast<int>(group.rods.size());
        }
        group.stepSize = dt / group.steps;
    }
}

// The substep's pipeline (rod_world.h, steps 3 and 4 of a substep): each stage its own function.
void RodSystem::step(btScalar dt, const btVector3& gravity) {
    beginSubstep(double(dt));
    if (!m_obstacles.empty()) collideObstacles(double(dt));
    buildCouplings();
    findSupports();
    if (std::find(m_awake.begin(), m_awake.end(), 1) == m_awake.end()) return;
    softenLightBodies();
    limitContactSprings();
    stepGroups(gravity);
    applyImpulses();
    reportContacts();
}

// The rod-rod contacts' hardness, then every contact's damping, limited per node
// (contact_rules.cpp), each with the least factor of the nodes of both rods a rod-rod contact
// acts on, so that its action and reaction stay equal and opposite.
void RodSystem::limitContactSprings() {
    m_nodeScales.resize(m_rods.size());
    std::unordered_map<const Rod*, size_t> index;
    for (size_t k = 0; k < m_rods.size(); ++k)
        if (m_awake[k]) index[&m_rods[k]->rod()] = k;
    auto scalesOf = [&](const Rod* rod) -> const std::vector<double>* {
        const auto it = index.find(rod);
        return it == index.end() ? nullptr : &m_nodeScales[it->second];
    };
    for (size_t k = 0; k < m_rods.size(); ++k)
        if (m_awake[k]) nodeHardnessScales(*m_rods[k], m_couplings[k], m_nodeScales[k]);
    for (size_t k = 0; k < m_rods.size(); ++k)
        if (m_awake[k]) limitRodRodHardness(m_couplings[k], m_nodeScales[k], scalesOf);
    for (size_t k = 0; k < m_rods.size(); ++k)
        if (m_awake[k]) nodeDampingScales(*m_rods[k], m_couplings[k], m_nodeScales[k]);
    for (size_t k = 0; k < m_rods.size(); ++k)
        if (m_awake[k]) limitNodeDamping(m_couplings[k], m_nodeScales[k], scalesOf);
}

void RodSystem::beginSubstep(double dt) {
    m_substep = dt;
    followKinematicBodies(dt);
    m_errors.clear();
    m_lastRodSteps = 0;
    m_lastCoarseRods = 0;
    m_bodies.clear();
    m_bodyObjects.clear();
    m_bodyIndex.clear();
    m_couplings.resize(m_rods.size());
    m_sources.resize(m_rods.size());
    // Settings a world controls (rod_body.h): a rod whose are refused does not step, and says why.
    m_refused.assign(m_rods.size(), 0);
    for (size_t k = 0; k < m_rods.size(); ++k) {
        try {
            m_rods[k]->checkWorldSettings();
        } catch (const std::invalid_argument& e) {
            m_refused[k] = 1;
            m_errors.push_back(e.what());
        }
    }
}

// Obstacles outside Bullet add their contacts (and may wake rods).
void RodSystem::collideObstacles(double dt) {
    BT_PROFILE("cgarods: obstacles");
    for (RodObstacles* o : m_obstacles) {
        o->beginSubstep(dt);
        for (RodBody* rod : m_rods)
            if (!rod->rod().failed()) collideObstacles(*rod, *o, dt);
    }
}

// Every awake rod takes its couplings as one batch, then the groups step: each on one thread, its
// rods in the order they were added, so the result does not depend on how many threads there are,
// nor on which group runs where.
void RodSystem::stepGroups(const btVector3& gravity) {
    BT_PROFILE("cgarods: rod steps");
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!m_awake[k]) continue;
        m_rods[k]->takeWorldGravity(gravity);
        m_rods[k]->rod().beginCouplings({m_bodies, m_couplings[k]});
    }
    groupRods();
    auto stepGroup = [&](size_t g) {
        RodGroup& group = m_groups[g];
        group.errors.clear();
        for (int s = 0; s < group.steps; ++s) {
            for (size_t k : group.rods) {
                Rod& rod = m_rods[k]->rod();
                if (rod.failed()) continue;
                const StepReport report =
                    group.coarse ? rod.step(group.stepSize, Integrator::Implicit) : rod.step(group.stepSize);
                if (!report.ok) group.errors.push_back(report.message);
            }
            for (int b : group.bodies) Rod::advanceCouplingBody(m_bodies[static_cast<size_t>(b)], group.stepSize);
        }
    };
    if (m_pool && m_groups.size() > 1)
        m_pool->arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<size_t>(0, m_groups.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
                for (size_t g = r.begin(); g != r.end(); ++g) stepGroup(g);
            });
        });
    else
        for (size_t g = 0; g < m_groups.size(); ++g) stepGroup(g);
    for (const RodGroup& group : m_groups) {
        m_lastRodSteps = std::max(m_lastRodSteps, group.steps);
        m_errors.insert(m_errors.end(), group.errors.begin(), group.errors.end());
    }
}

// The rods' impulses on the rigid bodies, before Bullet's solve; never a non-finite one.
void RodSystem::applyImpulses() {
    BT_PROFILE("cgarods: impulses");
    for (size_t b = 0; b < m_bodies.size(); ++b) {
        const CouplingBody& cb = m_bodies[b];
        btRigidBody* body = m_bodyObjects[b];
        const btVector3 J = toBt(cb.impulse), L = toBt(cb.angularImpulse);
        if (J.isZero() && L.isZero()) continue;
        if (!cga::isFinite(cb.impulse) || !cga::isFinite(cb.angularImpulse)) {
            m_errors.push_back("a rod's impulse on a rigid body was not finite; it was dropped");
            continue;
        }
        body->applyCentralImpulse(J);
        body->applyTorqueImpulse(L);
        if (!body->isStaticOrKinematicObject()) body->activate();
    }
}

void RodSystem::updateActivation(btScalar dt) {
    BT_PROFILE("cgarods: activation");
    for (RodBody* rod : m_rods) {
        const int state = rod->getActivationState();
        if (state == ISLAND_SLEEPING || state == DISABLE_DEACTIVATION || state == DISABLE_SIMULATION) continue;
        // As btRigidBody::updateDeactivation and btDiscreteDynamicsWorld::updateActivationState.
        if (rod->maxNodeSpeed() < rod->sleepingThreshold() && !rod->rod().failed()) {
            rod->setDeactivationTime(rod->getDeactivationTime() + dt);
        } else {
            rod->setDeactivationTime(0);
            rod->setActivationState(ACTIVE_TAG);
        }
        const bool wantsSleeping = !gDisableDeactivation && gDeactivationTime != btScalar(0) &&
                                   (rod->getActivationState() == WANTS_DEACTIVATION ||
                                    rod->getDeactivationTime() > gDeactivationTime);
        if (wantsSleeping) {
            if (rod->getActivationState() == ACTIVE_TAG) rod->setActivationState(WANTS_DEACTIVATION);
        } else {
            rod->setActivationState(ACTIVE_TAG);
        }
    }
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
