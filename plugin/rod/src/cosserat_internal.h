// What the Cosserat rod's source files share (private: not installed): the segment's stress
// wrenches and their derivatives, the nodes' generalized mass (eq. 13) and loads, over a state
// that is the rod's or a Newton iterate's. One job a file:
//   cosserat_rod.cpp       construction, state, energies, momenta, the explicit steps
//   cosserat_segment.cpp   a segment's strain, stress wrenches and their derivatives
//   cosserat_solve.cpp     the implicit step and the static solve (Newton over the chain)
//   cosserat_couplings.cpp contacts and holds inside the implicit step
#pragma once

#include <vector>

#include "cgarods/rod/cosserat.h"
#include "cosserat_se3.h"

namespace cgarods {

struct CosseratChainSystem;

struct CosseratRod::Internals {
    using Vec6 = detail::Vec6;
    using Mat6 = detail::Mat6;
    using Mat12 = Eigen::Matrix<double, 12, 12>;
    using NewtonMatrix = CosseratRod::NewtonMatrix;

    /// A segment's state at its nodes' motors and twists: the relative motor, its strain twist
    /// xi, the stress sigma (elastic and damping), g = J^T sigma (J = J_r^-1(xi); the wrench on b
    /// is -g, on a A^T g, A = Ad(~M_rel)) and the elastic energy. The wrenches and the stiffness
    /// of one iterate share it.
    struct SegmentState {
        cga::Motor rel;
        Vec6 xi, sigma, g;
        double energy = 0;
    };
    /// Adds the segment's wrenches on its nodes: -g on b, g moved to a by the relative motor.
    static void addWrenches(const SegmentState& state, Vec6& Wa, Vec6& Wb);
    static SegmentState segmentState(const CosseratRod& rod, int s, const cga::Motor& Ma, const cga::Motor& Mb,
                                     const Vec6& Va, const Vec6& Vb);
    /// The elastic and damping wrenches of segment s on its nodes a = s and b = s + 1 (body
    /// frames, Plucker (tau; f)), added to Wa and Wb; returns its elastic energy.
    static double segmentWrenches(const CosseratRod& rod, int s, const cga::Motor& Ma, const cga::Motor& Mb,
                                  const Vec6& Va, const Vec6& Vb, Vec6& Wa, Vec6& Wb);
    /// -d(Wa, Wb) / d(da, db) for perturbations M -> M exp(1/2 d) of the two motors at fixed
    /// velocities, analytic (cosserat_segment.cpp); from the motors, or from their state.
    static Mat12 segmentStiffness(const CosseratRod& rod, int s, const cga::Motor& Ma, const cga::Motor& Mb,
                                  const Vec6& Va, const Vec6& Vb);
    static Mat12 segmentStiffness(const CosseratRod& rod, const SegmentState& state);
    /// -d(Wa, Wb) / d(Va, Vb): the strain-rate damping's, exact (it is linear in them).
    static Mat12 segmentDamping(const CosseratRod& rod, int s, const cga::Motor& Ma, const cga::Motor& Mb);

    /// The node's generalized mass, eq. (13): diag(I, m 1) in its body frame.
    static Mat6 mass(const CosseratRod& rod, int node);
    static Vec6 massDiagonal(const CosseratRod& rod, int node);
    /// The Newton-Euler terms of a body frame, (w x I w; m w x v), and their derivative in V.
    static Vec6 gyroscopic(const CosseratRod& rod, int node, const Vec6& V);
    static Mat6 gyroscopicDerivative(const CosseratRod& rod, int node, const Vec6& V);
    /// Gravity and the dead load on a node with motor M, in its body frame, and -d/dd of it.
    static Vec6 loadWrench(const CosseratRod& rod, int node, const cga::Motor& M);
    static Mat6 loadStiffness(const CosseratRod& rod, int node, const cga::Motor& M);
    /// The loads' potential at motors M, -sum_i (m_i g + F_i) . x_i (the dead torques have none:
    /// the line search's second criterion leaves them out), at a static solve's load step.
    static double loadPotential(const CosseratRod& rod, const std::vector<cga::Motor>& M);

    /// Every node's wrench (elastic, damping and, with `loads`, the loads) at motors M and body
    /// twists V; returns the elastic energy.
    static double wrenches(const CosseratRod& rod, const std::vector<cga::Motor>& M, const std::vector<Vec6>& V,
                           std::vector<Vec6>& W, bool loads, std::vector<SegmentState>* states = nullptr);

    using DriveList = std::vector<CosseratRod::Drive>;
    /// The held nodes' motors and twists at the end of a step of dt (m_heldMotor, m_heldTwist):
    /// a clamp's own motor at rest, a drive's target and the twist that reaches it, a pin at
    /// rest in its location. Throws std::runtime_error on a drive's non-finite motor.
    static void holdFor(CosseratRod& rod, double dt);
    /// Sets a node's held components of V (Plucker) to its held twist's.
    static void holdTwist(const CosseratRod& rod, int node, Vec6& V);
    /// A clamped or driven node's motor at the step's end (holdFor).
    static const cga::Motor& heldMotor(const CosseratRod& rod, int node) { return rod.m_heldMotor[static_cast<size_t>(node)]; }

    /// The implicit step (cosserat_solve.cpp) from the rod's state into M, T with the
    /// couplings (may be null); its Newton iterations and the Newton matrices it factorised
    /// into the rod's counts (m_lastIterations, m_lastMatrices), the matrix kept in the rod for
    /// the next step. Throws std::runtime_error when it does not converge.
    static void implicitStep(CosseratRod& rod, double dt, const CosseratCouplings* couplings, std::vector<cga::Motor>& M,
                             std::vector<cga::Twist>& T);
    /// Forgets the kept Newton matrix (the state or the holds changed from outside a step).
    static void forgetNewtonMatrix(CosseratRod& rod) { rod.m_newton.matrix.reset(); }

    // Contacts and holds in the implicit step (cosserat_couplings.cpp), at end motors M of a
    // step from M0.
    /// Throws std::invalid_argument naming the coupling and its bad field.
    static void checkCouplings(const CosseratRod& rod, const CosseratCouplings& couplings);
    /// The couplings' round-off in their forces, N: 1e-14 of each spring's stiffness times the
    /// size of the positions it compares (a stiff hold's k (x - target) cancels digits there).
    static double couplingRoundOff(const CosseratCouplings& couplings, const std::vector<Mat6>& holdK,
                                   const std::vector<cga::Motor>& M);
    /// Each hold's 6 x 6 stiffness (its springs in series with the body's compliance): fixed
    /// over a step's iterations.
    static std::vector<Mat6> holdStiffnesses(const CosseratCouplings& couplings);
    /// Adds their wrenches on the nodes (body frames) to W; returns their potential. holdK:
    /// holdStiffnesses(couplings).
    static double couplingWrenches(const CosseratCouplings& couplings, const std::vector<Mat6>& holdK, double dt,
                                   const std::vector<cga::Motor>& M0, const std::vector<cga::Motor>& M, std::vector<Vec6>& W);
    /// Adds their -dW/dd, times each node's move dd/dV, to Newton's matrix.
    static void addCouplingStiffness(const CosseratCouplings& couplings, const std::vector<Mat6>& holdK, double dt,
                                     const std::vector<cga::Motor>& M0, const std::vector<cga::Motor>& M,
                                     const std::vector<Mat6>& move, CosseratChainSystem& A);
    /// Writes their results (forces, impulses, end gaps) at the step's end motors M.
    static void couplingResults(const CosseratRod& rod, CosseratCouplings& couplings, double dt,
                                const std::vector<cga::Motor>& M0, const std::vector<cga::Motor>& M);
};

/// A block-tridiagonal system over a chain of n nodes, 6 x 6 blocks: D_i on the diagonal, U_i
/// between nodes i and i + 1 (row i), L_i between i + 1 and i (row i + 1). Solved by block LU
/// along the chain (the Thomas algorithm, O(n)); a clamped node's row is the identity.
struct CosseratChainSystem {
    std::vector<detail::Mat6> D, U, L;
    void reset(size_t n);
    /// Adds a 12 x 12 block over nodes s and s + 1, its columns times right0 and right1.
    void addPair(size_t s, const CosseratRod::Internals::Mat12& K, const detail::Mat6& right0, const detail::Mat6& right1);
    /// Solves in place (b becomes x); false when a pivot block is singular or non-finite.
    bool solve(std::vector<detail::Vec6>& b) const;
};

/// A CosseratChainSystem's block LU, kept to solve for many right sides: the pivots' inverses
/// D'_i^-1 (D'_i = D_i - L_{i-1} D'_{i-1}^-1 U_{i-1}), D'_i^-1 U_i and L_i.
struct CosseratChainFactor {
    std::vector<detail::Mat6> inverse, upper, lower;
    /// False when a pivot block is singular or non-finite.
    bool factorise(const CosseratChainSystem& A);
    /// Solves in place; false when the solution is non-finite.
    bool solve(std::vector<detail::Vec6>& b) const;
};

/// The implicit step's Newton matrix kept from step to step: its factor, and what it was made
/// for (the step dt, the couplings' nodes and kinds: a step with others makes a new one; holds,
/// gravity and loads set between steps forget it); and the last step's change of each node's
/// twist (the next step's first iterate).
struct CosseratRod::NewtonMatrix {
    CosseratChainFactor factor;
    std::vector<int> key;
    double dt = 0;
    std::vector<detail::Vec6> lastChange;
};

}  // namespace cgarods
