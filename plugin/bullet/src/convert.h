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

/// Row-major 3 x 3 of a btMatrix3x3.
inline std::array<double, 9> toArray(const btMatrix3x3& m) {
    std::array<double, 9> a{};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) a[static_cast<size_t>(3 * r + c)] = double(m[r][c]);
    return a;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
