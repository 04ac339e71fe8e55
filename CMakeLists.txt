# cgarods: conformal geometric algebra (cga) + a Bullet plugin (plugin).
#
#   cgarods::cga     the algebra; header + sources, Eigen only, no Bullet.
#   cgarods::rod     the rod physics (plugin/rod); Eigen and cga only.
#   cgarods::bullet  the Bullet adapter (plugin/bullet); carries Bullet's precision (see
#                    plugin/bullet/include/cgarods/bullet/config.h).
#   cgarods::fcl, cgarods::render, cgarods::video: optional layers (plugin/CMakeLists.txt).

# 3.21 for PROJECT_IS_TOP_LEVEL.
cmake_minimum_required(VERSION 3.21)

project(cgarods
    VERSION 0.1.0
    DESCRIPTION "Elastic rods in conformal geometric algebra (real-time FEM), as a Bullet plugin"
    LANGUAGES CXX)

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")

# Only a top-level build picks a build type; as a subproject the parent decides.
get_property(_cgarods_multi_config GLOBAL PROPERTY GENERATOR_IS_MULTI_CONFIG)
if(PROJECT_IS_TOP_LEVEL AND NOT _cgarods_multi_config AND NOT CMAKE_BUILD_TYPE)
    message(STATUS "cgarods: no build type given, using Release")
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
    set_property(CACHE CMAKE_BUILD_TYPE PROPERTY STRINGS Debug Release RelWithDebInfo MinSizeRel)
endif()

# ---- Options ---------------------------------------------------------------------------------

option(BUILD_SHARED_LIBS "Build cgarods libraries as shared libraries" OFF)
option(CGAROD_BULLET_DOUBLE "Use Bullet's double precision build (-float64 libs, BT_USE_DOUBLE_PRECISION)" ON)
option(CGAROD_WITH_FCL "Build the FCL collision back-end, cgarods::fcl (FCL and tinyobjloader)" ON)
option(CGAROD_WITH_VIDEO "Build off-screen rendering and video capture, cgarods::render (EGL, OpenGL) and cgarods::video (OpenCV)" ON)
option(CGAROD_SANITIZE "Build project targets with AddressSanitizer + UBSan" OFF)
# Tests, demos and tools are for working on cgarods itself, not for projects embedding it.
option(CGAROD_BUILD_TESTS "Build the cgarods tests" ${PROJECT_IS_TOP_LEVEL})
option(CGAROD_BUILD_DEMOS "Build the cgarods demos" ${PROJECT_IS_TOP_LEVEL})
option(CGAROD_BUILD_TOOLS "Build the cgarods tools (benchmarks)" ${PROJECT_IS_TOP_LEVEL})

# Directory scoped, so it only affects our own targets; the libraries also require
# cxx_std_17 as a usage requirement for consumers.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(PROJECT_IS_TOP_LEVEL)
    set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(cgarodsCompileOptions)

# ---- Dependencies ----------------------------------------------------------------------------

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# Debian ships both precisions side by side: BulletConfig.cmake (float) and
# BulletConfig-float64.cmake (double). Neither creates imported targets, and both use paths
# relative to BULLET_ROOT_DIR, so cgarodsBullet.cmake wraps the result in cgarods::Bullet.
# The same two steps run again in the installed cgarodsConfig.cmake.
if(CGAROD_BULLET_DOUBLE)
    set(CGAROD_BULLET_CONFIG_FILE BulletConfig-float64.cmake)
else()
    set(CGAROD_BULLET_CONFIG_FILE BulletConfig.cmake)
endif()
find_package(Bullet REQUIRED CONFIG CONFIGS ${CGAROD_BULLET_CONFIG_FILE})
set(cgarods_BULLET_DOUBLE ${CGAROD_BULLET_DOUBLE})
include(cgarodsBullet)
if(_cgarods_bullet_error)
    message(FATAL_ERROR "cgarods: ${_cgarods_bullet_error}")
endif()

# Optional back-ends: FCL, cgarods::fcl (plugin/fcl); rendering, cgarods::render (plugin/render),
# and video, cgarods::video (plugin/video).
set(CGAROD_HAVE_FCL OFF)
if(CGAROD_WITH_FCL)
    # libfcl-dev ships fcl-config.cmake, which defines the imported target `fcl`.
    find_package(fcl REQUIRED CONFIG)
    set(CGAROD_HAVE_FCL ON)
endif()

set(CGAROD_HAVE_VIDEO OFF)
if(CGAROD_WITH_VIDEO)
    find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio imgcodecs)
    # EGL for a headless context, OpenGL (GLVND libOpenGL) for the rendering calls.
    find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
    set(CGAROD_HAVE_VIDEO ON)
endif()

# ---- Libraries -------------------------------------------------------------------------------

add_subdirectory(cga)
add_subdirectory(plugin)

# ---- Install + package config ----------------------------------------------------------------

set(CGAROD_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/cgarods"
    CACHE STRING "Where to install cgarodsConfig.cmake, relative to the prefix")
mark_as_advanced(CGAROD_INSTALL_CMAKEDIR)

set(_cgarods_installed cgarods_cga cgarods_rod cgarods_bullet)
if(CGAROD_HAVE_FCL)
    list(APPEND _cgarods_installed cgarods_fcl)
endif()
if(CGAROD_HAVE_VIDEO)
    list(APPEND _cgarods_installed cgarods_render cgarods_video)
endif()
install(TARGETS ${_cgarods_installed}
    EXPORT cgarodsTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Whole directories, so headers added later are installed without touching this file.
set(_cgarods_header_dirs cga/include/cga plugin/rod/include/cgarods plugin/bullet/include/cgarods)
if(CGAROD_HAVE_FCL)
    list(APPEND _cgarods_header_dirs plugin/fcl/include/cgarods)
endif()
if(CGAROD_HAVE_VIDEO)
    list(APPEND _cgarods_header_dirs plugin/render/include/cgarods plugin/video/include/cgarods)
endif()
install(DIRECTORY ${_cgarods_header_dirs}
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
    FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp" PATTERN "*.inl")

install(EXPORT cgarodsTargets
    NAMESPACE cgarods::
    DESTINATION ${CGAROD_INSTALL_CMAKEDIR})

configure_package_config_file(cmake/cgarodsConfig.cmake.in
    "${PROJECT_BINARY_DIR}/cgarodsConfig.cmake"
    INSTALL_DESTINATION ${CGAROD_INSTALL_CMAKEDIR})
# 0.x: a minor bump may break the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/cgarodsConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion)
install(FILES
    "${PROJECT_BINARY_DIR}/cgarodsConfig.cmake"
    "${PROJECT_BINARY_DIR}/cgarodsConfigVersion.cmake"
    cmake/cgarodsBullet.cmake
    DESTINATION ${CGAROD_INSTALL_CMAKEDIR})

# ---- Tests, demos, tools ---------------------------------------------------------------------

if(CGAROD_BUILD_DEMOS)
    add_subdirectory(demos)
endif()
if(CGAROD_BUILD_TOOLS)
    add_subdirectory(tools)
endif()
# After the tools: tests/ tests the cgarods command too.
if(CGAROD_BUILD_TESTS)
    # Here and not only in tests/: ctest looks for CTestTestfile.cmake in the top build dir.
    enable_testing()
    add_subdirectory(tests)
endif()

message(STATUS "cgarods ${PROJECT_VERSION}: build type '${CMAKE_BUILD_TYPE}', shared ${BUILD_SHARED_LIBS}, "
    "bullet double ${CGAROD_BULLET_DOUBLE}, fcl ${CGAROD_HAVE_FCL}, video ${CGAROD_HAVE_VIDEO}, "
    "sanitize ${CGAROD_SANITIZE}, tests ${CGAROD_BUILD_TESTS}, demos ${CGAROD_BUILD_DEMOS}, "
    "tools ${CGAROD_BUILD_TOOLS}")
