# Developer tools: benchmarks (not tests: they measure, they do not assert).

find_package(benchmark REQUIRED)
add_executable(cga_kernel_bench bench/kernel_bench.cpp)
target_link_libraries(cga_kernel_bench PRIVATE cgarods::cga benchmark::benchmark Eigen3::Eigen)
cgarods_set_warnings(cga_kernel_bench)
cgarods_set_sanitizers(cga_kernel_bench)

add_executable(rod_bench bench/rod_bench.cpp)
target_link_libraries(rod_bench PRIVATE cgarods::rod)
cgarods_set_warnings(rod_bench)
cgarods_set_sanitizers(rod_bench)

add_executable(bullet_bench bench/bullet_bench.cpp)
target_link_libraries(bullet_bench PRIVATE cgarods::plugin benchmark::benchmark)
cgarods_set_warnings(bullet_bench)
cgarods_set_sanitizers(bullet_bench)
