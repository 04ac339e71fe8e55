# Bullet's own deformable bodies on the rod problems: the peers of the run-time-against-error
# sweep (tools/accuracy), and peers_check, which checks them against Euler-Bernoulli numbers.
add_library(cgarods_peers STATIC bullet_peers.cpp)
target_include_directories(cgarods_peers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cgarods_peers PUBLIC cgarods::rod cgarods::Bullet)
target_compile_features(cgarods_peers PUBLIC cxx_std_17)
cgarods_set_warnings(cgarods_peers)
cgarods_set_sanitizers(cgarods_peers)

add_executable(peers_check peers_check.cpp)
target_link_libraries(peers_check PRIVATE cgarods_peers cgarods_reference)
cgarods_set_warnings(peers_check)
cgarods_set_sanitizers(peers_check)
