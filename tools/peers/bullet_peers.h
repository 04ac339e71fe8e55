// Bullet's own deformable bodies on the problems our rods solve: same tetrahedra, same E, nu,
// rho, same loads, for an honest run-time-against-error comparison (tools/accuracy).
//
// Three peers, all built directly from the TetMesh (one Bullet node per mesh node, one tetra per
// element, one link per unique tetra edge; lumped masses rho V / 4 per tet corner, pinned nodes
// mass 0):
//  - SoftBody: the classic btSoftBody in a btSoftRigidDynamicsWorld. It CANNOT express E and nu:
//    its links are position-based distance constraints with a stiffness coefficient in [0, 1]
//    (kLST = 1 here, the stiffest) solved by m_cfg.piterations Gauss-Seidel sweeps per step. Its
//    effective stiffness depends on dt, the iteration count and the mesh, not on the material.
//    Nothing here calibrates it: its error is whatever it gets.
//  - DeformableLinearElasticity: a btSoftBody in a btDeformableMultiBodyDynamicsWorld with
//    btDeformableLinearElasticityForce(mu, lambda, alpha, beta) and btDeformableGravityForce.
//    Bullet's "linear elasticity" is in fact corotated: each tet's rotation is extracted
//    (btMatrix3x3::extractRotation, tolerance 0.01 rad) and the linear stress acts in that frame.
//    Implicit backward Euler (setImplicit(true)), PeerSolverSettings::newtonIterations Newton
//    steps per time step (Bullet's default 1: linearly implicit), each a CG solve with the mass
//    preconditioner and the fixed nodes projected out (setUseProjection(true), as Bullet's
//    volumetric demos), no line search; contact solver info as in Bullet's VolumetricDeformable
//    (m_deformable_erp 0.3, m_deformable_maxErrorReduction 200, 100 iterations, split impulse).
//  - DeformableCorotated: the same with btDeformableCorotatedForce(mu, lambda). Bullet gives that
//    force no force differential, so the "implicit" solve treats its elastic force explicitly
//    (at x_n + dt v_n): it is stable only for dt below about 1 / omega_max of the mesh. On the
//    1 x 0.1 x 0.1 m, E = 1e7 cantilever it blows up at dt = 1e-3 on every mesh; it needs
//    dt <= 3e-4 at 10x1 cells and <= 1e-4 at 20x2. That is Bullet's behaviour (ok = false).
//
// Lame parameters: mu = E / (2 (1 + nu)), lambda = E nu / ((1 + nu) (1 - 2 nu)).
//
// Rayleigh damping C = alpha M + beta K:
//  - DeformableLinearElasticity: exact; Bullet's damping_alpha / damping_beta are the same alpha
//    (force -alpha m v per node) and beta (stress beta C : sym(grad v), in the corotated frame),
//    integrated implicitly.
//  - DeformableCorotated: btDeformableCorotatedForce has no damping, so a second force supplies it:
//    a btDeformableLinearElasticityForce with the same mu, lambda, alpha, beta whose elastic terms
//    are switched off (only its damping terms act). Added only when alpha or beta > 0.
//  - SoftBody: only mass-proportional damping exists (m_cfg.kDP scales the velocity by 1 - kDP
//    each step); kDP = 1 - exp(-alpha dt). beta has no equivalent and is ignored (noted in
//    PeerResult::message). Position-based links also damp numerically on their own.
//
// Ground: Bullet's soft-rigid contacts evaluate a sparse signed distance field by GJK, which
// works on convex shapes only; a btStaticPlaneShape (concave) gives distance 0 everywhere, so a
// soft body never touches it correctly. The ground is therefore a static btBoxShape, 200 x 200 x
// 2 m, whose top face is the plane z = groundHeight (normal +z), friction 0.5 (rigid friction
// 0.5 times m_cfg.kDF = 1). Deformables collide with it by SDF_RD | SDF_RDN (node contacts, as
// in Bullet's DeformableDemo), the SoftBody by SDF_RS (Bullet's default). Collision margin 1 mm.
//
// Limitations: no self-contact, no rigid bodies other than the ground, linear tets only.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "cga/types.h"
#include "cgarods/rod/material.h"
#include "cgarods/rod/mesh.h"

namespace cgarods::peers {

/// Which Bullet body runs the problem (see the file comment).
enum class PeerModel {
    SoftBody,                    ///< classic btSoftBody, links from the tetra edges (no E, nu)
    DeformableLinearElasticity,  ///< btDeformableBody with btDeformableLinearElasticityForce
    DeformableCorotated,         ///< btDeformableBody with btDeformableCorotatedForce
};

/// "softbody", "deformable-linear" or "deformable-corotated" (stable, for tables and files).
const char* name(PeerModel model);

/// Bullet-only solver knobs. The defaults aim at accuracy; they are what a run is measured with
/// unless the caller sweeps them.
struct PeerSolverSettings {
    /// SoftBody only: position-solver sweeps per step (m_cfg.piterations), >= 1. Bullet's default
    /// is 1; more makes the links stiffer and the step costlier. Usually 50.
    int softBodyIterations = 50;
    /// Deformables only: cap on CG iterations per linear solve (Bullet's default 300), >= 1.
    /// A safety cap: cgTolerance ends the solves first. Usually 1000.
    int cgMaxIterations = 1000;
    /// Deformables only: CG stops when r^T M^-1 r < cgTolerance * min(1, r0^T M^-1 r0), i.e. a
    /// relative residual of sqrt(cgTolerance) in the M^-1 norm; > 0. Bullet's default is
    /// SIMD_EPSILON (2.2e-16), which in practice runs to the cap; 1e-8 gave the same cantilever
    /// numbers as 1e-12 to 5 digits at 2/3 of the cost (peers_check).
    double cgTolerance = 1e-8;
    /// Deformables only: Newton iterations per step (Bullet's default 1, linearly implicit
    /// Euler), >= 1. More only helps DeformableLinearElasticity (corotated has no Jacobian).
    int newtonIterations = 1;
};

/// One problem, as our rods get it.
struct PeerProblem {
    /// Linear (4-node) tets, positively oriented. Quadratic meshes are refused
    /// (std::invalid_argument): Bullet has no 10-node elements.
    TetMesh mesh;
    /// E, nu, rho and Rayleigh damping (mapped as in the file comment).
    Material material;
    /// Fixed nodes (mass 0 in Bullet); indices into mesh.nodes.
    std::vector<int> pinned;
    /// Gravity in m/s^2.
    cga::Vec3 gravity{0, 0, 0};
    /// Constant dead loads (node index, force in N), applied every step; pinned nodes ignore them.
    std::vector<std::pair<int, cga::Vec3>> nodeForces;
    /// Adds the ground: the plane z = groundHeight, normal +z, friction 0.5 (see above).
    bool groundPlane = false;
    /// Height of the ground plane in m (used only with groundPlane).
    double groundHeight = 0;
    /// The world's fixed step in s, > 0. Usually 1e-3.
    double dt = 1e-3;
    /// Simulated time in s, >= 0; steps = round(duration / dt).
    double duration = 1.0;
    /// Nodes whose positions are recorded after every step.
    std::vector<int> probes;
    /// Bullet-only knobs.
    PeerSolverSettings solver;
};

/// What a run gives back. Never holds NaN: on a blow-up the last finite values stay.
struct PeerResult {
    /// False if Bullet blew up: a non-finite position, |x| > 1e6 m, or a node farther from rest
    /// than 1000 mesh diagonals + (|g| + sum |F| / M) t^2 (twice what gravity and the loads
    /// could explain). The run stops there; message names the step and the node.
    bool ok = true;
    /// Why ok is false; when ok, notes on what could not be mapped (e.g. Rayleigh beta ignored).
    std::string message;
    /// Simulated time after each completed step, s.
    std::vector<double> times;
    /// [step][probe]: positions of the probes after each completed step, m.
    std::vector<std::vector<cga::Vec3>> probeTrajectory;
    /// All nodes after the last completed step, m (mesh order).
    std::vector<cga::Vec3> finalPositions;
    /// Wall time of the stepping loop only (not set-up or tear-down), steady_clock, s. Includes
    /// the per-step probe copy and blow-up check.
    double wallSeconds = 0;
    /// Completed steps.
    int steps = 0;
    /// Sum of Bullet's node masses, kg (pinned nodes count 0): check against rho V.
    double totalMass = 0;
};

/// Builds the Bullet world for `model`, steps it duration / dt times and frees everything.
/// Throws std::invalid_argument naming the bad field (quadratic mesh, index out of range,
/// dt <= 0, ...) and cgarods::MeshError for a broken mesh (cgarods::validate). Do not run peers
/// concurrently: Bullet's profiler (CProfileManager) is global.
PeerResult runPeer(PeerModel model, const PeerProblem& problem);

}  // namespace cgarods::peers
