# Layering check of an installed cgarods, built by the install_fcl_without_bullet ctest: the FCL
# back-end (cgarods::fcl) and the rod core (cgarods::rod) bring no Bullet with them. Their
# transitive interface link libraries are walked at configure time, and a program that uses the
# FCL back-end with the rod core alone (no Bullet include path, no Bullet library) is built and run.
cmake_minimum_required(VERSION 3.21)
project(cgarods_fcl_only LANGUAGES CXX)

find_package(cgarods REQUIRED)
if(NOT cgarods_WITH_FCL)
    message(FATAL_ERROR "this cgarods was built without FCL")
endif()

# Every target reached from `target` through INTERFACE_LINK_LIBRARIES, into `out`.
function(_reach target out)
    set(seen ${${out}})
    if(NOT TARGET ${target} OR target IN_LIST seen)
        return()
    endif()
    list(APPEND seen ${target})
    get_target_property(libs ${target} INTERFACE_LINK_LIBRARIES)
    if(libs)
        foreach(lib ${libs})
            string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" lib "${lib}")
            if(TARGET ${lib})
                _reach(${lib} seen)
            else()
                list(APPEND seen ${lib})
            endif()
        endforeach()
    endif()
    set(${out} ${seen} PARENT_SCOPE)
endfunction()

foreach(layer cgarods::rod cgarods::fcl)
    set(_reached "")
    _reach(${layer} _reached)
    foreach(lib ${_reached})
        if(lib MATCHES "[Bb]ullet|BT_USE|LinearMath")
            message(FATAL_ERROR "${layer} links ${lib}: the layer must not depend on Bullet (reached: ${_reached})")
        endif()
    endforeach()
    message(STATUS "${layer} reaches: ${_reached}")
endforeach()

add_executable(cgarods_fcl_only main.cpp)
target_link_libraries(cgarods_fcl_only PRIVATE cgarods::fcl)
