// Rods in a Bullet world: the rods' collision algorithm and the substep's stages that couple them
// to rigid bodies (see rod_world.h for the order of a substep; the collision detection is
// rod_collision.cpp, the contact rules contact_rules.cpp, the world and the action
// rod_dynamics_world.cpp).
#include "cgarods/bullet/rod_world.h"

#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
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
#include <tbb/task_arena.h>

#include "contact_rules.h"
#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

// Bullet's combined friction of two objects (btManifoldResult::calculateCombinedFriction).
double combinedFriction(const btCollisionObject* a, const btCollisionObject* b) {
    return std::clamp(double(a->getFriction()) * double(b->getFriction()), -10.0, 10.0);
}

// The algorithm Bullet's dispatcher runs for a pair with a rod: it records contacts for the rods'
// step instead of filling a manifold (rods are not solved by the rigid solver).
class RodCollisionAlgorithm : public btCollisionAlgorithm {
public:
    RodCollisionAlgorithm(const btCollisionAlgorithmConstructionInfo& ci, RodSystem* system)
        : btCollisionAlgorithm(ci), m_system(system) {}

    void processCollision(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                          const btDispatcherInfo& info, btManifoldResult*) override {
        RodBody* a = RodBody::upcast(const_cast<btCollisionObject*>(body0->getCollisionObject()));
        RodBody* b = RodBody::upcast(const_cast<btCollisionObject*>(body1->getCollisionObject()));
        if (a && b)
            m_system->collideRods(*a, *b, info);
        else if (a)
            m_system->collide(*a, body1, info);
        else if (b)
            m_system->collide(*b, body0, info);
    }
    btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                   btManifoldResult*) override {
        return 1;
    }
    void getAllContactManifolds(btManifoldArray&) override {}

private:
    RodSystem* m_system;
};

// Damping of a node's spring of stiffness k at `ratio` of critical, N s/m.
double criticalDamping(const RodBody& rod, int node, double k, double ratio) {
    return 2.0 * ratio * std::sqrt(k * rod.rod().settings().masses()[static_cast<size_t>(node)]);
}

}  // namespace

using namespace detail;

// --- RodSystem -------------------------------------------------------------------------------

struct RodSystem::CreateFunc : btCollisionAlgorithmCreateFunc {
    RodSystem* system = nullptr;
    btCollisionConfiguration* configuration = nullptr;

    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper* body0,
                                                   const btCollisionObjectWrapper* body1) override {
        if (!RodBody::upcast(body0->getCollisionObject()) && !RodBody::upcast(body1->getCollisionObject())) {
            // Another custom concave shape: Bullet's own algorithm for it.
            btCollisionAlgorithmCreateFunc* f = configuration->getCollisionAlgorithmCreateFunc(
                body0->getCollisionShape()->getShapeType(), body1->getCollisionShape()->getShapeType());
            return f->CreateCollisionAlgorithm(ci, body0, body1);
        }
        void* memory = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(RodCollisionAlgorithm));
        return new (memory) RodCollisionAlgorithm(ci, system);
    }
};

// The threads that step groups of rods.
struct RodSystem::Pool {
    explicit Pool(int threads) : arena(threads) {}
    tbb::task_arena arena;
};

RodSystem::RodSystem(btCollisionWorld* world) : m_world(world) {
    if (!world) throw std::invalid_argument("RodSystem: the world is null");
    m_dispatcher = dynamic_cast<btCollisionDispatcher*>(world->getDispatcher());
    if (!m_dispatcher)
        throw std::invalid_argument("RodSystem: the world's dispatcher must be a btCollisionDispatcher (it registers "
                                    "the rods' collision algorithm)");
    m_createFunc = new CreateFunc;
    m_createFunc->system = this;
    m_createFunc->configuration = m_dispatcher->getCollisionConfiguration();
    for (int t = 0; t < MAX_BROADPHASE_COLLISION_TYPES; ++t) {
        m_dispatcher->registerCollisionCreateFunc(CUSTOM_CONCAVE_SHAPE_TYPE, t, m_createFunc);
        m_dispatcher->registerCollisionCreateFunc(t, CUSTOM_CONCAVE_SHAPE_TYPE, m_createFunc);
    }
}

RodSystem::~RodSystem() {
    btCollisionConfiguration* config = m_createFunc->configuration;
    for (int t = 0; t < MAX_BROADPHASE_COLLISION_TYPES; ++t) {
        m_dispatcher->registerCollisionCreateFunc(CUSTOM_CONCAVE_SHAPE_TYPE, t,
                                                  config->getCollisionAlgorithmCreateFunc(CUSTOM_CONCAVE_SHAPE_TYPE, t));
        m_dispatcher->registerCollisionCreateFunc(t, CUSTOM_CONCAVE_SHAPE_TYPE,
                                                  config->getCollisionAlgorithmCreateFunc(t, CUSTOM_CONCAVE_SHAPE_TYPE));
    }
    delete m_createFunc;
}

void RodSystem::addRod(RodBody* rod) {
    if (!rod) throw std::invalid_argument("RodSystem::addRod: the rod is null");
    if (std::find(m_rods.begin(), m_rods.end(), rod) != m_rods.end()) return;
    m_rods.push_back(rod);
    rod->refit();
}

void RodSystem::removeRod(RodBody* rod) {
    m_rods.erase(std::remove(m_rods.begin(), m_rods.end(), rod), m_rods.end());
    objectRemoved(rod);
}

void RodSystem::objectRemoved(const void* object) {
    for (RodBody* rod : m_rods) {
        rod->detachAll(object);
        auto& pending = rod->pendingContacts();
        pending.erase(std::remove_if(pending.begin(), pending.end(),
                                     [&](const RodBody::PendingContact& p) {
                                         return static_cast<const void*>(p.object) == object || p.obstacle == object;
                                     }),
                      pending.end());
    }
}

void RodSystem::addObstacles(RodObstacles* obstacles) {
    if (!obstacles) throw std::invalid_argument("RodSystem::addObstacles: null");
    if (std::find(m_obstacles.begin(), m_obstacles.end(), obstacles) == m_obstacles.end()) m_obstacles.push_back(obstacles);
}

void RodSystem::removeObstacles(RodObstacles* obstacles) {
    m_obstacles.erase(std::remove(m_obstacles.begin(), m_obstacles.end(), obstacles), m_obstacles.end());
}

void RodSystem::setThreads(int threads) {
    if (threads < 0) throw std::invalid_argument("RodSystem::setThreads: threads must be >= 0 (0: one per hardware thread)");
    if (threads == 0) threads = tbb::info::default_concurrency();
    if (threads == this->threads()) return;
    m_pool = threads > 1 ? std::make_unique<Pool>(threads) : nullptr;
}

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
           rod.pressureReach();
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
// every rod's impulses at every step; groups are independent of each other.
void RodSystem::groupRods() {
    const double dt = m_substep;
    std::vector<int> parent(m_rods.size() + m_bodies.size(), -1);  // rods, then bodies
    for (size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
    auto find = [&](int i) {
        while (parent[static_cast<size_t>(i)] != i) i = parent[static_cast<size_t>(i)] = parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
        return i;
    };
    auto unite = [&](int a, int b) {
        a = find(a);
        b = find(b);
        if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
    };
    std::unordered_map<const Rod*, int> rodIndex;
    for (size_t k = 0; k < m_rods.size(); ++k) rodIndex.emplace(&m_rods[k]->rod(), static_cast<int>(k));
    const std::vector<char>& isAwake = m_awake;
    const int firstBody = static_cast<int>(m_rods.size());
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!isAwake[k]) continue;
        for (const NodeCoupling& c : m_couplings[k]) {
            if (c.body >= 0) unite(static_cast<int>(k), firstBody + c.body);
            if (c.other) {
                auto other = rodIndex.find(c.other);
                if (other != rodIndex.end() && isAwake[static_cast<size_t>(other->second)])
                    unite(static_cast<int>(k), other->second);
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
    std::vector<int> groupOf(parent.size(), -1);
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!isAwake[k]) continue;
        const int root = find(static_cast<int>(k));
        if (groupOf[static_cast<size_t>(root)] < 0) {
            groupOf[static_cast<size_t>(root)] = static_cast<int>(m_groups.size());
            m_groups.emplace_back();
        }
        m_groups[static_cast<size_t>(groupOf[static_cast<size_t>(root)])].rods.push_back(k);
    }
    for (size_t b = 0; b < m_bodies.size(); ++b) {
        const int g = groupOf[static_cast<size_t>(find(firstBody + static_cast<int>(b)))];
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
            if (stable < dt)
                group.steps = std::max(group.steps, static_cast<int>(std::min<double>(m_maxRodSteps, std::ceil(dt / stable))));
        }
        group.stepSize = dt / group.steps;
    }
}

void RodSystem::step(btScalar dtScalar, const btVector3& gravity) {
    const double dt = double(dtScalar);
    m_substep = dt;
    m_errors.clear();
    m_bodies.clear();
    m_bodyObjects.clear();
    m_couplings.resize(m_rods.size());
    m_sources.resize(m_rods.size());
    std::unordered_map<const btCollisionObject*, int> bodyIndex;
    // The coupling body of a dynamic or kinematic rigid body, shared by all rods; -1 otherwise.
    auto bodyOf = [&](const btCollisionObject* object) -> int {
        btRigidBody* body = btRigidBody::upcast(const_cast<btCollisionObject*>(object));
        if (!body || isFixed(body)) return -1;
        auto [it, added] = bodyIndex.emplace(object, static_cast<int>(m_bodies.size()));
        if (added) {
            CouplingBody b;
            b.inverseMass = double(body->getInvMass());
            b.inverseInertia = toArray(body->getInvInertiaTensorWorld());
            b.centre = toVec3(body->getCenterOfMassPosition());
            // With this substep's gravity and applied forces, which Bullet's solver adds to the
            // velocities only later (btSequentialImpulseConstraintSolver's external impulse): the
            // rods then hold the body against them during their steps, and the body's final
            // velocity is Bullet's (the rods' impulse is the same either way).
            b.linearVelocity = toVec3(body->getLinearVelocity() + body->getTotalForce() * (body->getInvMass() * dtScalar));
            b.angularVelocity = toVec3(body->getAngularVelocity() + body->getInvInertiaTensorWorld() * body->getTotalTorque() * dtScalar);
            m_bodies.push_back(b);
            m_bodyObjects.push_back(body);
        }
        return it->second;
    };

    // Obstacles outside Bullet add their contacts (and may wake rods).
    if (!m_obstacles.empty()) {
        BT_PROFILE("cgarods: obstacles");
        for (RodObstacles* o : m_obstacles) {
            o->beginSubstep(dt);
            for (RodBody* rod : m_rods)
                if (!rod->rod().failed()) o->collide(*rod, dt);
        }
    }

    // Couplings of every awake rod: contacts found by collision detection, then attachments.
    m_awake.assign(m_rods.size(), 0);
    {
        BT_PROFILE("cgarods: couplings");
        for (size_t k = 0; k < m_rods.size(); ++k) {
            RodBody& rod = *m_rods[k];
            std::vector<NodeCoupling>& couplings = m_couplings[k];
            std::vector<int>& sources = m_sources[k];
            couplings.clear();
            sources.clear();
            if (!rod.isActive() || rod.rod().failed()) {
                rod.pendingContacts().clear();
                if (!rod.isActive() && rod.maxNodeSpeed() > 0) {  // fell asleep: at rest
                    rod.rod().setVelocity(cga::Vec3{0, 0, 0});
                    rod.refit();
                }
                continue;
            }
            if (rod.selfCollision()) selfCollide(rod, dtScalar);
            Rod& r = rod.rod();
            const ContactSettings& contact = r.contact();
            const auto& pendingContacts = rod.pendingContacts();
            for (size_t source = 0; source < pendingContacts.size(); ++source) {
                const RodBody::PendingContact& p = pendingContacts[source];
                NodeCoupling c;
                c.node = p.node;
                c.radius = rod.contactRadius();
                c.hardness = contact.hardness;
                c.damping = criticalDamping(rod, p.node, c.hardness, rod.contactDampingRatio());
                c.friction = p.object ? combinedFriction(&rod, p.object) : 0.0;
                if (p.triangle >= 0) {  // a point of a surface triangle, its force shared by the weights
                    c.nodes = rod.sphereTree().triangles()[static_cast<size_t>(p.triangle)];
                    c.weights = p.weights;
                    double mass = 0;
                    for (size_t k = 0; k < 3; ++k) mass += c.weights[k] * r.settings().masses()[static_cast<size_t>(c.nodes[k])];
                    c.damping = 2.0 * rod.contactDampingRatio() * std::sqrt(c.hardness * mass);
                }
                if (p.otherRod && p.otherNode < 0) {  // against the other rod's surface triangle, moving with it
                    const Rod& other = p.otherRod->rod();
                    const SurfaceTriangle& tri = p.otherRod->sphereTree().triangles()[static_cast<size_t>(p.otherTriangle)];
                    const SurfacePoint sp = closestOnTriangle(other, tri, r.position(p.node));
                    c.normal = sp.normal;
                    c.point = sp.point;
                    c.other = &other;
                    c.otherNodes = tri;
                    c.otherWeights = sp.weights;
                } else if (p.otherRod) {
                    // The reaction of the other rod's node on this rod's triangle, shared by its
                    // corners by their barycentric weights: the plane through the other node's
                    // contact sphere, moving with that node.
                    const Rod& other = p.otherRod->rod();
                    const SurfaceTriangle& tri = rod.sphereTree().triangles()[static_cast<size_t>(p.otherTriangle)];
                    const cga::Vec3 xo = other.position(p.otherNode);
                    const SurfacePoint sp = closestOnTriangle(r, tri, xo);
                    const int corner = tri[0] == p.node ? 0 : tri[1] == p.node ? 1 : 2;
                    const double w = sp.weights[static_cast<size_t>(corner)];
                    if (!(w > 1e-3)) continue;
                    c.normal = -1.0 * sp.normal;
                    c.point = xo - p.otherRod->contactRadius() * sp.normal;
                    c.other = &other;
                    c.otherNodes = {p.otherNode, p.otherNode, p.otherNode};
                    c.otherWeights = {1, 0, 0};
                    c.otherOffset = p.otherRod->contactRadius();
                    c.radius = 0;
                    c.hardness = p.otherRod->rod().contact().hardness * w;
                    c.damping = criticalDamping(*p.otherRod, p.otherNode, contact.hardness, rod.contactDampingRatio()) * w;
                } else if (p.obstacle) {  // outside Bullet: world point and normal, moving with the obstacle
                    c.point = toVec3(p.localPoint);
                    c.normal = toVec3(p.localNormal);
                    c.velocity = toVec3(p.velocity);
                    c.friction = std::clamp(double(rod.getFriction()) * p.friction, 0.0, 10.0);
                    auto anchor = rod.anchors().find({p.obstacle, memoryKey(rod, p)});
                    if (anchor != rod.anchors().end()) {
                        c.anchor = toVec3(anchor->second);
                        c.anchored = true;
                    }
                } else {
                    const btTransform& T = p.object->getWorldTransform();
                    c.point = toVec3(T * p.localPoint);
                    c.normal = toVec3((T.getBasis() * p.localNormal).normalized());
                    c.body = bodyOf(p.object);
                    auto anchor = rod.anchors().find({p.object, memoryKey(rod, p)});
                    if (anchor != rod.anchors().end()) {
                        c.anchor = toVec3(T * anchor->second);
                        c.anchored = true;
                    }
                }
                if (!p.otherRod) {
                    forgiveNewGeometry(rod, p, c);
                    // Whether it may touch this substep: its gap beyond the spring's reach against
                    // twice what the rod's fastest node and the body cover, and the recovery.
                    const double gap = cga::dot(c.normal, r.couplingPoint(c) - c.point) - c.radius - c.pressure / c.hardness;
                    const double other = p.object ? bodySpeed(p.object) : cga::norm(c.velocity);
                    c.reachable = gap < dt * (2.0 * (rod.maxNodeSpeed() + other) + c.recoverySpeed) + 1e-4;
                }
                couplings.push_back(c);
                sources.push_back(static_cast<int>(source));
            }
            for (const RodAttachment& a : rod.attachments()) {
                const btTransform T = a.body ? a.body->getCenterOfMassTransform() : btTransform::getIdentity();
                const int body = a.body ? bodyOf(a.body) : -1;
                for (size_t n = 0; n < a.nodes.size(); ++n) {
                    NodeCoupling c;
                    c.kind = NodeCoupling::Kind::Attachment;
                    c.node = a.nodes[n];
                    c.body = body;
                    c.point = toVec3(T * a.localPoints[n]);
                    c.hardness = a.stiffness;
                    c.damping = a.damping >= 0 ? a.damping : criticalDamping(rod, c.node, c.hardness, 1.0);
                    couplings.push_back(c);
                }
            }
            m_awake[k] = 1;
        }
    }
    m_lastRodSteps = 0;
    if (std::find(m_awake.begin(), m_awake.end(), 1) == m_awake.end()) return;
    softenLightBodies();
    for (size_t k = 0; k < m_rods.size(); ++k)
        if (m_awake[k]) limitNodeDamping(*m_rods[k], m_couplings[k], m_scratchGaps);
    {
        BT_PROFILE("cgarods: rod steps");
        for (size_t k = 0; k < m_rods.size(); ++k) {
            RodBody& rod = *m_rods[k];
            if (!m_awake[k]) continue;
            const cga::Vec3 g = toVec3(gravity);
            const cga::Vec3& was = rod.rod().gravity();
            if (g.x != was.x || g.y != was.y || g.z != was.z) rod.rod().setGravity(g);
            rod.rod().beginCouplings({m_bodies, m_couplings[k]});
        }
        groupRods();
        // Each group steps on one thread, its rods in the order they were added: the result does
        // not depend on how many threads there are, nor on which group runs where.
        auto stepGroup = [&](size_t g) {
            RodGroup& group = m_groups[g];
            group.errors.clear();
            for (int s = 0; s < group.steps; ++s) {
                for (size_t k : group.rods) {
                    Rod& rod = m_rods[k]->rod();
                    if (rod.failed()) continue;
                    const StepReport report = rod.step(group.stepSize);
                    if (!report.ok) group.errors.push_back(report.message);
                }
                for (int b : group.bodies) Rod::advanceCouplingBody(m_bodies[static_cast<size_t>(b)], group.stepSize);
            }
        };
        if (m_pool && m_groups.size() > 1)
            m_pool->arena.execute([&] {
                tbb::parallel_for(tbb::blocked_range<size_t>(0, m_groups.size(), 1),
                                  [&](const tbb::blocked_range<size_t>& r) {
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

    {
        BT_PROFILE("cgarods: impulses and contacts");
        // The rods' impulses on the rigid bodies, before Bullet's solve.
        for (size_t b = 0; b < m_bodies.size(); ++b) {
            const CouplingBody& cb = m_bodies[b];
            btRigidBody* body = m_bodyObjects[b];
            const btVector3 J = toBt(cb.impulse), L = toBt(cb.angularImpulse);
            if (J.isZero() && L.isZero()) continue;
            if (!cga::isFinite(cb.impulse) || !cga::isFinite(cb.angularImpulse)) {  // never into Bullet
                m_errors.push_back("a rod's impulse on a rigid body was not finite; it was dropped");
                continue;
            }
            body->applyCentralImpulse(J);
            body->applyTorqueImpulse(L);
            if (!body->isStaticOrKinematicObject()) body->activate();
        }

        // Contacts for the app, friction anchors for the next substep (in each object's frame).
        for (size_t k = 0; k < m_rods.size(); ++k) {
            RodBody& rod = *m_rods[k];
            if (!m_awake[k]) continue;
            std::vector<RodContact>& contacts = rod.contactsForUpdate();
            contacts.clear();
            auto& anchors = rod.anchors();
            anchors.clear();
            auto& planes = rod.contactPlanes();
            planes.clear();
            rod.contactMemory().clear();
            rod.setPressureReach(0);
            const auto& pending = rod.pendingContacts();
            for (size_t n = 0; n < m_sources[k].size(); ++n) {  // the contacts come first, then attachments
                const NodeCoupling& c = m_couplings[k][n];
                const RodBody::PendingContact& src = pending[static_cast<size_t>(m_sources[k][n])];
                // Touching, or carrying force from its reach (the held force of rod_body.h).
                if (c.penetration > 0 || !(c.impulse.x == 0 && c.impulse.y == 0 && c.impulse.z == 0)) {
                    RodContact report{src.object, src.obstacle, c.node, src.triangle};
                    report.nodes = c.onTriangle() ? c.nodes : std::array<int, 3>{c.node, -1, -1};
                    report.weights = c.weights;
                    report.pointOnObject = toBt(c.point);
                    report.normal = toBt(c.normal);
                    report.penetration = std::max(0.0, c.penetration);
                    report.impulse = toBt(c.impulse);
                    contacts.push_back(report);
                }
                if (!src.otherRod) rememberContact(rod, src, c, dt);
                // Friction anchors carry over for the nodes' own contacts only: a triangle's contact
                // point is not the same material point from one substep to the next (its weights
                // follow the geometry), so its anchor would hold a slip that never happened.
                if (src.obstacle) {  // world anchors, moved with the obstacle to the next substep
                    if (c.anchored && src.triangle < 0) anchors[{src.obstacle, memoryKey(rod, src)}] = toBt(c.anchor + dt * c.velocity);
                    if (src.mainPlane) planes[{src.obstacle, c.node}] = src.obstaclePlane;
                } else if (!src.otherRod) {
                    if (c.anchored && src.triangle < 0)
                        anchors[{src.object, memoryKey(rod, src)}] = src.object->getWorldTransform().inverse() * toBt(c.anchor);
                    if (src.mainPlane) planes[{src.object, c.node}] = {src.localPoint, src.localNormal};
                }
            }
            rod.pendingContacts().clear();
            rod.rod().endCouplings();
        }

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
