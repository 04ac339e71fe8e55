// The rods' contact rules (see contact_rules.h and rod_body.h): contact memory, depth continuity
// without a ratchet, the held force, a node's damping, light bodies' softened contacts.
#include "contact_rules.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <unordered_map>

#include "cgarods/bullet/rod_world.h"
#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using detail::ContactMemory;
using detail::PendingContact;

namespace {

const void* contactObject(const PendingContact& p) {
    return p.object ? static_cast<const void*>(p.object) : p.obstacle;
}

// The world plane of a remembered contact (a body's moved with it since, T its pose; an
// obstacle's kept in the world, moved with it when remembered).
void rememberedPlane(const PendingContact& p, const ContactMemory::Plane& m, const btTransform& T, cga::Vec3& point,
                     cga::Vec3& normal) {
    if (p.object) {
        point = toVec3(T * m.localPoint);
        normal = toVec3(T.getBasis() * m.localNormal);
    } else {
        point = toVec3(m.localPoint);
        normal = toVec3(m.localNormal);
    }
}

constexpr double kPressureGain = 0.1;
// A light body's contacts together: at most this share of the rod's omega_max^2 (see
// softenLightBodies).
constexpr double kLightShare = 0.1;

// The force a contact holds into the next substep: what it held, plus a tenth of k times the depth
// its spring ended with (less when it ended apart), never below zero: Uzawa's update of an
// augmented Lagrangian at a tenth of a step, which converges on the contact force within tens of
// substeps without stiffening the spring (the rod's stable step does not change).
double nextPressure(const NodeCoupling& c) { return std::max(0.0, c.pressure + kPressureGain * c.hardness * c.depth); }

}  // namespace

namespace detail {

void RodContactState::keepContactPlane(const void* object, int node, double contactRadius, btVector3& point,
                                       btVector3& normal) const {
    const auto last = planes.find({object, node});
    if (last == planes.end()) return;
    // 5% of the contact radius, and at least 0.1 mm: float Bullet's GJK wanders by about that.
    if ((last->second.localPoint - point).length() < btScalar(std::max(0.05 * contactRadius, 1e-4)) &&
        last->second.localNormal.dot(normal) > btScalar(0.9995)) {
        point = last->second.localPoint;
        normal = last->second.localNormal;
    }
}

void RodContactState::forget(const void* object) {
    pending.erase(std::remove_if(pending.begin(), pending.end(),
                                 [&](const PendingContact& p) {
                                     return static_cast<const void*>(p.object) == object || p.obstacle == object;
                                 }),
                  pending.end());
    auto drop = [object](auto& map) {
        for (auto it = map.begin(); it != map.end();) it = it->first.first == object ? map.erase(it) : ++it;
    };
    drop(anchors);
    drop(planes);
    drop(memory);
    detected.erase(std::remove(detected.begin(), detected.end(), object), detected.end());
}

bool isFixed(const btCollisionObject* object) { return object->isStaticObject() && !object->isKinematicObject(); }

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
int memoryKey(const RodBody& rod, const PendingContact& p) {
    if (p.triangle < 0) return p.node;
    const SurfaceTriangle& tri = rod.sphereTree().triangles()[static_cast<size_t>(p.triangle)];
    const size_t k = static_cast<size_t>(std::max_element(p.weights.begin(), p.weights.end()) - p.weights.begin());
    return rod.rod().nodeCount() + tri[k];
}

// Depth continuity (see rod_body.h): the new contact's spring starts as deep as the remembered
// one would be now (its plane moved with its body, less what it still forgave), not deeper: the
// rest is new geometry, forgiven, and recedes at the recovery speed. A contact with nothing
// remembered starts at the surface, its depth receding likewise.
void forgiveNewGeometry(const RodBody& rod, const RodContactState& state, const PendingContact& p, NodeCoupling& c,
                        const btTransform& objectPose) {
    const cga::Vec3 x = rod.rod().couplingPoint(c);
    const double depth = c.radius - cga::dot(c.normal, x - c.point);
    double carried = 0;  // the remembered spring's depth now
    const auto& memory = state.memory;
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
            rememberedPlane(p, it->second.planes[k], objectPose, point, normal);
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

// Remembers a contact's true plane and what it still forgives at the substep's end.
void rememberContact(const RodBody& rod, RodContactState& state, const PendingContact& p, const NodeCoupling& c, double dt) {
    ContactMemory& m = state.memory[{contactObject(p), memoryKey(rod, p)}];
    if (m.count >= 4) return;
    ContactMemory::Plane& plane = m.planes[m.count++];
    plane.offset = std::max(0.0, c.offset - c.recoverySpeed * dt);
    plane.pressure = nextPressure(c);
    plane.triangle = p.triangle;
    state.pressureReach = std::max(state.pressureReach, plane.pressure / c.hardness);
    if (p.object) {
        plane.localPoint = p.localPoint;
        plane.localNormal = p.localNormal;
    } else {
        plane.localPoint = toBt(c.point + dt * c.velocity);
        plane.localNormal = toBt(c.normal);
    }
}

namespace {

// Calls f(node, weight) for each node a coupling's side acts on (with a positive weight).
template <class F>
void forCouplingNodes(bool onTriangle, int node, const std::array<int, 3>& nodes, const std::array<double, 3>& weights, F&& f) {
    if (!onTriangle) return f(node, 1.0);
    for (size_t k = 0; k < 3; ++k)
        if (weights[k] > 0) f(nodes[k], weights[k]);
}

// The least factor of the nodes a contact acts on, on both rods of a rod-rod contact.
double leastScale(const NodeCoupling& c, const std::vector<double>& scales,
                  const std::function<const std::vector<double>*(const Rod*)>& otherScales) {
    double scale = 1.0;
    forCouplingNodes(c.onTriangle(), c.node, c.nodes, c.weights,
                     [&](int i, double) { scale = std::min(scale, scales[static_cast<size_t>(i)]); });
    if (const std::vector<double>* other = c.other ? otherScales(c.other) : nullptr)
        forCouplingNodes(true, c.otherNodes[0], c.otherNodes, c.otherWeights,
                         [&](int i, double) { scale = std::min(scale, (*other)[static_cast<size_t>(i)]); });
    return scale;
}

bool counts(const NodeCoupling& c) { return c.kind == NodeCoupling::Kind::Contact && c.reachable; }

}  // namespace

// Rod-rod contacts on a node together no harder than eight times the rod's contact hardness. One
// crossing of two rods is found as several points (nodes on faces, edge points, the reactions of
// both), and their springs in parallel would stiffen the contact, and shorten the explicit
// stable step, by their number (many_rods: 226 rod steps a frame with the edge points, 132
// without, 147 with this limit). Softer let rods falling on rods sink into each other: at most
// 1.16 mm with eight (double and float Bullet, many_rods and a pile), 2.95 mm with four (float),
// 2.1 mm with two.
void nodeHardnessScales(const RodBody& rod, const std::vector<NodeCoupling>& couplings, std::vector<double>& scales) {
    const size_t n = static_cast<size_t>(rod.rod().nodeCount());
    scales.assign(n, 0.0);  // per node: sum k; then the scale
    for (const NodeCoupling& c : couplings)
        if (counts(c) && c.other)
            forCouplingNodes(c.onTriangle(), c.node, c.nodes, c.weights,
                             [&](int i, double w) { scales[static_cast<size_t>(i)] += w * c.hardness; });
    const double limit = 8.0 * rod.rod().contact().hardness;
    for (double& s : scales) s = s > limit ? limit / s : 1.0;
}

void limitRodRodHardness(std::vector<NodeCoupling>& couplings, const std::vector<double>& scales,
                         const std::function<const std::vector<double>*(const Rod*)>& otherScales) {
    for (NodeCoupling& c : couplings) {
        if (!counts(c) || !c.other) continue;
        const double scale = leastScale(c, scales, otherScales);
        c.hardness *= scale;
        c.damping *= std::sqrt(scale);  // the same damping ratio
    }
}

// A node's contacts together damped no more than twice critical (at the rod's damping ratio):
// each contact is damped for its own spring on the node's mass, and a node under several (its own
// contact, the triangles' around it) would be damped sqrt(n) times more than critical, which
// shortens the explicit stable step up to threefold for nothing (eq. 20's damping is not physics
// to keep but a way to stop the contact's bounce). Once critical left a rod rocking on a
// heightfield in float Bullet (its GJK noise undamped); twice holds it.
void nodeDampingScales(const RodBody& rod, const std::vector<NodeCoupling>& couplings, std::vector<double>& scales) {
    const auto& masses = rod.rod().settings().masses();
    scales.assign(2 * masses.size(), 0.0);  // per node: sum k, sum c; then the scale
    for (const NodeCoupling& c : couplings) {
        if (!counts(c)) continue;
        forCouplingNodes(c.onTriangle(), c.node, c.nodes, c.weights, [&](int i, double w) {
            scales[2 * static_cast<size_t>(i)] += w * c.hardness;
            scales[2 * static_cast<size_t>(i) + 1] += w * c.damping;
        });
    }
    const double ratio = rod.contactDampingRatio();
    for (size_t n = 0; n < masses.size(); ++n) {
        const double critical = 2.0 * 2.0 * ratio * std::sqrt(scales[2 * n] * masses[n]);  // twice critical
        const double sum = scales[2 * n + 1];
        scales[n] = sum > critical ? critical / sum : 1.0;
    }
    scales.resize(masses.size());
}

void limitNodeDamping(std::vector<NodeCoupling>& couplings, const std::vector<double>& scales,
                      const std::function<const std::vector<double>*(const Rod*)>& otherScales) {
    for (NodeCoupling& c : couplings)
        if (counts(c)) c.damping *= leastScale(c, scales, otherScales);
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

}  // namespace detail

using namespace detail;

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
    // An implicit rod's contacts hold the bodies inside its solve: no step of its own to keep.
    auto explicitRod = [&](size_t k) { return m_awake[k] && m_rods[k]->rod().settings().integrator() != Integrator::Implicit; };
    for (size_t k = 0; k < m_rods.size(); ++k) {
        if (!explicitRod(k)) continue;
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
        if (!explicitRod(k)) continue;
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

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
