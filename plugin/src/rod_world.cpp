// Rods in a Bullet world: the rods' collision algorithm, their coupling with rigid bodies, the
// world and the action (see rod_world.h for the order of a substep).
#include "cgarods/rod_world.h"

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

// The key of a contact's memory and friction anchor: its node, or for a point of a surface
// triangle nodeCount() plus the triangle's nearest node (a collider's edge moving along the rod
// passes from triangle to triangle and keeps its memory).
int memoryKey(const RodBody& rod, const RodBody::PendingContact& p) {
    if (p.triangle < 0) return p.node;
    const SurfaceTriangle& tri = rod.sphereTree().triangles()[static_cast<size_t>(p.triangle)];
    const size_t k = static_cast<size_t>(std::max_element(p.weights.begin(), p.weights.end()) - p.weights.begin());
    return rod.rod().nodeCount() + tri[k];
}

const void* contactObject(const RodBody::PendingContact& p) {
    return p.object ? static_cast<const void*>(p.object) : p.obstacle;
}

// The world plane of a remembered contact (a body's moved with it since; an obstacle's kept in
// the world, moved with it when remembered).
void rememberedPlane(const RodBody::PendingContact& p, const RodBody::ContactMemory::Plane& m, cga::Vec3& point,
                     cga::Vec3& normal) {
    if (p.object) {
        const btTransform& T = p.object->getWorldTransform();
        point = toVec3(T * m.localPoint);
        normal = toVec3(T.getBasis() * m.localNormal);
    } else {
        point = toVec3(m.localPoint);
        normal = toVec3(m.localNormal);
    }
}

// Depth continuity (see rod_body.h): the new contact's spring starts as deep as the remembered
// one would be now (its plane moved with its body, less what it still forgave), not deeper: the
// rest is new geometry, forgiven, and recedes at the recovery speed. A contact with nothing
// remembered starts at the surface, its depth receding likewise.
void forgiveNewGeometry(RodBody& rod, const RodBody::PendingContact& p, NodeCoupling& c) {
    const cga::Vec3 x = rod.rod().couplingPoint(c);
    const double depth = c.radius - cga::dot(c.normal, x - c.point);
    double carried = 0;  // the remembered spring's depth now
    const auto& memory = rod.contactMemory();
    std::array<int, 3> keys{memoryKey(rod, p), -1, -1};
    if (p.triangle >= 0) {
        const SurfaceTriangle& tri = rod.sphereTree().triangles()[static_cast<size_t>(p.triangle)];
        for (size_t k = 0, n = 1; k < 3; ++k)
            if (rod.rod().nodeCount() + tri[k] != keys[0]) keys[n++] = rod.rod().nodeCount() + tri[k];
    }
    bool found = false;
    for (int key : keys) {
        if (key < 0 || found) continue;
        const auto it = memory.find({contactObject(p), key});
        if (it == memory.end()) continue;
        for (int k = 0; k < it->second.count && !found; ++k) {
            cga::Vec3 point, normal;
            rememberedPlane(p, it->second.planes[k], point, normal);
            if (cga::dot(normal, c.normal) < 0.9) continue;  // another face
            found = true;
            carried = std::max(0.0, c.radius - cga::dot(normal, x - point) - it->second.planes[k].offset);
            // The held force only where the contact is the same one: the same node, or the same
            // triangle, on the same face (18 degrees) near where it was (a tenth of the section).
            const cga::Vec3 moved = point - c.point;
            if (p.triangle == it->second.planes[k].triangle && cga::dot(normal, c.normal) > 0.95 &&
                cga::dot(moved, moved) < 0.01 * rod.section() * rod.section())
                c.pressure = it->second.planes[k].pressure;
        }
    }
    c.offset = std::max(0.0, depth - carried);
    c.recoverySpeed = rod.penetrationRecoverySpeed();
}

constexpr double kPressureGain = 0.1;
// A light body's contacts together: at most this share of the rod's omega_max^2 (see
// softenLightBodies).
constexpr double kLightShare = 0.1;

// The force a contact holds into the next substep: what it held, plus half of k times the depth
// its spring ended with (less when it ended apart), never below zero: Uzawa's update of an
// augmented Lagrangian at half step, which converges on the contact force in a few substeps
// without stiffening the spring (the rod's stable step does not change).
double nextPressure(const NodeCoupling& c) { return std::max(0.0, c.pressure + kPressureGain * c.hardness * c.depth); }

// Remembers a contact's true plane and what it still forgives at the substep's end.
void rememberContact(RodBody& rod, const RodBody::PendingContact& p, const NodeCoupling& c, double dt) {
    RodBody::ContactMemory& m = rod.contactMemory()[{contactObject(p), memoryKey(rod, p)}];
    if (m.count >= 4) return;
    RodBody::ContactMemory::Plane& plane = m.planes[m.count++];
    plane.offset = std::max(0.0, c.offset - c.recoverySpeed * dt);
    plane.pressure = nextPressure(c);
    plane.triangle = p.triangle;
    rod.setPressureReach(std::max(rod.pressureReach(), plane.pressure / c.hardness));
    if (p.object) {
        plane.localPoint = p.localPoint;
        plane.localNormal = p.localNormal;
    } else {
        plane.localPoint = toBt(c.point + dt * c.velocity);
        plane.localNormal = toBt(c.normal);
    }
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
    // At least half a millimetre: a resting contact is still found after a substep's jitter.
    return 1.5 * std::max(0.0, double(dt)) * (rod.maxNodeSpeed() + otherSpeed) + std::max(rod.contactRadius(), 5e-4) +
           rod.pressureReach();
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
    std::vector<int>& candidates = m_scratchNodes;
    candidates.clear();
    rod.sphereTree().nodesTouchingBox(boxLo, boxHi, r, rodState.positions(), candidates);  // may be none: a fin between nodes
    const btTransform toLocal = object->getWorldTransform().inverse();
    auto wake = [&](double distance) {
        // A moving body that touches a sleeping rod wakes it (Bullet wakes a sleeping body that
        // a kinematic one touches in the same way).
        if (distance <= 0 && !rod.isActive() && object->isActive() && !isFixed(object)) rod.activate();
    };

    // Each candidate's contact sphere against the object, by Bullet's closest-point algorithm for
    // the pair (one algorithm serves all the rod's nodes against this object). Each node's least
    // gap is kept for the triangles below.
    std::vector<double>& gaps = m_scratchGaps;
    gaps.assign(static_cast<size_t>(rodState.nodeCount()), INFINITY);
    {
        btSphereShape sphere{btScalar(r)};
        btCollisionObject probe;
        probe.setCollisionShape(&sphere);
        btCollisionObjectWrapper probeWrap(nullptr, &sphere, &probe, probe.getWorldTransform(), -1, -1);
        btCollisionAlgorithm* algorithm = m_dispatcher->findAlgorithm(&probeWrap, other, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
        if (!algorithm) return;
        for (int i : candidates) {
            probe.getWorldTransform().setOrigin(toBt(rodState.position(i)));
            NodeQueryResult result(&probeWrap, other, btScalar(ahead));
            algorithm->processCollision(&probeWrap, other, info, &result);
            for (int k = 0; k < result.count(); ++k) {
                const NodeQueryResult::Hit& h = result.hit(k);
                const double gap = double(h.distance);
                wake(gap);
                gaps[static_cast<size_t>(i)] = std::min(gaps[static_cast<size_t>(i)], gap);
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

    // The surface triangles against the object: an edge or corner of it that comes between the
    // nodes (a box's edge across a coarse rod, a thin fin, a cone's apex) is nearer to a
    // triangle than to any of its corners. A plane has none.
    // A plane has none. Meshes and heightfields are left to the nodes too (stated limit): GJK
    // between a rod triangle and each mesh triangle gives one arbitrary point where they lie flat
    // on each other, and the rod never settled on a mesh with them.
    if (other->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE || other->getCollisionShape()->isConcave()) return;
    const SphereTree& tree = rod.sphereTree();
    btTriangleShape triangle(btVector3(0, 0, 0), btVector3(1, 0, 0), btVector3(0, 1, 0));
    triangle.setMargin(0);
    btCollisionObject probe;
    probe.setCollisionShape(&triangle);
    btCollisionObjectWrapper probeWrap(nullptr, &triangle, &probe, probe.getWorldTransform(), -1, -1);
    btCollisionAlgorithm* algorithm = m_dispatcher->findAlgorithm(&probeWrap, other, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
    if (!algorithm) return;
    btVoronoiSimplexSolver barycentric;
    const double tolerance = 0.25 * r;
    const bool compound = other->getCollisionShape()->isCompound();
    const btConvexShape* convex = other->getCollisionShape()->isConvex()
                                      ? static_cast<const btConvexShape*>(other->getCollisionShape())
                                      : nullptr;
    const btTransform& T = other->getWorldTransform();
    const bool round = convex && !other->getCollisionShape()->isPolyhedral();
    // A box's features are probed one by one below (corners, edges); GJK's single point per
    // triangle would jump about a face lying flat on it.
    if (other->getCollisionShape()->getShapeType() != BOX_SHAPE_PROXYTYPE) tree.query([&](const cga::Vec3& c, double radius) { return sphereTouchesBox(c, radius, boxLo, boxHi); },
               [&](const SphereTree::Node& leaf) {
                   for (int t = leaf.first; t < leaf.first + leaf.count; ++t) {
                       const SurfaceTriangle& tri = tree.triangles()[static_cast<size_t>(t)];
                       // A feature is new only where the triangle is nearer than its corners'
                       // contacts make it (their gaps interpolated at the point, a corner out
                       // of reach counting as the look-ahead): a flat face under the triangle is
                       // the corners' already.
                       std::array<double, 3> cornerGaps;
                       for (size_t k = 0; k < 3; ++k) cornerGaps[k] = std::min(double(ahead), gaps[static_cast<size_t>(tri[k])]);
                       // Against a round body (no edges, no corners) the triangle is new only
                       // where it is nearer than all its corners: its surface bulges between
                       // nodes but never comes down on a touching corner's triangle unseen.
                       auto isNew = [&](double gap, const btScalar* w) {
                           if (round) return gap < std::min({cornerGaps[0], cornerGaps[1], cornerGaps[2]}) - tolerance;
                           return gap < double(w[0]) * cornerGaps[0] + double(w[1]) * cornerGaps[1] + double(w[2]) * cornerGaps[2] - tolerance;
                       };
                       btVector3 v[3];
                       for (int k = 0; k < 3; ++k) v[k] = toBt(rodState.position(tri[static_cast<size_t>(k)]));
                       btVector3 face = (v[1] - v[0]).cross(v[2] - v[0]);
                       if (!(face.length2() > btScalar(0))) continue;
                       face.normalize();
                       // A round body's deepest point through the face (its support point along
                       // the inward normal) when it lies over the triangle: the push is then into
                       // the face, where GJK/EPA's least separation of a flat triangle may slide
                       // it sideways instead. (A polyhedron's support point jumps between its
                       // corners as it rocks; its corners are probed one by one below.)
                       if (round) {
                           const btVector3 s = T * convex->localGetSupportingVertex(T.getBasis().transpose() * -face);
                           btSubSimplexClosestResult bc;
                           barycentric.closestPtPointTriangle(s, v[0], v[1], v[2], bc);
                           const double height = double(face.dot(s - v[0]));  // < 0: inside
                           bool over = true;
                           for (int k = 0; k < 3; ++k) over = over && bc.m_barycentricCoords[k] > btScalar(1e-6);
                           const double gap = height - r;
                           if (over && gap < ahead && height > -0.5 * rod.section()) {
                               if (isNew(gap, bc.m_barycentricCoords)) {
                                   wake(gap);
                                   RodBody::PendingContact pc{object, tri[0], toLocal * s, toLocal.getBasis() * -face, nullptr, -1, -1};
                                   pc.triangle = t;
                                   for (size_t w = 0; w < 3; ++w) pc.weights[w] = double(bc.m_barycentricCoords[w]);
                                   rod.pendingContacts().push_back(pc);
                               }
                               continue;
                           }
                       }
                       // The triangle as it is; where its nearest point is a corner (which the
                       // node's own contact holds) a second time shrunk by a tenth towards its
                       // centre, so that a touching corner does not hide an edge coming down
                       // between nodes (GJK reports one nearest point per triangle).
                       const btVector3 centre = (v[0] + v[1] + v[2]) / btScalar(3);
                       for (int pass = 0; pass < 2; ++pass) {
                           const btScalar scale = pass == 0 ? btScalar(1) : btScalar(0.9);
                           for (int k = 0; k < 3; ++k) triangle.m_vertices1[k] = centre + (v[k] - centre) * scale;
                           NodeQueryResult result(&probeWrap, other, btScalar(ahead));
                           algorithm->processCollision(&probeWrap, other, info, &result);
                           bool atCorner = false;
                           for (int k = 0; k < result.count(); ++k) {
                               const NodeQueryResult::Hit& h = result.hit(k);
                               // The triangle's own gap is its distance less the skin.
                               const double gap = double(h.distance) - r;
                               // Against a compound, only a push into the triangle's face (within
                               // 60 degrees of its inward normal; the triangles are outward): a
                               // sideways one is an internal face, the seam of two children.
                               if (compound && !(h.normal.dot(-face) > btScalar(0.5))) continue;
                               const btVector3 onTriangle = h.pointOnObject + h.normal * h.distance;
                               btSubSimplexClosestResult bc;
                               barycentric.closestPtPointTriangle(onTriangle, v[0], v[1], v[2], bc);
                               const btScalar* w = bc.m_barycentricCoords;
                               atCorner = atCorner || std::max({w[0], w[1], w[2]}) > btScalar(0.95);
                               if (!isNew(gap, w)) continue;  // its corners touch first
                               wake(gap);
                               RodBody::PendingContact pc{object, tri[0], toLocal * h.pointOnObject,
                                                          toLocal.getBasis() * h.normal, nullptr, -1, -1};
                               pc.triangle = t;
                               for (size_t k2 = 0; k2 < 3; ++k2) pc.weights[k2] = std::clamp(double(w[k2]), 0.0, 1.0);
                               const double sum = pc.weights[0] + pc.weights[1] + pc.weights[2];
                               if (!(sum > 0)) continue;
                               for (double& x : pc.weights) x /= sum;
                               rod.pendingContacts().push_back(pc);
                           }
                           if (!atCorner || round) break;
                       }
                   }
               });
    algorithm->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(algorithm);

    // A polyhedron's corners against the triangles: a corner that pokes into the rod's surface
    // presses the triangle it is under (GJK's least separation of a flat triangle and the body
    // may slide the triangle sideways off the corner instead).
    collideCorners(rod, object, other->getCollisionShape(), other->getWorldTransform(), ahead);
}

void RodSystem::collideCorners(RodBody& rod, const btCollisionObject* object, const btCollisionShape* shape,
                               const btTransform& T, double ahead) {
    if (const auto* compound = dynamic_cast<const btCompoundShape*>(shape)) {
        for (int k = 0; k < compound->getNumChildShapes(); ++k)
            collideCorners(rod, object, compound->getChildShape(k), T * compound->getChildTransform(k), ahead);
        return;
    }
    const auto* poly = shape->getShapeType() == BOX_SHAPE_PROXYTYPE || shape->getShapeType() == CONVEX_HULL_SHAPE_PROXYTYPE
                           ? static_cast<const btPolyhedralConvexShape*>(shape)
                           : nullptr;
    if (!poly) return;
    const Rod& state = rod.rod();
    const SphereTree& tree = rod.sphereTree();
    // Features are probed up to a tenth of the section (at least 2 mm) behind the face: an edge
    // or corner is found as it comes (the look-ahead), and a deep overlap (a rod spawned inside a
    // box) is the nodes' to resolve, where an edge through the rod's middle would push its faces
    // every way.
    const double r = rod.contactRadius(), deepest = std::max(0.1 * rod.section(), 2e-3);
    const btTransform toLocal = object->getWorldTransform().inverse();
    btVoronoiSimplexSolver closest;
    // f(t, tri, x, face) for each surface triangle whose leaf reaches into [lo, hi] grown by the
    // probe's reach: its index, nodes, corners and unit outward normal.
    auto forTrianglesNear = [&](const cga::Vec3& lo, const cga::Vec3& hi, auto&& f) {
        const cga::Vec3 reach{deepest + ahead, deepest + ahead, deepest + ahead};
        tree.query([&](const cga::Vec3& centre, double radius) { return sphereTouchesBox(centre, radius, lo - reach, hi + reach); },
                   [&](const SphereTree::Node& leaf) {
                       for (int t = leaf.first; t < leaf.first + leaf.count; ++t) {
                           const SurfaceTriangle& tri = tree.triangles()[static_cast<size_t>(t)];
                           btVector3 x[3];
                           for (int k = 0; k < 3; ++k) x[k] = toBt(state.position(tri[static_cast<size_t>(k)]));
                           btVector3 face = (x[1] - x[0]).cross(x[2] - x[0]);
                           if (!(face.length2() > btScalar(0))) continue;
                           f(t, tri, x, face.normalized());
                       }
                   });
    };
    // A contact of the body's point over triangle t, pushing into its face, where the point comes
    // nearer than the triangle's nodes do (their gaps interpolated there: a box lying flat on
    // nodes is theirs), behind the face (inside the rod) or within the look-ahead in front.
    auto addContact = [&](int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face,
                          const btVector3& point) {
        btSubSimplexClosestResult bc;
        closest.closestPtPointTriangle(point, x[0], x[1], x[2], bc);
        const double height = double(face.dot(point - x[0]));
        if (height > ahead + r || height < -deepest) return;
        double nodesGap = 0;
        for (size_t k = 0; k < 3; ++k)
            nodesGap += double(bc.m_barycentricCoords[k]) * std::min(ahead, m_scratchGaps[static_cast<size_t>(tri[k])]);
        if (!(height - r < nodesGap - 0.25 * r)) return;
        RodBody::PendingContact pc{object, tri[0], toLocal * point, toLocal.getBasis() * -face, nullptr, -1, -1};
        pc.triangle = t;
        for (size_t w = 0; w < 3; ++w) pc.weights[w] = std::clamp(double(bc.m_barycentricCoords[w]), 0.0, 1.0);
        const double sum = pc.weights[0] + pc.weights[1] + pc.weights[2];
        if (!(sum > 0)) return;
        for (double& w : pc.weights) w /= sum;
        rod.pendingContacts().push_back(pc);
    };
    for (int v = 0; v < poly->getNumVertices(); ++v) {
        btVector3 local;
        poly->getVertex(v, local);
        const btVector3 corner = T * local;
        forTrianglesNear(toVec3(corner), toVec3(corner),
                         [&](int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face) {
                             // Only a corner over the triangle's interior.
                             btSubSimplexClosestResult bc;
                             closest.closestPtPointTriangle(corner - face * face.dot(corner - x[0]), x[0], x[1], x[2], bc);
                             for (int k = 0; k < 3; ++k)
                                 if (!(bc.m_barycentricCoords[k] > btScalar(1e-6))) return;
                             addContact(t, tri, x, face, corner);
                         });
    }
    // A box's edges where they cross a triangle's footprint (its prism along the face normal):
    // the points where an edge enters and leaves it (a fin's top edges across a coarse rod, a
    // box's edge across it). The edge's own ends inside the footprint are the corners above. The
    // height along an edge is linear, so its deepest point over the triangle is one of these two.
    if (shape->getShapeType() != BOX_SHAPE_PROXYTYPE) return;
    for (int e = 0; e < poly->getNumEdges(); ++e) {
        btVector3 la, lb;
        poly->getEdge(e, la, lb);
        const btVector3 a = T * la, b = T * lb;
        const cga::Vec3 ca = toVec3(a), cb = toVec3(b);
        const cga::Vec3 lo{std::min(ca.x, cb.x), std::min(ca.y, cb.y), std::min(ca.z, cb.z)};
        const cga::Vec3 hi{std::max(ca.x, cb.x), std::max(ca.y, cb.y), std::max(ca.z, cb.z)};
        forTrianglesNear(lo, hi, [&](int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face) {
            // Clip the edge to the prism: inside every side plane of the triangle.
            double t0 = 0, t1 = 1;
            for (int k = 0; k < 3 && t0 <= t1; ++k) {
                const btVector3& p = x[k];
                const btVector3 inward = face.cross(x[(k + 1) % 3] - p);  // towards the inside
                const double da = double(inward.dot(a - p)), db = double(inward.dot(b - p));
                if (da < 0 && db < 0) t1 = -1;
                else if (da < 0) t0 = std::max(t0, da / (da - db));
                else if (db < 0) t1 = std::min(t1, da / (da - db));
            }
            if (!(t0 <= t1)) return;
            for (double tc : {t0, t1})
                if (tc > 1e-9 && tc < 1 - 1e-9) addContact(t, tri, x, face, a + (b - a) * btScalar(tc));  // not an end
        });
    }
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
    const double behindLimit[2] = {0.25 * a.section(), 0.25 * b.section()};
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
                    // Behind a triangle a node is inside the other rod or beside it (at an edge
                    // of a section, which the other faces tell apart): only a node that projects
                    // into the triangle's interior and is less than a quarter of the other rod's
                    // section deep counts as inside.
                    if (sp.distance < 0 && (sp.distance < -behindLimit[&trisRod == &a ? 0 : 1] ||
                                            !(std::min({sp.weights[0], sp.weights[1], sp.weights[2]}) > 1e-9)))
                        continue;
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

// A node's contacts together damped no more than twice critical (at the rod's damping ratio):
// each contact is damped for its own spring on the node's mass, and a node under several (its own
// contact, the triangles' around it) would be damped sqrt(n) times more than critical, which
// shortens the explicit stable step up to threefold for nothing (eq. 20's damping is not physics
// to keep but a way to stop the contact's bounce). Once critical left a rod rocking on a
// heightfield in float Bullet (its GJK noise undamped); twice holds it.
void limitNodeDamping(const RodBody& rod, std::vector<NodeCoupling>& couplings, std::vector<double>& sums) {
    const auto& masses = rod.rod().settings().masses();
    sums.assign(2 * masses.size(), 0.0);  // per node: sum k, sum c
    auto forNodes = [](const NodeCoupling& c, auto&& f) {
        if (!c.onTriangle()) return f(c.node, 1.0);
        for (size_t k = 0; k < 3; ++k)
            if (c.weights[k] > 0) f(c.nodes[k], c.weights[k]);
    };
    for (const NodeCoupling& c : couplings) {
        if (c.kind != NodeCoupling::Kind::Contact || !c.reachable) continue;
        forNodes(c, [&](int i, double w) {
            sums[2 * static_cast<size_t>(i)] += w * c.hardness;
            sums[2 * static_cast<size_t>(i) + 1] += w * c.damping;
        });
    }
    const double ratio = rod.contactDampingRatio();
    for (NodeCoupling& c : couplings) {
        if (c.kind != NodeCoupling::Kind::Contact || !c.reachable) continue;
        double scale = 1.0;
        forNodes(c, [&](int i, double) {
            const size_t n = static_cast<size_t>(i);
            const double critical = 2.0 * 2.0 * ratio * std::sqrt(sums[2 * n] * masses[n]);  // twice critical
            if (sums[2 * n + 1] > critical) scale = std::min(scale, critical / sums[2 * n + 1]);
        });
        c.damping *= scale;
    }
}

// The effective lever of a coupling on its body: the body's inverse mass plus its inverse
// inertia at the lever arm (bounded by the largest row sum of I^-1), 1/kg.
double bodyWeight(const CouplingBody& b, const cga::Vec3& point) {
    double inertiaBound = 0;
    for (size_t r = 0; r < 3; ++r)
        inertiaBound = std::max(inertiaBound, std::abs(b.inverseInertia[3 * r]) + std::abs(b.inverseInertia[3 * r + 1]) +
                                                  std::abs(b.inverseInertia[3 * r + 2]));
    const cga::Vec3 arm = point - b.centre;
    return b.inverseMass + cga::dot(arm, arm) * inertiaBound;
}

// A light body on a stiff rod: its contacts together would oscillate at omega^2 = sum k w (w the
// body's weight above), far above the rod's own highest frequency, and the rod would take that
// many more steps (a 0.1 kg box on a steel bar: 20,000 a substep). Their hardness is scaled down
// so that the sum stays within a tenth of omega_max^2 of the stiffest rod touching the body: the
// rod's stable step shrinks by 5% at most for it. The held force of rod_body.h carries a
// steady load all the same; only an impact meets the softer spring.
void RodSystem::softenLightBodies() {
    // Per body: sum k w, sum c w and the limit of the first.
    std::vector<double>& sums = m_scratchGaps;
    sums.assign(3 * m_bodies.size(), 0.0);
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!m_awake[k]) continue;
        const double omega = m_rods[k]->rod().settings().maxAngularFrequency();
        for (const NodeCoupling& c : m_couplings[k]) {
            if (c.body < 0 || c.kind != NodeCoupling::Kind::Contact || !c.reachable) continue;
            const size_t b = static_cast<size_t>(c.body);
            const double w = bodyWeight(m_bodies[b], c.point);
            sums[3 * b] += c.hardness * w;
            sums[3 * b + 1] += c.damping * w;
            sums[3 * b + 2] = std::max(sums[3 * b + 2], kLightShare * omega * omega);
        }
    }
    // The scale may fall at once but rise by 5% a substep only: a spring made harder at the depth
    // it holds puts energy in (contacts come and go as a body settles, and with them the sum).
    std::unordered_map<const btCollisionObject*, double> scales;
    std::vector<double> bodyScale(m_bodies.size(), 1.0);
    for (size_t b = 0; b < m_bodies.size(); ++b) {
        const double rate = sums[3 * b], limit = sums[3 * b + 2];
        double scale = rate > limit ? limit / rate : 1.0;
        const auto last = m_bodyScales.find(m_bodyObjects[b]);
        if (last != m_bodyScales.end()) scale = std::min(scale, 1.05 * last->second);
        bodyScale[b] = scale;
        if (scale < 1.0) scales.emplace(m_bodyObjects[b], scale);
    }
    m_bodyScales = std::move(scales);
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!m_awake[k]) continue;
        for (NodeCoupling& c : m_couplings[k]) {
            if (c.body < 0 || c.kind != NodeCoupling::Kind::Contact) continue;
            const size_t b = static_cast<size_t>(c.body);
            c.hardness *= bodyScale[b];
            // The body's side of the damping no more than critical for the springs it then has
            // together (2 sqrt(sum k w), in the same rate terms).
            const double damping = 2.0 * std::sqrt(bodyScale[b] * sums[3 * b]);
            if (sums[3 * b + 1] > damping) c.damping *= damping / sums[3 * b + 1];
        }
    }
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
