# cgarods::render: off-screen rendering (EGL surfaceless + OpenGL 3.3 core) and video capture
# (OpenCV). Built only with CGAROD_WITH_VIDEO=ON; nothing else in the plugin depends on it.

cgarods_add_library(render src/renderer.cpp src/video.cpp)
target_link_libraries(cgarods_render PUBLIC cgarods::plugin
    PRIVATE opencv_core opencv_imgproc opencv_videoio opencv_imgcodecs OpenGL::EGL OpenGL::OpenGL)
