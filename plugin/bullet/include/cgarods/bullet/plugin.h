// Version and build information of the cgarods plugin (the rods themselves: rod_world.h).
#pragma once

#include <cgarods/bullet/config.h>

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

/// The cgarods version, "MAJOR.MINOR.PATCH".
const char* version();

/// True when the plugin was built against Bullet with BT_USE_DOUBLE_PRECISION (btScalar is
/// double). Decided when the library was compiled, not by the caller's headers.
bool bulletUsesDoublePrecision();

/// Bullet's version as the plugin was compiled against it, e.g. 324 for 3.24.
int bulletVersion();

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
