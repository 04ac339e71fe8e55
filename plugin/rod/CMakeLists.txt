# cgarods::rod: the rod physics of the paper's section 4 (meshes, material, real-time FEM,
# screw-located nodes, Iterated Commutators and implicit integration, plane contact). Needs no
# Bullet: cgarods::bullet wraps it into Bullet bodies.

cgarods_add_library(rod
    src/fem.cpp
    src/material.cpp
    src/mesh.cpp
    src/rod.cpp
    src/sphere_tree.cpp)
target_link_libraries(cgarods_rod PUBLIC cgarods::cga Eigen3::Eigen)
