// The substep's couplings (rod_world.h, step 3): each awake rod's pending contacts and its
// attachments become the rod core's NodeCouplings (penalty springs, eq. 20, moving with what they
// touch); after the rods stepped, the couplings' results become the rod's reported contacts and
// the contact state the next substep starts from (contact_cache.h).
#include <algorithm>
#include <cmath>

#include "cgarods/bullet/rod_world.h"
#include "contact_cache.h"
#include "contact_rules.h"
#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

namespace {

// Damping of a node's spring of stiffness k at `ratio` of critical, N s/m.
double criticalDamping(const RodBody& rod, int node, double k, double ratio) {
    return 2.0 * ratio * std::sqrt(k * rod.rod().settings().masses()[static_cast<size_t>(node)]);
}

// Against the other rod's surface triangle, moving with it.
void onOtherRodsTriangle(const RodBody& rod, const PendingContact& p, NodeCoupling& c) {
    const Rod& other = p.otherRod->rod();
    const SurfaceTriangle& tri = p.otherRod->sphereTree().triangles()[static_cast<size_t>(p.otherTriangle)];
    const SurfacePoint sp = closestOnTriangle(other, tri, rod.rod().position(p.node));
    c.normal = sp.normal;
    c.point = sp.point;
    c.other = &other;
    c.otherNodes = tri;
    c.otherWeights = sp.weights;
}

// The reaction of the other rod's node on this rod's triangle, at the node's nearest point, shared
// by the triangle's corners by its barycentric weights: the plane through the other node's
// contact sphere, moving with that node, with the node's hardness and damping, so that it is
// equal and opposite to what that node feels.
void reactionOnTriangle(const RodBody& rod, const PendingContact& p, NodeCoupling& c) {
    const Rod& other = p.otherRod->rod();
    const SurfaceTriangle& tri = rod.sphereTree().triangles()[static_cast<size_t>(p.otherTriangle)];
    const cga::Vec3 xo = other.position(p.otherNode);
    const SurfacePoint sp = closestOnTriangle(rod.rod(), tri, xo);
    c.nodes = tri;
    c.weights = sp.weights;
    c.normal = -1.0 * sp.normal;
    c.point = xo - p.otherRod->contactRadius() * sp.normal;
    c.other = &other;
    c.otherNodes = {p.otherNode, p.otherNode, p.otherNode};
    c.otherWeights = {1, 0, 0};
    c.otherOffset = p.otherRod->contactRadius();
    c.radius = 0;
    c.hardness = other.contact().hardness;
    c.damping = criticalDamping(*p.otherRod, p.otherNode, other.contact().hardness, p.otherRod->contactDampingRatio());
}

// Face against face (rod_rod_collision.cpp): the edge's point against the face's, both carried
// by their rods' nodes. The edge's rod sets the spring (its contact sphere, hardness and damping,
// of the edge point's mass) on both sides, so that the action on the edge and the reaction on
// the face are equal and opposite.
void edgeAgainstFace(const RodBody& rod, const PendingContact& p, NodeCoupling& c) {
    const RodBody& edgeRod = p.edgeOnOther ? *p.otherRod : rod;
    const SurfaceTriangle& edgeTri =
        edgeRod.sphereTree().triangles()[static_cast<size_t>(p.edgeOnOther ? p.otherTriangle : p.triangle)];
    const std::array<double, 3>& edgeWeights = p.edgeOnOther ? p.otherWeights : p.weights;
    const EdgeCrossing x = edgeCrossing(rod, p);
    const Rod& other = p.otherRod->rod();
    c.other = &other;
    c.otherNodes = p.otherRod->sphereTree().triangles()[static_cast<size_t>(p.otherTriangle)];
    c.otherWeights = p.otherWeights;
    c.hardness = edgeRod.rod().contact().hardness;
    double mass = 0;
    for (size_t k = 0; k < 3; ++k) mass += edgeWeights[k] * edgeRod.rod().settings().masses()[static_cast<size_t>(edgeTri[k])];
    c.damping = 2.0 * edgeRod.contactDampingRatio() * std::sqrt(c.hardness * mass);
    if (!p.edgeOnOther) {
        c.normal = x.normal;
        c.point = x.onFace;
        c.radius = edgeRod.contactRadius();
    } else {  // the plane through the edge point's contact sphere, moving with it
        c.normal = -1.0 * x.normal;
        c.otherOffset = edgeRod.contactRadius();
        c.point = x.onEdge + c.otherOffset * c.normal;
        c.radius = 0;
    }
}

// Outside Bullet: world point and normal, moving with the obstacle.
void onObstacle(const RodBody& rod, const RodContactState& state, const PendingContact& p, NodeCoupling& c) {
    c.point = toVec3(p.localPoint);
    c.normal = toVec3(p.localNormal);
    c.velocity = toVec3(p.velocity);
    c.friction = std::clamp(double(rod.getFriction()) * p.friction, 0.0, 10.0);
    auto anchor = state.anchors.find({p.obstacle, memoryKey(rod, p)});
    if (anchor != state.anchors.end()) {
        c.anchor = toVec3(anchor->second);
        c.anchored = true;
    }
}

}  // namespace

// The hardest contact a moving body's position resolves: Bullet keeps the body's pose in
// btScalar, so its position is known to about eps |x| (eps btScalar's epsilon), and a contact
// of hardness k meets a force of k eps |x| from that alone, every substep. Bounded to resolve
// 1% of the body's weight (a rest depth of at least 100 eps |x|, 0.4 um at 5 cm in float):
// the rod's own hardness, 0.5 m_min omega_max^2, is 3.4e9 N/m on the stress suite's steel bar,
// 20 times the 0.1 kg box's weight from one float epsilon of its height, and the float build's
// Newton steps there were a lottery of round-off (a change of the solve's summation order
// stopped the bar or let the box through it); bounded: 1.8e6 N/m. Double Bullet: 9e14 here,
// no bound in practice. None without gravity, or at the origin.
double RodSystem::precisionHardness(const btCollisionObject* object) const {
    const btRigidBody* body = btRigidBody::upcast(object);
    if (!body || !(body->getInvMass() > 0)) return INFINITY;
    const double weight = double(body->getGravity().length()) / double(body->getInvMass());
    const double resolution = double(SIMD_EPSILON) * double(body->getCenterOfMassPosition().length());
    return weight > 0 && resolution > 0 ? 0.01 * weight / resolution : INFINITY;
}

int RodSystem::couplingBody(const btCollisionObject* object) {
    btRigidBody* body = btRigidBody::upcast(const_cast<btCollisionObject*>(object));
    if (!body || isFixed(body)) return -1;
    auto [it, added] = m_bodyIndex.emplace(object, static_cast<int>(m_bodies.size()));
    if (added) {
        const btScalar dt = btScalar(m_substep);
        CouplingBody b;
        b.inverseMass = double(body->getInvMass());
        b.inverseInertia = toArray(body->getInvInertiaTensorWorld());
        b.centre = toVec3(seenTransform(body).getOrigin());  // a rigid body's transform is its centre of mass's
        // With this substep's gravity and applied forces, which Bullet's solver adds to the
        // velocities only later (btSequentialImpulseConstraintSolver's external impulse): the
        // rods then hold the body against them during their steps, and the body's final
        // velocity is Bullet's (the rods' impulse is the same either way).
        b.linearVelocity = toVec3(body->getLinearVelocity() + body->getTotalForce() * (body->getInvMass() * dt));
        b.angularVelocity = toVec3(body->getAngularVelocity() + body->getInvInertiaTensorWorld() * body->getTotalTorque() * dt);
        m_bodies.push_back(b);
        m_bodyObjects.push_back(body);
    }
    return it->second;
}

// The coupled bodies' supports (BodySupport): their contacts with everything but rods that pushed
// at Bullet's last solve (a point's applied impulses are kept for the warm start) and touch now
// (within a millimetre); one sticks where its friction impulse stayed below 90% of its limit.
// Each manifold point holds both its bodies: body 0 is pushed along the normal on body 1, body 1
// the other way.
void RodSystem::findSupports() {
    m_foundSupports.clear();
    btDispatcher* dispatcher = m_world->getDispatcher();
    for (int m = 0; m < dispatcher->getNumManifolds() && !m_bodies.empty(); ++m) {
        const btPersistentManifold* manifold = dispatcher->getManifoldByIndexInternal(m);
        const btCollisionObject* objects[2] = {manifold->getBody0(), manifold->getBody1()};
        if (RodBody::upcast(objects[0]) || RodBody::upcast(objects[1])) continue;
        for (int side = 0; side < 2; ++side) {
            const auto it = m_bodyIndex.find(objects[side]);
            if (it == m_bodyIndex.end()) continue;
            const btRigidBody* other = btRigidBody::upcast(objects[1 - side]);
            for (int k = 0; k < manifold->getNumContacts(); ++k) {
                const btManifoldPoint& point = manifold->getContactPoint(k);
                if (!(point.getAppliedImpulse() > 0) || !(point.getDistance() < btScalar(1e-3))) continue;
                const btVector3& at = side == 0 ? point.getPositionWorldOnA() : point.getPositionWorldOnB();
                BodySupport s;
                s.point = toVec3(at);
                s.normal = toVec3(side == 0 ? point.m_normalWorldOnB : -point.m_normalWorldOnB);
                if (other) s.velocity = toVec3(other->getVelocityInLocalPoint(at - other->getCenterOfMassPosition()));
                const double lateral = std::hypot(double(point.m_appliedImpulseLateral1), double(point.m_appliedImpulseLateral2));
                s.sticks = lateral < 0.9 * double(point.m_combinedFriction) * double(point.getAppliedImpulse());
                m_foundSupports.emplace_back(it->second, s);
            }
        }
    }
    std::stable_sort(m_foundSupports.begin(), m_foundSupports.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    m_supports.clear();
    for (const auto& found : m_foundSupports) m_supports.push_back(found.second);
    size_t first = 0;
    for (size_t b = 0; b < m_bodies.size(); ++b) {
        size_t end = first;
        while (end < m_foundSupports.size() && m_foundSupports[end].first == static_cast<int>(b)) ++end;
        m_bodies[b].supports = end > first ? m_supports.data() + first : nullptr;
        m_bodies[b].supportCount = end - first;
        first = end;
    }
}

bool RodSystem::contactCoupling(RodBody& rod, const RodContactState& state, const PendingContact& p, NodeCoupling& c) {
    const Rod& r = rod.rod();
    c.node = p.node;
    c.radius = rod.contactRadius();
    c.hardness = r.contact().hardness;
    c.damping = criticalDamping(rod, p.node, c.hardness, rod.contactDampingRatio());
    // Bullet's combined friction of the two objects, as its manifolds take it (by default
    // btManifoldResult::calculateCombinedFriction, the product clamped to 10), unless a
    // gContactAddedCallback set the contact's own.
    c.friction = p.customFriction ? p.friction : p.object ? double(gCalculateCombinedFrictionCallback(&rod, p.object)) : 0.0;
    if (p.triangle >= 0) {  // a point of a surface triangle, its force shared by the weights
        c.nodes = rod.sphereTree().triangles()[static_cast<size_t>(p.triangle)];
        c.weights = p.weights;
    }
    const auto setDamping = [&] {
        if (!c.onTriangle()) return;
        double mass = 0;
        for (size_t k = 0; k < 3; ++k) mass += c.weights[k] * r.settings().masses()[static_cast<size_t>(c.nodes[k])];
        c.damping = 2.0 * rod.contactDampingRatio() * std::sqrt(c.hardness * mass);
    };
    setDamping();
    if (p.edgeCrossing) {
        edgeAgainstFace(rod, p, c);
    } else if (p.otherRod && p.otherNode < 0) {
        onOtherRodsTriangle(rod, p, c);
    } else if (p.otherRod) {
        reactionOnTriangle(rod, p, c);
    } else if (p.obstacle) {
        onObstacle(rod, state, p, c);
    } else {
        const btTransform T = seenTransform(p.object);
        c.point = toVec3(T * p.localPoint);
        c.normal = toVec3((T.getBasis() * p.localNormal).normalized());
        c.body = couplingBody(p.object);
        if (const double k = precisionHardness(p.object); k < c.hardness) {
            c.hardness = k;
            c.damping = criticalDamping(rod, p.node, c.hardness, rod.contactDampingRatio());
            setDamping();
        }
        auto anchor = state.anchors.find({p.object, memoryKey(rod, p)});
        if (anchor != state.anchors.end()) {
            c.anchor = toVec3(T * anchor->second);
            c.anchored = true;
        }
    }
    if (p.sharp && c.onTriangle()) {
        // A corner or edge pressing straight into the face follows the face's turn (NodeCoupling);
        // a round or flat body's plane is its own.
        const cga::Vec3& a = r.position(c.nodes[0]);
        const cga::Vec3 face = cga::cross(r.position(c.nodes[1]) - a, r.position(c.nodes[2]) - a);
        c.followsFace = cga::norm(face) > 0 && cga::dot(c.normal, face) < -0.99 * cga::norm(face);
    }
    if (!p.otherRod) {
        forgiveNewGeometry(rod, state, p, c, p.object ? seenTransform(p.object) : btTransform::getIdentity());
        // Whether it may touch this substep: its gap beyond the spring's reach against twice what
        // the rod's fastest node and the body cover, and the recovery.
        const double gap = cga::dot(c.normal, r.couplingPoint(c) - c.point) - c.radius - c.pressure / c.hardness;
        const double other = p.object ? bodySpeed(p.object) : cga::norm(c.velocity);
        c.reachable = gap < m_substep * (2.0 * (rod.maxNodeSpeed() + other) + c.recoverySpeed) + 1e-4;
    }
    return true;
}

void RodSystem::attachmentCouplings(RodBody& rod, std::vector<NodeCoupling>& couplings) {
    for (const RodAttachment& a : rod.attachments()) {
        const btTransform T = a.body ? seenTransform(a.body) : btTransform::getIdentity();
        const int body = a.body ? couplingBody(a.body) : -1;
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
}

void RodSystem::buildCouplings() {
    BT_PROFILE("cgarods: couplings");
    m_awake.assign(m_rods.size(), 0);
    for (size_t k = 0; k < m_rods.size(); ++k) {
        RodBody& rod = *m_rods[k];
        RodContactState& state = m_cache->of(rod);
        std::vector<NodeCoupling>& couplings = m_couplings[k];
        std::vector<int>& sources = m_sources[k];
        couplings.clear();
        sources.clear();
        if (!rod.isActive() || rod.rod().failed() || m_refused[k]) {
            state.clearPending();
            if (!rod.isActive() && rod.maxNodeSpeed() > 0) {  // fell asleep: at rest
                rod.rod().setVelocity(cga::Vec3{0, 0, 0});
                rod.refit();
            }
            continue;
        }
        if (rod.selfCollision()) selfCollide(rod, btScalar(m_substep));
        // Contacts found by collision detection, then attachments.
        for (size_t source = 0; source < state.pending.size(); ++source) {
            NodeCoupling c;
            if (!contactCoupling(rod, state, state.pending[source], c)) continue;
            couplings.push_back(c);
            sources.push_back(static_cast<int>(source));
        }
        attachmentCouplings(rod, couplings);
        m_awake[k] = 1;
    }
}

void RodSystem::reportContacts() {
    BT_PROFILE("cgarods: contacts");
    const double dt = m_substep;
    for (size_t k = 0; k < m_rods.size(); ++k) {
        RodBody& rod = *m_rods[k];
        if (!m_awake[k]) continue;
        RodContactState& state = m_cache->of(rod);
        std::vector<RodContact>& contacts = rod.m_contacts;
        contacts.clear();
        state.anchors.clear();
        state.planes.clear();
        state.memory.clear();
        state.pressureReach = 0;
        for (size_t n = 0; n < m_sources[k].size(); ++n) {  // the contacts come first, then attachments
            const NodeCoupling& c = m_couplings[k][n];
            const PendingContact& src = state.pending[static_cast<size_t>(m_sources[k][n])];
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
            if (!src.otherRod) rememberContact(rod, state, src, c, dt);
            // Friction anchors carry over for the nodes' own contacts only: a triangle's contact
            // point is not the same material point from one substep to the next (its weights
            // follow the geometry), so its anchor would hold a slip that never happened.
            if (src.obstacle) {  // world anchors, moved with the obstacle to the next substep
                if (c.anchored && src.triangle < 0) state.anchors[{src.obstacle, memoryKey(rod, src)}] = toBt(c.anchor + dt * c.velocity);
                if (src.mainPlane) state.planes[{src.obstacle, c.node}] = src.obstaclePlane;
            } else if (!src.otherRod) {
                if (c.anchored && src.triangle < 0)
                    state.anchors[{src.object, memoryKey(rod, src)}] = seenTransform(src.object).inverse() * toBt(c.anchor);
                if (src.mainPlane) state.planes[{src.object, c.node}] = {src.localPoint, src.localNormal};
            }
        }
        state.clearPending();
        rod.rod().endCouplings();
    }
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
