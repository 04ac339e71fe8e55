# The plugin's layers, one folder and one target each, in dependency order (each links only the
# ones above it in this list):
#   rod/     cgarods::rod     the rod physics: meshes, material, FEM, integrators (Eigen + cga)
#   bullet/  cgarods::bullet  the Bullet adapter: rod bodies, collision, the world and the action
#   fcl/     cgarods::fcl     rods against FCL geometry (CGAROD_WITH_FCL)
#   render/  cgarods::render  off-screen rendering of Bullet worlds, EGL + OpenGL (CGAROD_WITH_VIDEO)
#   video/   cgarods::video   video capture and PNGs of any RGB frames, OpenCV (CGAROD_WITH_VIDEO)

add_subdirectory(rod)
add_subdirectory(bullet)

if(CGAROD_HAVE_FCL)
    add_subdirectory(fcl)
endif()

if(CGAROD_HAVE_VIDEO)
    add_subdirectory(render)
    add_subdirectory(video)
endif()
