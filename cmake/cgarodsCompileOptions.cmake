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
    target_compile_options(${target} PRIVATE ${CGAROD_SANITIZE_FLAGS})
    if(_type STREQUAL "EXECUTABLE")
        target_link_options(${target} PRIVATE ${CGAROD_SANITIZE_FLAGS})
    else()
        target_link_options(${target} PUBLIC ${CGAROD_SANITIZE_FLAGS})
    endif()
endfunction()
