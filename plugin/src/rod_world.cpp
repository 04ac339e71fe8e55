// Rods in a Bullet world: the rods' collision algorithm, their coupling with rigid bodies, the
// world and the action (see rod_world.h for the order of a substep).
#include "cgarods/rod_world.h"

#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>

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

#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

// Static and not kinematic (Bullet keeps CF_STATIC_OBJECT on a mass-0 body made kinematic).
bool isFixed(const btCollisionObject* object) { return object->isStaticObject() && !object->isKinematicObject(); }

// Bullet's combined friction of two objects (btManifoldResult::calculateCombinedFriction).
double combinedFriction(const btCollisionObject* a, const btCollisionObject* b) {
    return std::clamp(double(a->getFriction()) * double(b->getFriction()), -10.0, 10.0);
}

// The closest points of one node's contact sphere (body 0) and an object (body 1), as Bullet's
// closest-point algorithms report them: up to four, one per distinct normal (a node in a concave
// corner touches several faces; neighbouring triangles report the same face twice).
class NodeQueryResult : public btManifoldResult {
public:
    struct Hit {
        btVector3 pointOnObject, normal;  // normal: from the object towards the node
        btScalar distance;
    };

    NodeQueryResult(const btCollisionObjectWrapper* sphere, const btCollisionObjectWrapper* object, btScalar threshold)
        : btManifoldResult(sphere, object), m_threshold(threshold) {
        m_closestPointDistanceThreshold = threshold;
    }

    void addContactPoint(const btVector3& normalOnBInWorld, const btVector3& pointInWorld, btScalar depth) override {
        if (depth > m_threshold) return;
        // Bullet reports the point on its body B and the normal from B towards A; an algorithm
        // that runs swapped (the object first) has the sphere as B.
        const bool swapped = m_manifoldPtr && m_manifoldPtr->getBody0() != m_body0Wrap->getCollisionObject();
        const btVector3 n = swapped ? -normalOnBInWorld : normalOnBInWorld;
        const btVector3 p = swapped ? pointInWorld + normalOnBInWorld * depth : pointInWorld;
        if (!(n.length2() > btScalar(0.25))) return;  // no usable normal
        for (int k = 0; k < m_count; ++k)
            if (m_hits[k].normal.dot(n) > btScalar(0.95)) {
                if (depth < m_hits[k].distance) m_hits[k] = {p, n.normalized(), depth};
                return;
            }
        if (m_count < 4) m_hits[m_count++] = {p, n.normalized(), depth};
    }

    int count() const { return m_count; }
    const Hit& hit(int k) const { return m_hits[k]; }

private:
    btScalar m_threshold;
    Hit m_hits[4];
    int m_count = 0;
};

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

// The point of a rod's surface triangle nearest to x (Ericson, Real-Time Collision Detection
// 5.1.5), its barycentric weights, the distance, and the contact normal: from the point towards
// x, or the triangle's outward normal when x is behind it or on it.
struct SurfacePoint {
    cga::Vec3 point, normal;
    std::array<double, 3> weights;
    double distance;  // negative behind the triangle
};

SurfacePoint closestOnTriangle(const Rod& rod, const SurfaceTriangle& tri, const cga::Vec3& x) {
    const cga::Vec3 &a = rod.position(tri[0]), &b = rod.position(tri[1]), &c = rod.position(tri[2]);
    const cga::Vec3 ab = b - a, ac = c - a, ap = x - a;
    std::array<double, 3> w{1, 0, 0};
    const double d1 = cga::dot(ab, ap), d2 = cga::dot(ac, ap);
    const cga::Vec3 bp = x - b, cp = x - c;
    const double d3 = cga::dot(ab, bp), d4 = cga::dot(ac, bp), d5 = cga::dot(ab, cp), d6 = cga::dot(ac, cp);
    const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
    if (d1 <= 0 && d2 <= 0) {
        w = {1, 0, 0};
    } else if (d3 >= 0 && d4 <= d3) {
        w = {0, 1, 0};
    } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        w = {1 - v, v, 0};
    } else if (d6 >= 0 && d5 <= d6) {
        w = {0, 0, 1};
    } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double v = d2 / (d2 - d6);
        w = {1 - v, 0, v};
    } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const double v = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        w = {0, 1 - v, v};
    } else {
        const double denom = 1.0 / (va + vb + vc);
        const double v = vb * denom, u = vc * denom;
        w = {1 - v - u, v, u};
    }
    SurfacePoint sp;
    sp.weights = w;
    sp.point = w[0] * a + w[1] * b + w[2] * c;
    cga::Vec3 face = cga::cross(ab, ac);
    const double faceNorm = cga::norm(face);
    face = faceNorm > 0 ? (1.0 / faceNorm) * face : cga::Vec3{0, 0, 1};
    const cga::Vec3 d = x - sp.point;
    const double dist = cga::norm(d);
    const bool behind = cga::dot(d, face) < 0;
    sp.distance = behind ? -dist : dist;
    sp.normal = behind || !(dist > 1e-12) ? face : (1.0 / dist) * d;
    return sp;
}

// Fastest point of a rigid body (linear speed plus spin times its bounding radius), m/s.
double bodySpeed(const btCollisionObject* object) {
    if (isFixed(object)) return 0;  // cheap, and most objects of a big scene are
    const btRigidBody* body = btRigidBody::upcast(object);
    if (!body || !body->isActive()) return 0;
    btVector3 centre;
    btScalar radius;
    body->getCollisionShape()->getBoundingSphere(centre, radius);
    return double(body->getLinearVelocity().length()) + double(body->getAngularVelocity().length()) * double(radius);
}

}  // namespace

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
    return 1.5 * std::max(0.0, double(dt)) * (rod.maxNodeSpeed() + otherSpeed) + 0.1 * rod.contactRadius();
}

void RodSystem::collide(RodBody& rod, const btCollisionObjectWrapper* other, const btDispatcherInfo& info) {
    BT_PROFILE("cgarods: rod collision");
    const btCollisionObject* object = other->getCollisionObject();
    const double ahead = lookahead(rod, object, info.m_timeStep);
    const double r = rod.contactRadius();
    btVector3 lo, hi;
    other->getCollisionShape()->getAabb(other->getWorldTransform(), lo, hi);
    const cga::Vec3 grow{r + ahead, r + ahead, r + ahead};
    const cga::Vec3 boxLo = toVec3(lo) - grow, boxHi = toVec3(hi) + grow;

    // Candidates: the nodes of the tree's leaves that reach into the object's box.
    const Rod& rodState = rod.rod();
    std::vector<int> candidates;
    rod.sphereTree().nodesTouchingBox(boxLo, boxHi, r, rodState.positions(), candidates);
    if (candidates.empty()) return;

    // Each candidate's contact sphere against the object, by Bullet's closest-point algorithm for
    // the pair (one algorithm serves all the rod's nodes against this object).
    btSphereShape sphere{btScalar(r)};
    btCollisionObject probe;
    probe.setCollisionShape(&sphere);
    btCollisionObjectWrapper probeWrap(nullptr, &sphere, &probe, probe.getWorldTransform(), -1, -1);
    btCollisionAlgorithm* algorithm = m_dispatcher->findAlgorithm(&probeWrap, other, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
    if (!algorithm) return;
    const btTransform toLocal = object->getWorldTransform().inverse();
    for (int i : candidates) {
        probe.getWorldTransform().setOrigin(toBt(rodState.position(i)));
        NodeQueryResult result(&probeWrap, other, btScalar(ahead));
        algorithm->processCollision(&probeWrap, other, info, &result);
        for (int k = 0; k < result.count(); ++k) {
            const NodeQueryResult::Hit& h = result.hit(k);
            // A moving body that touches a sleeping rod wakes it (Bullet wakes a sleeping body
            // that a kinematic one touches in the same way).
            if (h.distance <= 0 && !rod.isActive() && object->isActive() && !isFixed(object)) rod.activate();
            btVector3 localPoint = toLocal * h.pointOnObject, localNormal = toLocal.getBasis() * h.normal;
            if (k == 0) rod.keepContactPlane(object, i, localPoint, localNormal);  // in the object's frame
            RodBody::PendingContact pc{object, i, localPoint, localNormal, nullptr, -1, -1};
            pc.mainPlane = k == 0;
            rod.pendingContacts().push_back(pc);
        }
    }
    algorithm->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(algorithm);
}

// Contacts between two rods (or a rod and itself): the two sphere trees descended together
// (leaf spheres compared by the CGA sphere-sphere distance), then each node of one leaf against
// each triangle of the other, both ways. A node's contact is against the other rod's surface
// there, moving with it; each rod takes the force on its own nodes (equal and opposite to the
// other's to first order: rod-rod contact is not exactly momentum-conserving).
void RodSystem::collideRods(RodBody& a, RodBody& b, const btDispatcherInfo& info) {
    BT_PROFILE("cgarods: rod-rod collision");
    const double ahead = lookahead(a, &b, info.m_timeStep);
    const bool self = &a == &b;
    const double exclusion2 = a.selfContactExclusion() * a.selfContactExclusion();
    struct Hit {
        int node, triangle;
        double gap;
        cga::Vec3 normal;
    };
    std::vector<Hit> hits[2];  // nodes of a against b's triangles, nodes of b against a's
    auto nodesAgainstTriangles = [&](const RodBody& nodesRod, const SphereTree::Node& nodesLeaf, const RodBody& trisRod,
                                     const SphereTree::Node& trisLeaf, std::vector<Hit>& out) {
        const SphereTree& nt = nodesRod.sphereTree();
        const SphereTree& tt = trisRod.sphereTree();
        const Rod& nr = nodesRod.rod();
        for (int s = nodesLeaf.first; s < nodesLeaf.first + nodesLeaf.count; ++s)
            for (int i : nt.triangles()[static_cast<size_t>(s)])
                for (int t = trisLeaf.first; t < trisLeaf.first + trisLeaf.count; ++t) {
                    const SurfaceTriangle& tri = tt.triangles()[static_cast<size_t>(t)];
                    if (self) {
                        bool near = false;
                        for (int j : tri) {
                            const cga::Vec3 d = nr.restPosition(i) - nr.restPosition(j);
                            near = near || cga::dot(d, d) < exclusion2;
                        }
                        if (near) continue;
                    }
                    const SurfacePoint sp = closestOnTriangle(trisRod.rod(), tri, nr.position(i));
                    // Only the side a triangle faces: behind it a node is inside the other rod
                    // or beside it (at an edge of a section), which the other faces tell apart.
                    if (sp.distance < 0) continue;
                    const double gap = sp.distance - nodesRod.contactRadius();
                    if (gap < ahead) out.push_back({i, t, gap, sp.normal});
                }
    };
    SphereTree::queryPair(a.sphereTree(), b.sphereTree(), ahead, [&](const SphereTree::Node& la, const SphereTree::Node& lb) {
        nodesAgainstTriangles(a, la, b, lb, hits[0]);
        nodesAgainstTriangles(b, lb, a, la, hits[1]);
    });
    RodBody* rods[2] = {&a, &b};
    for (int side = 0; side < 2; ++side) {
        // Per node: the nearest triangle of each distinct normal (neighbouring triangles report
        // the same face or edge).
        std::vector<Hit>& h = hits[side];
        std::sort(h.begin(), h.end(), [](const Hit& x, const Hit& y) {
            return x.node < y.node || (x.node == y.node && (x.gap < y.gap || (x.gap == y.gap && x.triangle < y.triangle)));
        });
        RodBody* other = rods[1 - side];
        size_t begin = 0;
        while (begin < h.size()) {
            size_t end = begin;
            while (end < h.size() && h[end].node == h[begin].node) ++end;
            std::vector<cga::Vec3> kept;
            for (size_t k = begin; k < end && kept.size() < 4; ++k) {
                bool same = false;
                for (const cga::Vec3& n : kept) same = same || cga::dot(n, h[k].normal) > 0.95;
                if (same) continue;
                kept.push_back(h[k].normal);
                const btVector3 zero(0, 0, 0);
                rods[side]->pendingContacts().push_back({other, h[k].node, zero, zero, other, h[k].triangle, -1});
                // Its reaction on the triangle's corners, so that both rods feel the contact.
                for (int corner : other->sphereTree().triangles()[static_cast<size_t>(h[k].triangle)])
                    other->pendingContacts().push_back({rods[side], corner, zero, zero, rods[side], h[k].triangle, h[k].node});
            }
            begin = end;
        }
        if (self) break;  // one pass covers both ways
    }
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
            if (c.body < 0) continue;
            const CouplingBody& b = m_bodies[static_cast<size_t>(c.body)];
            double inertiaBound = 0;
            for (int r = 0; r < 3; ++r)
                inertiaBound = std::max(inertiaBound, std::abs(b.inverseInertia[static_cast<size_t>(3 * r)]) +
                                                          std::abs(b.inverseInertia[static_cast<size_t>(3 * r + 1)]) +
                                                          std::abs(b.inverseInertia[static_cast<size_t>(3 * r + 2)]));
            const cga::Vec3 arm = c.point - b.centre;
            const double weight = b.inverseMass + cga::dot(arm, arm) * inertiaBound;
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
                    auto anchor = rod.anchors().find({p.obstacle, p.node});
                    if (anchor != rod.anchors().end()) {
                        c.anchor = toVec3(anchor->second);
                        c.anchored = true;
                    }
                } else {
                    const btTransform& T = p.object->getWorldTransform();
                    c.point = toVec3(T * p.localPoint);
                    c.normal = toVec3((T.getBasis() * p.localNormal).normalized());
                    c.body = bodyOf(p.object);
                    auto anchor = rod.anchors().find({p.object, p.node});
                    if (anchor != rod.anchors().end()) {
                        c.anchor = toVec3(T * anchor->second);
                        c.anchored = true;
                    }
                }
                if (!p.otherRod) {
                    // Penetration continuity: a contact found again starts no deeper than it
                    // ended the last substep (a new one at its surface). Collision detection
                    // re-evaluates the geometry every substep (a box turning onto an edge gives
                    // a new plane), and a penalty spring found deeper than it was holds energy
                    // nobody put in, enough at a stiff rod's hardness to throw a light body;
                    // the plane is moved back instead (only ever away from the node).
                    const auto prev = rod.contactDepths().find({p.object ? static_cast<const void*>(p.object) : p.obstacle, p.node});
                    const double allowed = prev == rod.contactDepths().end() ? 0.0 : prev->second;
                    const double eps = c.radius - cga::dot(c.normal, r.position(p.node) - c.point);
                    if (eps > allowed) c.point = c.point - (eps - allowed) * c.normal;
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
    {
        BT_PROFILE("cgarods: rod steps");
        for (size_t k = 0; k < m_rods.size(); ++k) {
            RodBody& rod = *m_rods[k];
            if (!m_awake[k]) continue;
            const cga::Vec3 g = toVec3(gravity);
            const cga::Vec3& was = rod.rod().gravity();
            if (g.x != was.x || g.y != was.y || g.z != was.z) rod.rod().setGravity(g);
            rod.rod().setCouplings(&m_bodies, &m_couplings[k]);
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
            auto& depths = rod.contactDepths();
            depths.clear();
            const auto& pending = rod.pendingContacts();
            for (size_t n = 0; n < m_sources[k].size(); ++n) {  // the contacts come first, then attachments
                const NodeCoupling& c = m_couplings[k][n];
                const RodBody::PendingContact& src = pending[static_cast<size_t>(m_sources[k][n])];
                if (c.penetration > 0)
                    contacts.push_back(
                        {src.object, src.obstacle, c.node, toBt(c.point), toBt(c.normal), c.penetration, toBt(c.impulse)});
                if (!src.otherRod) {  // the penetration at the substep's end, the plane moved with its object
                    cga::Vec3 point = c.point + dt * c.velocity;
                    if (c.body >= 0) {
                        const CouplingBody& b = m_bodies[static_cast<size_t>(c.body)];
                        point = c.point + b.displacement + cga::cross(b.rotation, c.point - b.centre);
                    }
                    const double eps = c.radius - cga::dot(c.normal, rod.rod().position(c.node) - point);
                    if (eps > 0) {
                        double& deepest = depths[{src.object ? static_cast<const void*>(src.object) : src.obstacle, c.node}];
                        deepest = std::max(deepest, eps);
                    }
                }
                if (src.obstacle) {  // world anchors, moved with the obstacle to the next substep
                    if (c.anchored) anchors[{src.obstacle, c.node}] = toBt(c.anchor + dt * c.velocity);
                    if (src.mainPlane) planes[{src.obstacle, c.node}] = src.obstaclePlane;
                } else if (!src.otherRod) {
                    if (c.anchored) anchors[{src.object, c.node}] = src.object->getWorldTransform().inverse() * toBt(c.anchor);
                    if (src.mainPlane) planes[{src.object, c.node}] = {src.localPoint, src.localNormal};
                }
            }
            rod.pendingContacts().clear();
            rod.rod().setCouplings(nullptr, nullptr);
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

// --- RodDynamicsWorld ------------------------------------------------------------------------

RodDynamicsWorld::RodDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* pairCache,
                                   btConstraintSolver* constraintSolver, btCollisionConfiguration* collisionConfiguration)
    : btDiscreteDynamicsWorld(dispatcher, pairCache, constraintSolver, collisionConfiguration), m_rods(this) {}

RodDynamicsWorld::~RodDynamicsWorld() = default;

void RodDynamicsWorld::addRod(RodBody* rod, int group, int mask) {
    if (!rod) throw std::invalid_argument("RodDynamicsWorld::addRod: the rod is null");
    m_rods.addRod(rod);
    addCollisionObject(rod, group, mask);
}

void RodDynamicsWorld::removeRod(RodBody* rod) {
    m_rods.removeRod(rod);
    btCollisionWorld::removeCollisionObject(rod);
}

void RodDynamicsWorld::removeCollisionObject(btCollisionObject* object) {
    if (RodBody* rod = RodBody::upcast(object)) {
        removeRod(rod);
        return;
    }
    m_rods.objectRemoved(object);
    btDiscreteDynamicsWorld::removeCollisionObject(object);
}

void RodDynamicsWorld::removeRigidBody(btRigidBody* body) {
    m_rods.objectRemoved(body);
    btDiscreteDynamicsWorld::removeRigidBody(body);
}

void RodDynamicsWorld::internalSingleStepSimulation(btScalar timeStep) {
    m_rods.refit(timeStep);  // the rods' AABBs for this substep's collision detection
    btDiscreteDynamicsWorld::internalSingleStepSimulation(timeStep);
}

void RodDynamicsWorld::solveConstraints(btContactSolverInfo& solverInfo) {
    m_rods.step(solverInfo.m_timeStep, getGravity());
    btDiscreteDynamicsWorld::solveConstraints(solverInfo);
}

void RodDynamicsWorld::updateActivationState(btScalar timeStep) {
    btDiscreteDynamicsWorld::updateActivationState(timeStep);
    m_rods.updateActivation(timeStep);
}

// --- RodAction -------------------------------------------------------------------------------

RodAction::RodAction(btDiscreteDynamicsWorld* world)
    : m_world(world ? world : throw std::invalid_argument("RodAction: the world is null")), m_rods(world) {}

RodAction::~RodAction() = default;

void RodAction::addRod(RodBody* rod, int group, int mask) {
    if (!rod) throw std::invalid_argument("RodAction::addRod: the rod is null");
    m_rods.addRod(rod);
    m_world->addCollisionObject(rod, group, mask);
}

void RodAction::removeRod(RodBody* rod) {
    m_rods.removeRod(rod);
    m_world->removeCollisionObject(rod);
}

void RodAction::updateAction(btCollisionWorld*, btScalar deltaTimeStep) {
    m_rods.step(deltaTimeStep, m_world->getGravity());
    m_rods.updateActivation(deltaTimeStep);
    m_rods.refit(deltaTimeStep);
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
