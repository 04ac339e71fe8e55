# Developer tools: benchmarks (not tests: they measure, they do not assert).

# The references rods are held against (beam theory, the elastica, face loads, node selectors)
# and the one Bullet scene set-up, shared by the tools and the tests (libraries, not installed).
add_subdirectory(reference)
add_subdirectory(bullet_scene)

find_package(benchmark REQUIRED)
add_executable(cga_kernel_bench bench/kernel_bench.cpp)
target_link_libraries(cga_kernel_bench PRIVATE cgarods::cga benchmark::benchmark Eigen3::Eigen)
cgarods_set_warnings(cga_kernel_bench)
cgarods_set_sanitizers(cga_kernel_bench)

add_executable(rod_bench bench/rod_bench.cpp)
target_link_libraries(rod_bench PRIVATE cgarods::rod cgarods_reference)
cgarods_set_warnings(rod_bench)
cgarods_set_sanitizers(rod_bench)


# The cgarods command and the scene reader it runs (a library for the tests too; not installed).
find_package(nlohmann_json 3 REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
add_library(cgarods_scene STATIC cli/scene.cpp cli/scene_cosserat.cpp)
target_include_directories(cgarods_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(cgarods_scene PUBLIC cgarods::bullet PRIVATE cgarods_reference nlohmann_json::nlohmann_json)
if(TARGET cgarods_fcl)
    target_link_libraries(cgarods_scene PRIVATE cgarods::fcl)
    target_compile_definitions(cgarods_scene PRIVATE CGAROD_SCENE_WITH_FCL)
endif()
cgarods_set_warnings(cgarods_scene)
cgarods_set_sanitizers(cgarods_scene)

add_executable(cgarods cli/main.cpp)
target_link_libraries(cgarods PRIVATE cgarods_scene CLI11::CLI11)
if(TARGET cgarods_render)
    target_link_libraries(cgarods PRIVATE cgarods::render cgarods::video)
    target_compile_definitions(cgarods PRIVATE CGAROD_CLI_WITH_VIDEO)
endif()
target_compile_definitions(cgarods PRIVATE CGAROD_DEMO_DIR="${PROJECT_SOURCE_DIR}/demos/scenes")
cgarods_set_warnings(cgarods)
cgarods_set_sanitizers(cgarods)

# Rods in Bullet worlds: coupling cost, skipping, threads (it runs the shared scene rod_field).
add_executable(bullet_bench bench/bullet_bench.cpp)
target_link_libraries(bullet_bench PRIVATE cgarods_scene cgarods_bullet_scene benchmark::benchmark)
target_compile_definitions(bullet_bench PRIVATE CGAROD_DEMO_DIR="${PROJECT_SOURCE_DIR}/demos/scenes")
cgarods_set_warnings(bullet_bench)
cgarods_set_sanitizers(bullet_bench)

# Bullet's own deformables on the rod problems (peers of the run-time-against-error sweep).
add_subdirectory(peers)
# Run time against error of rods and peers (needs the peers and CLI11, found above).
add_subdirectory(accuracy)
# The stress suite (numerical stability); its cases also run short in ctest (label stress).
add_subdirectory(stress)
