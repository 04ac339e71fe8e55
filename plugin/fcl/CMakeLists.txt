# cgarods::fcl: rods against FCL geometry (an environment in FCL's dynamic AABB tree, meshes from
# OBJ files). Built only with CGAROD_WITH_FCL=ON; nothing else depends on it. It links the rod
# core and FCL, not Bullet (the obstacle seam, cgarods/rod/obstacles.h).

find_package(tinyobjloader REQUIRED CONFIG)
cgarods_add_library(fcl src/fcl_environment.cpp src/fcl_mesh_features.cpp src/fcl_penetration.cpp src/obj_mesh.cpp)
target_link_libraries(cgarods_fcl PUBLIC cgarods::rod fcl PRIVATE tinyobjloader::tinyobjloader)
