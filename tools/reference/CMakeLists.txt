# cgarods_reference: the references that tests, tools and benchmarks hold rods against (beam
# theory, the elastica, face loads, node selectors). Eigen and the rod core only, no Bullet; not
# installed. tools/CMakeLists.txt adds it, and tests/CMakeLists.txt when the tools are off.
add_library(cgarods_reference STATIC src/beam.cpp src/elastica.cpp src/face_load.cpp src/nodes.cpp)
target_include_directories(cgarods_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cgarods_reference PUBLIC cgarods::rod Eigen3::Eigen)
cgarods_set_warnings(cgarods_reference)
cgarods_set_sanitizers(cgarods_reference)
