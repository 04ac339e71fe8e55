// The Cosserat rods of a Bullet world (cosserat_body.h): in each substep every rod's contact
// spheres are asked of Bullet's closest-point algorithms against the objects near it, its
// attachments become holds, one implicit step takes them all inside its Newton solve
// (cosserat_couplings.h), and the touched bodies get the opposite impulses.
#include <BulletCollision/BroadphaseCollision/btBroadphaseInterface.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>
#include <LinearMath/btTransformUtil.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

#include "cgarods/bullet/cosserat_body.h"
#include "cgarods/bullet/rod_body.h"
#include "convert.h"
#include "cosserat_spheres.h"
#include "sphere_query.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

namespace {

struct NearObjects : btBroadphaseAabbCallback {
    std::vector<btCollisionObject*> objects;
    bool process(const btBroadphaseProxy* proxy) override {
        objects.push_back(static_cast<btCollisionObject*>(proxy->m_clientObject));
        return true;
    }
};

btRigidBody* dynamicBody(const btCollisionObject* object) {
    btRigidBody* body = const_cast<btRigidBody*>(btRigidBody::upcast(object));
    return body && body->getInvMass() > 0 && !body->isStaticOrKinematicObject() ? body : nullptr;
}

// Row-major 3 x 3 helpers for a body's compliance at a point.
using Mat3 = std::array<double, 9>;
Mat3 crossMatrix(const btVector3& r) { return {0, -double(r.z()), double(r.y()), double(r.z()), 0, -double(r.x()), -double(r.y()), double(r.x()), 0}; }
Mat3 product(const Mat3& a, const Mat3& b) {
    Mat3 c{};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) c[size_t(3 * i + j)] += a[size_t(3 * i + k)] * b[size_t(3 * k + j)];
    return c;
}

// A body's velocity over the substep as Bullet's solver will start it: its velocity with the
// substep's forces (gravity) in, which btSequentialImpulseConstraintSolver adds only in its solve.
void velocityWithForces(const btRigidBody& body, double dt, btVector3& linear, btVector3& angular) {
    linear = body.getLinearVelocity();
    angular = body.getAngularVelocity();
    if (body.isStaticOrKinematicObject()) return;
    linear += body.getTotalForce() * (body.getInvMass() * btScalar(dt));
    angular += body.getInvInertiaTensorWorld() * body.getTotalTorque() * btScalar(dt);
}

// A dynamic body's mobility at a point r from its centre of mass: the point's velocity per
// impulse there, 1/m I - [r]x I^-1 [r]x (world, row major).
Mat3 pointMobility(const btRigidBody& body, const btVector3& r) {
    const Mat3 R = crossMatrix(r), RIR = product(product(R, toArray(body.getInvInertiaTensorWorld())), R);
    Mat3 m{};
    for (size_t k = 0; k < 9; ++k) m[k] = (k % 4 == 0 ? double(body.getInvMass()) : 0.0) - RIR[k];
    return m;
}

// The largest of a body's inverse effective masses across the normal n (the mobility's
// greatest eigenvalue on the tangent plane).
double tangentInverseMass(const btRigidBody& body, const btVector3& point, const btVector3& n) {
    const Mat3 m = pointMobility(body, point - body.getCenterOfMassPosition());
    btVector3 t1, t2;
    btPlaneSpace1(n, t1, t2);
    auto form = [&](const btVector3& a, const btVector3& b) {
        double sum = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) sum += double(a[i]) * m[size_t(3 * i + j)] * double(b[j]);
        return sum;
    };
    const double a = form(t1, t1), b = form(t1, t2), d = form(t2, t2);
    return 0.5 * (a + d) + std::sqrt(0.25 * (a - d) * (a - d) + b * b);
}

}  // namespace

// The force a contact (object, sphere) pressing in the last substep carried out of it, N; -1
// when it did not press then.
double CosseratSystem::carriedForce(const CosseratBody& rod, const Found& f) {
    const CosseratBody::Carried key{f.object, f.sphere, 0};
    auto it = std::lower_bound(rod.m_carried.begin(), rod.m_carried.end(), key, CosseratBody::Carried::before);
    return it != rod.m_carried.end() && it->object == f.object && it->sphere == f.sphere ? it->force : -1.0;
}

void CosseratSystem::addRod(CosseratBody* rod) {
    if (!rod) throw std::invalid_argument("CosseratSystem::addRod: the rod is null");
    if (std::find(m_rods.begin(), m_rods.end(), rod) != m_rods.end())
        throw std::invalid_argument("CosseratSystem::addRod: the rod is in this world already");
    m_rods.push_back(rod);
}

void CosseratSystem::removeRod(CosseratBody* rod) { m_rods.erase(std::remove(m_rods.begin(), m_rods.end(), rod), m_rods.end()); }

void CosseratSystem::objectRemoved(const btCollisionObject* object) {
    for (CosseratBody* rod : m_rods) {
        rod->detachAll(object);
        auto& c = rod->m_contacts;
        c.erase(std::remove_if(c.begin(), c.end(), [&](const CosseratBodyContact& k) { return k.object == object; }), c.end());
    }
}

// The objects near the rod (its nodes' box grown by the radius and what the fastest node covers
// in the substep), as the broadphase has them, less those it does not touch here: itself, other
// rods (Cosserat ones: cosserat_rod_contacts.cpp; tetrahedral ones not yet), bodies it is
// attached to, objects without contact response, and pairs that Bullet's filtering keeps apart.
void CosseratSystem::collide(CosseratBody& rod, double dt, std::vector<Found>& found) {
    const double reach = 2 * rod.contactRadius() + rod.m_fastest * dt;  // boxNodes, at the substep's start
    const btVector3 grow{btScalar(reach), btScalar(reach), btScalar(reach)};
    NearObjects near;
    m_world->getBroadphase()->aabbTest(toBt(rod.m_nodesMin) - grow, toBt(rod.m_nodesMax) + grow, near);
    for (btCollisionObject* object : near.objects) {
        if (object == &rod || CosseratBody::upcast(object) || RodBody::upcast(object)) continue;
        if (object->hasContactResponse() == false || !filtersPass(&rod, object)) continue;
        const bool attached = std::any_of(rod.m_attachments.begin(), rod.m_attachments.end(),
                                          [&](const CosseratAttachment& a) { return a.body == object; });
        if (!attached) collideObject(rod, object, dt, found);
    }
}

// Every contact sphere within reach of the object's box, by Bullet's closest-point algorithm for
// a sphere and the object's shape (one algorithm for all the rod's spheres). A sphere finds a
// contact when within the look-ahead: a quarter radius and what the rod's fastest node and the
// object close in the substep (a contact not yet touching pushes only if the step closes it).
void CosseratSystem::collideObject(CosseratBody& rod, btCollisionObject* object, double dt, std::vector<Found>& found) {
    const double r = rod.contactRadius();
    btRigidBody* body = btRigidBody::upcast(object);
    btVector3 lo, hi;
    object->getCollisionShape()->getAabb(object->getWorldTransform(), lo, hi);
    const double objectSpeed =
        body ? double(body->getLinearVelocity().length() + body->getAngularVelocity().length() * (hi - lo).length() * 0.5) : 0.0;
    const double ahead = 0.25 * r + (rod.m_fastest + objectSpeed) * dt;
    const btVector3 grow(btScalar(r + ahead), btScalar(r + ahead), btScalar(r + ahead));
    lo -= grow;
    hi += grow;

    // A plane's box is the world: a rod out of its reach is left by its nodes' distance to it,
    // and so is each sphere out of reach, not asked of Bullet (a cable over the ground cost 9%
    // of its scene so, and the cables' scene 6% a sphere at a time).
    const std::vector<cga::Vec3> x = rod.rod().positions();
    const bool plane = object->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE;
    btVector3 planeNormal(0, 0, 1);
    btScalar planeOffset = 0;
    if (plane) {
        const auto* p = static_cast<const btStaticPlaneShape*>(object->getCollisionShape());
        const btTransform& T = object->getWorldTransform();
        planeNormal = T.getBasis() * p->getPlaneNormal();
        planeOffset = p->getPlaneConstant() + planeNormal.dot(T.getOrigin());
        double nearest = INFINITY;
        for (const cga::Vec3& xi : x) nearest = std::min(nearest, double(planeNormal.dot(toBt(xi)) - planeOffset));
        if (nearest - r > 2 * ahead) return;
    }
    btSphereShape sphere{btScalar(r)};
    btCollisionObject probe;
    probe.setCollisionShape(&sphere);
    btCollisionObjectWrapper probeWrap(nullptr, &sphere, &probe, probe.getWorldTransform(), -1, -1);
    btCollisionObjectWrapper objectWrap(nullptr, object->getCollisionShape(), object, object->getWorldTransform(), -1, -1);
    btCollisionAlgorithm* algorithm =
        m_world->getDispatcher()->findAlgorithm(&probeWrap, &objectWrap, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
    if (!algorithm) return;
    for (int sphereIndex = 0; sphereIndex < sphereCount(rod); ++sphereIndex) {
        int s;
        double u;
        spherePlace(rod, sphereIndex, s, u);
        const btVector3 c = toBt((1 - u) * x[size_t(s)] + u * x[size_t(s) + 1]);
        if (c.x() < lo.x() || c.y() < lo.y() || c.z() < lo.z() || c.x() > hi.x() || c.y() > hi.y() || c.z() > hi.z()) continue;
        if (plane && double(planeNormal.dot(c) - planeOffset) - r > 2 * ahead) continue;
        probe.getWorldTransform().setOrigin(c);
        detail::NodeQueryResult result(&probeWrap, &objectWrap, btScalar(ahead));
        algorithm->processCollision(&probeWrap, &objectWrap, m_world->getDispatchInfo(), &result);
        for (int k = 0; k < result.count(); ++k) {
            const detail::NodeQueryResult::Hit& h = result.hit(k);
            found.push_back({object, sphereIndex, s, u, h.pointOnObject, h.normal, double(h.distance)});
        }
    }
    algorithm->~btCollisionAlgorithm();
    m_world->getDispatcher()->freeCollisionAlgorithm(algorithm);
}

void CosseratSystem::step(double dt, const btVector3& gravity) {
    m_errors.clear();
    // Contacts first for every rod, then each dynamic body's reply at each of its contacts.
    std::vector<std::vector<Found>> found(m_rods.size());
    std::unordered_map<const btCollisionObject*, int> shares;  // the holds' sharing of a body
    for (CosseratBody* rod : m_rods) {
        if (!rod->m_pending.empty()) rod->wake();
        applyPending(*rod);  // other rods' pushes of the last substep
        rod->boxNodes();     // where the rod is (an app may have moved it through rod())
    }
    for (CosseratBody* rod : m_rods)
        if (rod->m_sleeping && wakes(*rod)) rod->wake();
    for (size_t i = 0; i < m_rods.size(); ++i) {
        CosseratBody& rod = *m_rods[i];
        if (!rod.m_error.empty() || rod.m_sleeping) continue;
        collide(rod, dt, found[i]);
        for (size_t j = 0; j < i; ++j)  // against the rods stepped before it (cosserat_rod_contacts.cpp)
            if (m_rods[j]->m_error.empty()) collideRods(rod, *m_rods[j], dt, found[i]);  // a sleeping one too
        for (const Found& f : found[i])
            if (dynamicBody(f.object)) ++shares[f.object];
        for (const CosseratAttachment& a : rod.m_attachments)
            if (a.body) ++shares[a.body];
    }
    contactReplies(found, dt);
    std::vector<RodOutcome> outcomes(m_rods.size());
    stepRods(dt, gravity, found, shares, outcomes);  // cosserat_parallel.cpp
    // In the rods' order whatever thread stepped them: the errors, the rods' pushes on the rods
    // they touched (applied at those rods' next step), the AABBs (rayTest between substeps sees
    // each rod where it is), and the bodies' replies after every rod's step (all stepped against
    // the same body velocities).
    for (size_t i = 0; i < m_rods.size(); ++i) {
        RodOutcome& out = outcomes[i];
        if (!out.error.empty()) m_errors.push_back(out.error);
        for (const auto& [f, J] : out.pushes) pushOtherRod(*f, J);
        if (m_rods[i]->m_error.empty() && !m_rods[i]->m_sleeping) m_world->updateSingleAabb(m_rods[i]);
    }
    for (const RodOutcome& out : outcomes)
        for (const BodyImpulse& b : out.impulses) {
            b.body->applyImpulse(b.linear, b.at);
            b.body->applyTorqueImpulse(b.angular);
            b.body->activate();
        }
}

// Whether something that moves has come to a sleeping rod: an awake dynamic body, a moving
// kinematic one or an awake Cosserat rod in its box (grown by its radius), or a body it is held
// to that is awake or moving.
bool CosseratSystem::wakes(const CosseratBody& rod) const {
    auto moving = [&](const btCollisionObject* o) {
        if (const CosseratBody* other = CosseratBody::upcast(o)) return other != &rod && !other->m_sleeping;
        const btRigidBody* body = btRigidBody::upcast(o);
        if (!body || body->isStaticObject()) return false;
        if (body->isKinematicObject()) return body->getLinearVelocity().length2() + body->getAngularVelocity().length2() > 0;
        return body->isActive();
    };
    for (const CosseratAttachment& a : rod.m_attachments)
        if (a.body && moving(a.body)) return true;
    btVector3 lo, hi;
    rod.getCollisionShape()->getAabb(rod.getWorldTransform(), lo, hi);
    const btVector3 grow(btScalar(rod.contactRadius()), btScalar(rod.contactRadius()), btScalar(rod.contactRadius()));
    NearObjects near;
    m_world->getBroadphase()->aabbTest(lo - grow, hi + grow, near);
    return std::any_of(near.objects.begin(), near.objects.end(), moving);
}

// A rod whose nodes have all been slower than its threshold for Bullet's deactivation time
// sleeps, its velocities zeroed (as btRigidBody::updateDeactivation and the island manager).
void CosseratSystem::settle(CosseratBody& rod, double dt) {
    if (gDisableDeactivation || gDeactivationTime == btScalar(0) || fastestNode(rod.m_rod) >= rod.m_sleepingThreshold) {
        rod.m_still = 0;
        return;
    }
    rod.m_still += dt;
    if (rod.m_still <= double(gDeactivationTime)) return;
    rod.m_sleeping = true;
    for (int i = 0; i < rod.m_rod.nodeCount(); ++i) rod.m_rod.setNode(i, rod.m_rod.motors()[size_t(i)], cga::Twist{});
}

// Each contact's inverse effective mass of the touched body: the body's reply at the contact to
// the push of all its contacts that will press in this substep (closing over it, or pressing
// already), each taken to push as hard as this one: sum_j n_i . (1/m - [r_i]x I^-1 [r_j]x) n_j.
// The rod's step then sees the body as its contacts share it (n contacts on a flat face: n times
// its mass's reply, no spurious turn), so a body is stopped by its contacts in one substep
// without being overshot. Its friction's reply is the tangential one times the number pressing.
// Every rod's contacts share it: the rods all step against the bodies' velocities of the
// substep's start and the bodies get their impulses after the last (Jacobi; giving each rod's
// impulses at once, the later rods saw a body already pushed: a box landing on two bars was
// stopped over two substeps, and pushed by one bar alone it tipped).
// A body that Bullet has touching something that resists the push (a contact of this substep's
// manifolds whose normal into the body is within 45 degrees of against it: a box on the ground
// pressed from above) does not yield to it: the contact is as stiff as against a static object,
// and Bullet's solve of the same substep passes the push on to what supports the body; nor is it
// taken to fall away under gravity, which that solve takes out of its velocity.
void CosseratSystem::contactReplies(std::vector<std::vector<Found>>& found, double dt) const {
    struct Press {
        Found* f;
        btVector3 arm;  // (point - centre of mass) x n
        bool pressing;
    };
    std::unordered_map<const btCollisionObject*, std::vector<Press>> byBody;
    for (size_t i = 0; i < found.size(); ++i) {
        const CosseratRod& rod = m_rods[i]->rod();
        for (Found& f : found[i]) {
            const btRigidBody* body = dynamicBody(f.object);
            if (!body) continue;
            const btVector3 r = f.point - body->getCenterOfMassPosition();
            btVector3 v, w;
            velocityWithForces(*body, dt, v, w);
            const cga::Vec3 vNode = nodeVelocity(rod, size_t(f.segment + (f.u > 0.5 ? 1 : 0)));
            const double closing = f.gap + double(f.normal.dot(toBt(vNode) - v - w.cross(r))) * dt;
            byBody[f.object].push_back({&f, r.cross(f.normal), closing < 0 || carriedForce(*m_rods[i], f) > 0});
        }
    }
    std::unordered_map<const btCollisionObject*, std::vector<btVector3>> supports;
    btDispatcher* dispatcher = m_world->getDispatcher();
    for (int m = 0; m < dispatcher->getNumManifolds(); ++m) {
        const btPersistentManifold* manifold = dispatcher->getManifoldByIndexInternal(m);
        for (int k = 0; k < manifold->getNumContacts(); ++k) {
            const btManifoldPoint& pt = manifold->getContactPoint(k);
            if (pt.getDistance() > btScalar(1e-3)) continue;
            if (byBody.count(manifold->getBody0())) supports[manifold->getBody0()].push_back(pt.m_normalWorldOnB);
            if (byBody.count(manifold->getBody1())) supports[manifold->getBody1()].push_back(-pt.m_normalWorldOnB);
        }
    }
    for (auto& [object, presses] : byBody) {
        const btRigidBody* body = dynamicBody(object);
        const btMatrix3x3& I = body->getInvInertiaTensorWorld();
        const std::vector<btVector3>& under = supports[object];
        int pressing = 0;
        for (const Press& p : presses) pressing += p.pressing ? 1 : 0;
        for (Press& p : presses) {
            if (std::any_of(under.begin(), under.end(), [&](const btVector3& s) { return s.dot(p.f->normal) > btScalar(M_SQRT1_2); })) {
                p.f->inverseMass = p.f->tangentInverseMass = 0;
                p.f->supported = true;
                continue;
            }
            double w = 0;
            for (const Press& q : presses)
                if (q.pressing || &q == &p)
                    w += double(p.f->normal.dot(q.f->normal) * body->getInvMass() + p.arm.dot(I * q.arm));
            p.f->inverseMass = std::max(w, 0.0);
            p.f->tangentInverseMass = tangentInverseMass(*body, p.f->point, p.f->normal) * std::max(1, pressing + (p.pressing ? 0 : 1));
        }
    }
}

// One contact of the substep as the rod's step takes it.
CosseratContact CosseratSystem::contactOf(const CosseratBody& rod, const Found& f, double dt) const {
    CosseratContact c;
    c.segment = f.segment;
    c.u = f.u;
    c.normal = toVec3(f.normal);
    c.gap = f.gap;
    const double m = sphereMass(rod);
    c.stiffness = rod.m_stiffness > 0 ? rod.m_stiffness : 1e3 * m / (dt * dt);
    c.damping = rod.m_dampingRatio * 2 * std::sqrt(c.stiffness * m);
    if (const btRigidBody* body = btRigidBody::upcast(f.object)) {
        btVector3 v = body->getLinearVelocity(), w = body->getAngularVelocity();
        if (!f.supported) velocityWithForces(*body, dt, v, w);
        c.velocity = toVec3(v + w.cross(f.point - body->getCenterOfMassPosition()));
    }
    if (f.rod) c.velocity = toVec3(otherRodVelocity(f));
    c.inverseMass = f.inverseMass;
    c.tangentInverseMass = f.tangentInverseMass;
    c.friction = double(gCalculateCombinedFrictionCallback(&rod, f.object));
    // A contact found again carries its force, corrected by half its spring times the depth
    // it has now (an augmented Lagrangian on the measured gap: the body's reply as Bullet's
    // solve made it, a box held up by the ground included, not as the step predicted it).
    const double carried = carriedForce(rod, f);
    if (carried >= 0) c.held = std::max(0.0, carried - 0.5 * c.stiffness * c.gap);
    return c;
}

// An attachment as a hold: to where the body's point and frame go over the substep if nothing
// held it, by a stiff spring (10^6 times the node's mass over the substep squared: 0.05 mm for a
// 100 kg body on a 12 mm cable's node) in series with a dynamic body's compliance there (its
// mass and inertia: the Schur complement that lets a light body hang on a stiff rod).
CosseratHold CosseratSystem::holdOf(const CosseratBody& rod, const CosseratAttachment& a, double dt, int share,
                                    btVector3& lever) const {
    const btRigidBody* b = a.body;
    btTransform predicted;
    btVector3 v, w;
    velocityWithForces(*b, dt, v, w);
    btTransformUtil::integrateTransform(b->getWorldTransform(), v, w, btScalar(dt), predicted);
    const btTransform T = predicted * a.local;
    CosseratHold h;
    h.node = a.node;
    h.target = toVec3(T.getOrigin());
    h.targetFrame = toRotor(T.getRotation());
    h.orientation = a.orientation;
    const CosseratRod& r = rod.rod();
    const CosseratSettings& s = r.settings();
    const double nodeMass = s.material.density() * s.section.area() * r.segmentLength();
    const double nodeInertia = s.material.density() * (s.section.inertiaY() + s.section.inertiaZ()) * r.segmentLength();
    // In series with a dynamic body's compliance, stiff: the body's mass sets the hold. To a
    // static or kinematic body, 10^4: 1 N holds to 0.7 um on a 3 cm hose's node at 1/60 s.
    const double factor = dynamicBody(b) ? 1e6 : 1e4;
    h.stiffness = factor * nodeMass / (dt * dt);
    h.angularStiffness = factor * nodeInertia / (dt * dt);
    lever = T.getOrigin() - predicted.getOrigin();  // a rigid body's transform is its centre of mass's
    if (dynamicBody(b)) {
        const double w = dt * dt * std::max(1, share);
        const Mat3 I = toArray(b->getInvInertiaTensorWorld()), point = pointMobility(*b, lever);
        const Mat3 coupling = product(crossMatrix(lever), I);  // the point's velocity per torque: -[r]x I^-1
        for (size_t k = 0; k < 9; ++k) {
            h.compliance[k] = w * point[k];
            h.angularCompliance[k] = w * I[k];
            h.couplingCompliance[k] = -w * coupling[k];
        }
    }
    return h;
}

void CosseratSystem::stepRod(CosseratBody& rod, double dt, const btVector3& gravity, const std::vector<Found>& found,
                             const std::unordered_map<const btCollisionObject*, int>& shares, RodOutcome& out) const {
    auto shareOf = [&](const btCollisionObject* o) {
        auto it = shares.find(o);
        return it == shares.end() ? 1 : it->second;
    };
    if (!rod.m_ownGravity) rod.m_rod.setGravity(toVec3(gravity));
    CosseratCouplings couplings;
    for (const Found& f : found) couplings.contacts.push_back(contactOf(rod, f, dt));
    std::vector<const CosseratAttachment*> held;
    std::vector<btVector3> levers;
    for (const CosseratAttachment& a : rod.m_attachments) {
        if (!a.body) continue;
        levers.emplace_back();
        couplings.holds.push_back(holdOf(rod, a, dt, shareOf(a.body), levers.back()));
        held.push_back(&a);
    }
    try {
        rod.m_rod.step(dt, CosseratIntegrator::Implicit, couplings);
    } catch (const std::exception& e) {
        rod.m_error = std::string("Cosserat rod stopped at t = ") + std::to_string(rod.m_rod.time()) + " s: " + e.what();
        out.error = rod.m_error;
        return;
    }
    // The bodies' replies: the opposite impulses where they acted.
    rod.m_contacts.clear();
    rod.m_carried.clear();
    for (size_t k = 0; k < found.size(); ++k) {
        const Found& f = found[k];
        const CosseratContact& c = couplings.contacts[k];
        const btVector3 J = toBt(c.impulse);
        if (f.rod) {
            out.pushes.emplace_back(&f, J);
        } else if (btRigidBody* body = dynamicBody(f.object)) {
            out.impulses.push_back({body, -J, f.point - body->getCenterOfMassPosition(), btVector3(0, 0, 0)});
        }
        if (!(c.force > 0)) continue;
        rod.m_carried.push_back({f.object, f.sphere, c.held});
        rod.m_contacts.push_back({f.object, f.segment, f.u, f.point, f.normal, f.gap, c.force, J});
    }
    std::sort(rod.m_carried.begin(), rod.m_carried.end(), CosseratBody::Carried::before);
    for (size_t k = 0; k < held.size(); ++k) {
        btRigidBody* body = held[k]->body;
        if (!dynamicBody(body)) continue;
        out.impulses.push_back({body, -toBt(couplings.holds[k].impulse), levers[k], -toBt(couplings.holds[k].angularImpulse)});
    }
    rod.refit();
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
