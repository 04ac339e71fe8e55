# cgarods::cga: the conformal geometric algebra. Eigen only, no Bullet, so it can be used
# (and tested) without a physics engine.

add_library(cgarods_cga
    src/elements.cpp
    src/multivector.cpp)
add_library(cgarods::cga ALIAS cgarods_cga)
set_target_properties(cgarods_cga PROPERTIES
    EXPORT_NAME cga
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
    # Lets the static archive go into a consumer's shared library.
    POSITION_INDEPENDENT_CODE ON)

target_include_directories(cgarods_cga PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(cgarods_cga PUBLIC cxx_std_17)
# PUBLIC: the public headers are free to use Eigen types.
target_link_libraries(cgarods_cga PUBLIC Eigen3::Eigen)

cgarods_set_warnings(cgarods_cga)
cgarods_set_sanitizers(cgarods_cga)
