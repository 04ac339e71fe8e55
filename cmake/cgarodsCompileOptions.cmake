# Per-target build settings for cgarods' own targets. Everything is attached to targets (never
# to directories or CMAKE_CXX_FLAGS) so it neither leaks into consumers nor into third-party
# code built in the same tree.

include_guard(GLOBAL)

# Warnings as errors on our code only: PRIVATE, so consumers of cgarods::* never see them.
# Dependencies come in through imported targets, whose include dirs are SYSTEM, so their
# headers do not trip -Werror.
function(cgarods_set_warnings target)
    get_target_property(_type ${target} TYPE)
    if(_type STREQUAL "INTERFACE_LIBRARY")
        return() # nothing is compiled; PRIVATE flags do not apply
    endif()
    target_compile_options(${target} PRIVATE
        $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-Wall -Wextra -Werror>
        $<$<CXX_COMPILER_ID:MSVC>:/W4 /WX>)
endfunction()

# CGAROD_SANITIZE: ASan + UBSan, and any UB report is fatal (-fno-sanitize-recover).
# Executables link the runtimes themselves. Libraries also pass the link flags on (INTERFACE):
# an instrumented static archive needs the runtime in whatever executable ends up linking it,
# including the installed-package consumer test.
set(CGAROD_SANITIZE_FLAGS
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)

function(cgarods_set_sanitizers target)
    if(NOT CGAROD_SANITIZE)
        return()
    endif()
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
        message(FATAL_ERROR "CGAROD_SANITIZE needs GCC or Clang (got ${CMAKE_CXX_COMPILER_ID})")
    endif()
    get_target_property(_type ${target} TYPE)
    if(_type STREQUAL "INTERFACE_LIBRARY")
        return()
    endif()
    if(_type STREQUAL "EXECUTABLE")
        target_compile_options(${target} PRIVATE ${CGAROD_SANITIZE_FLAGS})
        target_link_options(${target} PRIVATE ${CGAROD_SANITIZE_FLAGS})
    else()
        # PUBLIC compile flags too: Eigen picks its allocator by __SANITIZE_ADDRESS__, so inline
        # Eigen code in our headers must be compiled alike in the library and its users.
        target_compile_options(${target} PUBLIC ${CGAROD_SANITIZE_FLAGS})
        target_link_options(${target} PUBLIC ${CGAROD_SANITIZE_FLAGS})
    endif()
endfunction()

# cgarods_add_library(NAME SOURCES...): the library cgarods_NAME with its alias cgarods::NAME,
# public headers in ./include, C++17, our warnings and sanitizers. Every cgarods library is made
# this way, so they install and export alike.
function(cgarods_add_library name)
    add_library(cgarods_${name} ${ARGN})
    add_library(cgarods::${name} ALIAS cgarods_${name})
    set_target_properties(cgarods_${name} PROPERTIES
        EXPORT_NAME ${name}
        VERSION ${PROJECT_VERSION}
        SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
        # Lets the static archive go into a consumer's shared library.
        POSITION_INDEPENDENT_CODE ON)
    target_include_directories(cgarods_${name} PUBLIC
        $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_compile_features(cgarods_${name} PUBLIC cxx_std_17)
    cgarods_set_warnings(cgarods_${name})
    cgarods_set_sanitizers(cgarods_${name})
endfunction()
