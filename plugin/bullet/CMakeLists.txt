# cgarods::bullet: the Bullet adapter of cgarods (rod bodies, the rods' collision algorithm, the
# world and the action). Its ABI depends on Bullet's precision, see
# include/cgarods/bullet/config.h.

cgarods_add_library(bullet
    src/contact_rules.cpp
    src/cosserat_body.cpp
    src/cosserat_world.cpp
    src/cosserat_parallel.cpp
    src/cosserat_penetration.cpp
    src/cosserat_rod_contacts.cpp
    src/penetration.cpp
    src/plugin.cpp
    src/profile.cpp
    src/rod_body.cpp
    src/rod_collision.cpp
    src/rod_collision_algorithm.cpp
    src/rod_collision_features.cpp
    src/rod_rod_collision.cpp
    src/rod_contact_queries.cpp
    src/rod_couplings.cpp
    src/kinematic_bodies.cpp
    src/rod_dynamics_world.cpp
    src/rod_world.cpp)
target_link_libraries(cgarods_bullet PUBLIC cgarods::cga cgarods::rod cgarods::Bullet)
# oneTBB steps independent groups of rods in parallel (RodSystem::setThreads). Debian's Bullet
# is built without BT_THREADSAFE, so its own task scheduler runs everything on one thread.
find_package(TBB REQUIRED CONFIG)
target_link_libraries(cgarods_bullet PRIVATE TBB::tbb)
# PUBLIC: every translation unit that includes a cgarods or Bullet header must agree on
# btScalar. cgarods::Bullet carries it too; stating it here keeps it visible on the adapter.
if(CGAROD_BULLET_DOUBLE)
    target_compile_definitions(cgarods_bullet PUBLIC BT_USE_DOUBLE_PRECISION)
endif()
target_compile_definitions(cgarods_bullet PRIVATE CGAROD_VERSION_STRING="${PROJECT_VERSION}")
