#include <cgarods/bullet/plugin.h>

#include <LinearMath/btScalar.h>

#ifndef CGAROD_VERSION_STRING
#error "CGAROD_VERSION_STRING is set by plugin/CMakeLists.txt"
#endif

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

const char* version() { return CGAROD_VERSION_STRING; }

bool bulletUsesDoublePrecision() { return sizeof(btScalar) == sizeof(double); }

int bulletVersion() { return btGetVersion(); }

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
