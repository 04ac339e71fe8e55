// Kinematic bodies as the rods see them within a frame. A game moves a kinematic body once a
// frame (its motion state, or setWorldTransform), and Bullet puts it at the frame's end pose for
// every substep of the frame, with the frame's mean velocity (btRigidBody::saveKinematicState):
// a rod held by it would be jerked once a frame, at the frame rate. The rods see it instead
// where it would be had it moved at that velocity through the frame's substeps: from where they
// saw it at the last substep's end, by Bullet's own integrateTransform, until it reaches the
// end pose. A pose not on its way (a teleport, a new body, a changed velocity) is taken as it is.
#include <algorithm>
#include <cmath>

#include <LinearMath/btTransformUtil.h>

#include "cgarods/bullet/rod_world.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

// Whether `to` lies ahead of `from` along (v, w) (within round-off): what is left of the motion
// is along the velocity and not behind it.
bool onItsWay(const btTransform& from, const btTransform& to, const btVector3& v, const btVector3& w) {
    const double tolerance = std::max(1e-9, 1e3 * double(SIMD_EPSILON));
    const auto ahead = [&](const btVector3& left, const btVector3& rate, double scale) {
        const double tol = tolerance * scale;
        const double speed = double(rate.length());
        if (!(speed > 0)) return double(left.length()) <= tol;
        const btVector3 dir = rate / btScalar(speed);
        const double along = double(left.dot(dir));
        return along >= -tol && double((left - dir * btScalar(along)).length()) <= tol + tolerance * std::abs(along);
    };
    btVector3 axis;
    btScalar angle;
    btTransformUtil::calculateDiffAxisAngle(from, to, axis, angle);
    if (angle > SIMD_PI) angle -= SIMD_2_PI;  // the short way round (the quaternion's sign is either)
    return ahead(to.getOrigin() - from.getOrigin(), v, 1.0 + double(to.getOrigin().length())) &&
           ahead(axis * angle, w, 1.0);
}

}  // namespace

void RodSystem::followKinematicBodies(double dt) {
    std::unordered_map<const btCollisionObject*, btTransform> seen, next;
    const btCollisionObjectArray& objects = m_world->getCollisionObjectArray();
    for (int i = 0; i < objects.size(); ++i) {
        const btCollisionObject* object = objects[i];
        const btRigidBody* body = btRigidBody::upcast(object);
        if (!body || !object->isKinematicObject()) continue;
        const btTransform& end = object->getWorldTransform();
        const btVector3 v = body->getLinearVelocity(), w = body->getAngularVelocity();
        const auto last = m_seenNext.find(object);
        const btTransform now = last != m_seenNext.end() && onItsWay(last->second, end, v, w) ? last->second : end;
        btTransform after;
        btTransformUtil::integrateTransform(now, v, w, btScalar(dt), after);
        seen[object] = now;
        next[object] = onItsWay(after, end, v, w) ? after : end;  // never past the frame's end pose
    }
    m_seen.swap(seen);
    m_seenNext.swap(next);
}

btTransform RodSystem::seenTransform(const btCollisionObject* object) const {
    const auto it = m_seen.find(object);
    return it != m_seen.end() ? it->second : object->getWorldTransform();
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
