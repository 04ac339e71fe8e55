# Demos. Until the scene demos land, the main job is a headless CGA sanity run.

add_executable(cga_sanity cga_sanity.cpp)
target_link_libraries(cga_sanity PRIVATE cgarods::cga)
cgarods_set_warnings(cga_sanity)
cgarods_set_sanitizers(cga_sanity)
