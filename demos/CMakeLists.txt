# Demos: the scene files in scenes/ (run by the cgarods command, tools/cli), and a headless CGA
# sanity run that prints what the algebra computed next to what it must be.

add_executable(cga_sanity cga_sanity.cpp)
target_link_libraries(cga_sanity PRIVATE cgarods::cga)
cgarods_set_warnings(cga_sanity)
cgarods_set_sanitizers(cga_sanity)
