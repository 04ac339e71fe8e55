# cgarods::video: video capture and PNGs of RGB frames through OpenCV (FFmpeg). Needs neither
# Bullet nor EGL. Built only with CGAROD_WITH_VIDEO=ON.

cgarods_add_library(video src/video.cpp)
target_link_libraries(cgarods_video PRIVATE opencv_core opencv_imgproc opencv_videoio opencv_imgcodecs)
