# cgarods::rod: the rod physics of the paper's section 4 (meshes, material, real-time FEM,
# screw-located nodes, Iterated Commutators and implicit integration, plane contact). Needs no
# Bullet: cgarods::bullet wraps it into Bullet bodies.

cgarods_add_library(rod
    src/fem.cpp
    src/material.cpp
    src/mesh.cpp
    src/sphere_tree.cpp
    src/surface_geometry.cpp
    # The rod, one job a file (private headers beside them: rod_internal.h, elastic_model.h,
    # implicit_system.h, corotational_tangent.h).
    src/rod_settings.cpp
    src/rod_state.cpp
    src/rod_contact.cpp
    src/elastic_linear.cpp
    src/elastic_per_vertex.cpp
    src/corotational_tangent.cpp
    src/elastic_per_element.cpp
    src/explicit_integrator.cpp
    src/block_ldlt.cpp
    src/implicit_integrator.cpp
    src/implicit_newton.cpp
    src/implicit_newton_contacts.cpp
    src/implicit_newton_reuse.cpp
    src/implicit_newton_supports.cpp
    src/static_solver.cpp
    src/rod_step.cpp
    src/rod_diagnostics.cpp
    # The Cosserat rod (cosserat.h; private cosserat_internal.h, cosserat_se3.h).
    src/cosserat_se3.cpp
    src/cosserat_segment.cpp
    src/cosserat_rod.cpp
    src/cosserat_solve.cpp
    src/cosserat_couplings.cpp)
target_link_libraries(cgarods_rod PUBLIC cgarods::cga Eigen3::Eigen)
