# Wraps Bullet's variable-only package config in an imported target, cgarods::Bullet.
#
# Used twice: by the cgarods build (CMakeLists.txt) and by the installed cgarodsConfig.cmake,
# so the exported cgarods::bullet can name cgarods::Bullet and a consumer gets Bullet's include
# dir, libraries and precision define from find_package(cgarods) alone.
#
# Expects: find_package(Bullet) has just run (BULLET_* variables), and cgarods_BULLET_DOUBLE
# says which precision cgarods was built for. Sets _cgarods_bullet_error on failure (the
# caller reports it: FATAL_ERROR in the build, <Pkg>_NOT_FOUND_MESSAGE in the config).
#
# Why not use BULLET_* directly: Bullet's BulletConfig.cmake (upstream and Debian) gives
# BULLET_INCLUDE_DIRS / BULLET_LIBRARY_DIRS relative to BULLET_ROOT_DIR and bare library
# names, which are unusable in an exported target.

set(_cgarods_bullet_error "")
if(TARGET cgarods::Bullet)
    return()
endif()

# Does the Bullet package found have the precision cgarods was built with?
if(BULLET_DEFINITIONS MATCHES "BT_USE_DOUBLE_PRECISION")
    set(_cgarods_bullet_is_double ON)
else()
    set(_cgarods_bullet_is_double OFF)
endif()
if(cgarods_BULLET_DOUBLE)
    set(_cgarods_bullet_want_double ON)
else()
    set(_cgarods_bullet_want_double OFF)
endif()
if(NOT _cgarods_bullet_is_double STREQUAL _cgarods_bullet_want_double)
    set(_cgarods_bullet_error
        "Bullet config ${Bullet_CONFIG} has BT_USE_DOUBLE_PRECISION=${_cgarods_bullet_is_double}, "
        "cgarods wants ${_cgarods_bullet_want_double} (CGAROD_BULLET_DOUBLE)")
    return()
endif()

# Relative entries are relative to BULLET_ROOT_DIR.
set(_cgarods_bullet_inc_hints "")
foreach(_dir IN LISTS BULLET_INCLUDE_DIRS BULLET_INCLUDE_DIR)
    if(NOT IS_ABSOLUTE "${_dir}")
        set(_dir "${BULLET_ROOT_DIR}/${_dir}")
    endif()
    list(APPEND _cgarods_bullet_inc_hints "${_dir}")
endforeach()
set(_cgarods_bullet_lib_hints "")
foreach(_dir IN LISTS BULLET_LIBRARY_DIRS)
    if(NOT IS_ABSOLUTE "${_dir}")
        set(_dir "${BULLET_ROOT_DIR}/${_dir}")
    endif()
    list(APPEND _cgarods_bullet_lib_hints "${_dir}")
endforeach()

find_path(CGAROD_BULLET_INCLUDE_DIR btBulletDynamicsCommon.h
    HINTS ${_cgarods_bullet_inc_hints}
    PATH_SUFFIXES bullet)
mark_as_advanced(CGAROD_BULLET_INCLUDE_DIR)
if(NOT CGAROD_BULLET_INCLUDE_DIR)
    set(_cgarods_bullet_error "btBulletDynamicsCommon.h not found (hints: ${_cgarods_bullet_inc_hints})")
    return()
endif()

# Dependents before dependencies, for static Bullet builds. Use the name the config lists
# (Debian: "LinearMath-float64" in the double config), falling back to the plain name.
set(_cgarods_bullet_libs "")
foreach(_comp BulletSoftBody BulletDynamics BulletCollision LinearMath)
    set(_name ${_comp})
    foreach(_listed IN LISTS BULLET_LIBRARIES)
        if(_listed MATCHES "^${_comp}(-float64)?$")
            set(_name ${_listed})
        endif()
    endforeach()
    # The cache entry is named after the library, so both precisions can coexist in one cache.
    string(MAKE_C_IDENTIFIER "CGAROD_BULLET_${_name}_LIBRARY" _var)
    find_library(${_var} NAMES ${_name} HINTS ${_cgarods_bullet_lib_hints})
    mark_as_advanced(${_var})
    if(NOT ${_var})
        set(_cgarods_bullet_error "Bullet library ${_name} not found (hints: ${_cgarods_bullet_lib_hints})")
        return()
    endif()
    list(APPEND _cgarods_bullet_libs "${${_var}}")
endforeach()

add_library(cgarods::Bullet INTERFACE IMPORTED)
set_target_properties(cgarods::Bullet PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${CGAROD_BULLET_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${_cgarods_bullet_libs}")
if(_cgarods_bullet_is_double)
    set_property(TARGET cgarods::Bullet PROPERTY INTERFACE_COMPILE_DEFINITIONS BT_USE_DOUBLE_PRECISION)
endif()
