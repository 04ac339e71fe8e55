# cgarods_bullet_scene: the one Bullet scene set-up (a RodDynamicsWorld and its parts, owners of
# shapes, bodies and rods) of the Bullet tests (tests/plugin/bullet) and the stress tool. Not
# installed. tools/CMakeLists.txt adds it, and tests/CMakeLists.txt when the tools are off.
add_library(cgarods_bullet_scene STATIC src/scene.cpp)
target_include_directories(cgarods_bullet_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cgarods_bullet_scene PUBLIC cgarods::bullet)
cgarods_set_warnings(cgarods_bullet_scene)
cgarods_set_sanitizers(cgarods_bullet_scene)
