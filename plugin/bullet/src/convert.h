// Between Bullet's btScalar types and cgarods' double-precision algebra (private to the plugin).
#pragma once

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>

#include "cga/elements.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

inline cga::Vec3 toVec3(const btVector3& v) { return {double(v.x()), double(v.y()), double(v.z())}; }

inline btVector3 toBt(const cga::Vec3& v) { return btVector3(btScalar(v.x), btScalar(v.y), btScalar(v.z)); }

/// The rotor of a unit quaternion (the same rotation).
inline cga::Rotor toRotor(const btQuaternion& q) {
    const double angle = double(q.getAngle());
    if (angle == 0) return cga::Rotor{};
    return cga::rotor(toVec3(q.getAxis()), angle);
}

/// The unit quaternion of a unit rotor (the same rotation).
inline btQuaternion toBt(const cga::Rotor& R) {
    const std::array<double, 9> m = cga::toMatrix(R);
    const btMatrix3x3 b{btScalar(m[0]), btScalar(m[1]), btScalar(m[2]), btScalar(m[3]), btScalar(m[4]),
                        btScalar(m[5]), btScalar(m[6]), btScalar(m[7]), btScalar(m[8])};
    btQuaternion q;
    b.getRotation(q);
    return q;
}

/// A unit motor as a transform, and back.
inline btTransform toBt(const cga::Motor& M) { return btTransform(toBt(cga::rotorPart(M)), toBt(cga::location(M))); }
inline cga::Motor toMotor(const btTransform& T) { return cga::rigidMotion(toRotor(T.getRotation()), toVec3(T.getOrigin())); }

/// Row-major 3 x 3 of a btMatrix3x3.
inline std::array<double, 9> toArray(const btMatrix3x3& m) {
    std::array<double, 9> a{};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) a[static_cast<size_t>(3 * r + c)] = double(m[r][c]);
    return a;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
