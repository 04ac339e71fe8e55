# Run time against error (cgarods_accuracy): the reference problems, the sweep, the plots. The
# plots need OpenCV, found with the video back-end; without it the tool is not built.
if(NOT CGAROD_HAVE_VIDEO)
    message(STATUS "cgarods: no cgarods_accuracy (it draws its plots with OpenCV: CGAROD_WITH_VIDEO=ON)")
    return()
endif()
add_executable(cgarods_accuracy accuracy.cpp problems.cpp plot.cpp)
target_link_libraries(cgarods_accuracy PRIVATE cgarods_peers cgarods_reference cgarods::rod CLI11::CLI11 opencv_core opencv_imgproc opencv_imgcodecs)
cgarods_set_warnings(cgarods_accuracy)
cgarods_set_sanitizers(cgarods_accuracy)
