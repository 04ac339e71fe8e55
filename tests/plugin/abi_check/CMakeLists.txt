# Built twice by the abi_precision_* ctests against an installed cgarods. The package's own
# BT_USE_DOUBLE_PRECISION is stripped and ABI_CHECK_DOUBLE decides instead, simulating a
# consumer compiled with (or without) the define, whatever the package says.
cmake_minimum_required(VERSION 3.21)
project(cgarods_abi_check LANGUAGES CXX)

option(ABI_CHECK_DOUBLE "Compile this consumer with BT_USE_DOUBLE_PRECISION" ON)

find_package(cgarods REQUIRED)

foreach(_target cgarods::bullet cgarods::Bullet)
    set_property(TARGET ${_target} PROPERTY INTERFACE_COMPILE_DEFINITIONS "")
endforeach()

add_executable(cgarods_abi_check main.cpp)
target_link_libraries(cgarods_abi_check PRIVATE cgarods::bullet)
if(ABI_CHECK_DOUBLE)
    target_compile_definitions(cgarods_abi_check PRIVATE BT_USE_DOUBLE_PRECISION)
endif()
message(STATUS "abi_check: package double ${cgarods_BULLET_DOUBLE}, consumer double ${ABI_CHECK_DOUBLE}")
