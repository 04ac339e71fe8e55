// Build configuration shared by all cgarods plugin headers.
#pragma once

// ABI namespace (Box2D-style precision guard).
//
// Bullet's btScalar is float or double depending on BT_USE_DOUBLE_PRECISION, and the two are not
// binary compatible: a btVector3 is 16 or 32 bytes. Mixing a translation unit built one way with
// a library built the other way compiles fine and then corrupts memory at run time.
//
// To turn that into a link error, the whole plugin API is declared in an inline namespace whose
// name depends on the precision:
//
//     namespace cgarods {
//     inline namespace CGAROD_ABI_NAMESPACE {
//     const char* version();
//     }  // namespace CGAROD_ABI_NAMESPACE
//     }  // namespace cgarods
//
// Users still write cgarods::version(), but the mangled symbol is cgarods::bt_f64::version() or
// cgarods::bt_f32::version(). Code compiled without BT_USE_DOUBLE_PRECISION against a double
// build (or the reverse) fails with "undefined reference to cgarods::bt_f32::..." instead of
// crashing. The ctest abi_precision_mismatch checks exactly that.
//
// BT_USE_DOUBLE_PRECISION is a PUBLIC compile definition of cgarods::bullet when built with
// CGAROD_BULLET_DOUBLE=ON, so consumers linking the target get the right one automatically.
//
// Every plugin header must include this file and put all its declarations in the namespace.
#ifdef BT_USE_DOUBLE_PRECISION
#define CGAROD_ABI_NAMESPACE bt_f64
#else
#define CGAROD_ABI_NAMESPACE bt_f32
#endif
