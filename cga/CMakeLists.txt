# cgarods::cga: the conformal geometric algebra. Eigen only, no Bullet, so it can be used
# (and tested) without a physics engine.

cgarods_add_library(cga
    src/elements.cpp
    src/multivector.cpp)
# PUBLIC: the public headers are free to use Eigen types.
target_link_libraries(cgarods_cga PUBLIC Eigen3::Eigen)
