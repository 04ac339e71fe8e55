// cgarods plugin entry points. For now a shell: version and build information, and a Bullet
// smoke test that proves the Bullet libraries are linked with the right precision.
#pragma once

#include <cgarods/config.h>

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

/// The cgarods version, "MAJOR.MINOR.PATCH".
const char* version();

/// True when the plugin was built against Bullet with BT_USE_DOUBLE_PRECISION (btScalar is
/// double). Decided when the library was compiled, not by the caller's headers.
bool bulletUsesDoublePrecision();

/// Bullet's version as the plugin was compiled against it, e.g. 324 for 3.24.
int bulletVersion();

/// Drops a sphere in a Bullet world for one simulated second (60 steps of 1/60 s, gravity
/// -9.81 m/s^2 along z) and returns the distance it fell, in m (about 4.9).
double bulletFallDistance();

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
