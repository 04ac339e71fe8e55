# Stand-alone consumer of an installed cgarods, built by the install_consumer ctest: proves
# find_package(cgarods) alone provides everything (Eigen, Bullet, precision define, and FCL with
# tinyobjloader for cgarods::fcl).
cmake_minimum_required(VERSION 3.21)
project(cgarods_consumer LANGUAGES CXX)

find_package(cgarods REQUIRED)

# The test passes the prefix it installed to; make sure that is the package we got and not
# one installed elsewhere on the system.
if(DEFINED CGAROD_EXPECTED_PREFIX)
    file(REAL_PATH "${cgarods_DIR}" _found)
    file(REAL_PATH "${CGAROD_EXPECTED_PREFIX}" _expected)
    string(FIND "${_found}/" "${_expected}/" _pos)
    if(NOT _pos EQUAL 0)
        message(FATAL_ERROR "found cgarods in ${cgarods_DIR}, expected under ${CGAROD_EXPECTED_PREFIX}")
    endif()
endif()
message(STATUS "cgarods ${cgarods_VERSION} from ${cgarods_DIR}, Bullet double: ${cgarods_BULLET_DOUBLE}")

add_executable(cgarods_consumer main.cpp)
target_link_libraries(cgarods_consumer PRIVATE cgarods::bullet)
if(cgarods_WITH_FCL)  # the FCL back-end through the package too
    target_link_libraries(cgarods_consumer PRIVATE cgarods::fcl)
    target_compile_definitions(cgarods_consumer PRIVATE CONSUMER_WITH_FCL)
endif()
