# The stress suite (numerical stability): its cases as a library, shared by the cgarods_stress
# tool (the full run, a Markdown table) and the ctest variant (tests/stress, label stress, short).
add_library(cgarods_stress_cases STATIC stress_cases.cpp)
target_include_directories(cgarods_stress_cases PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cgarods_stress_cases PUBLIC cgarods::bullet PRIVATE cgarods_reference cgarods_bullet_scene)
cgarods_set_warnings(cgarods_stress_cases)
cgarods_set_sanitizers(cgarods_stress_cases)

find_package(CLI11 REQUIRED CONFIG)
add_executable(cgarods_stress main.cpp)
target_link_libraries(cgarods_stress PRIVATE cgarods_stress_cases CLI11::CLI11)
cgarods_set_warnings(cgarods_stress)
cgarods_set_sanitizers(cgarods_stress)
