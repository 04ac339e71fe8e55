# cgarods::render: off-screen rendering of Bullet worlds and rods (EGL surfaceless + OpenGL 3.3
# core). Built only with CGAROD_WITH_VIDEO=ON; nothing else in the plugin depends on it.

cgarods_add_library(render src/renderer.cpp src/cosserat_tube.cpp)
target_link_libraries(cgarods_render PUBLIC cgarods::bullet PRIVATE OpenGL::EGL OpenGL::OpenGL)
