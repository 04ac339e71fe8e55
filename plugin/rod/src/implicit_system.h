// The linear system of the implicit and static solves (private: not installed), kept out of
// rod.h so that its users do not compile Eigen's solvers: A = a M + b K over the free DOFs (K
// warped or not), with the position in A of every block entry of K (-1: a fixed DOF) and of the
// mass diagonal, its LDL^T and CG solvers, and the implicit step's work vectors.
#pragma once

#include <Eigen/Dense>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <vector>

#include "block_ldlt.h"
#include "cgarods/rod/rod.h"

namespace cgarods {

struct Rod::LinearSystem {
    /// Forgets the pattern and the factorisation (the free nodes or the loads changed).
    void invalidate();
    /// The free nodes (not `fixed`) in a fill-reducing order: approximate minimum degree over
    /// K's block pattern, made once for each fixed set. The free DOFs are numbered in it
    /// (Rod::markConstraintsChanged), so that newtonLdlt factorises A as assembled: with AMD
    /// inside the solver every factorisation permuted a copy of A (7-8% of `rod_on_boxes`).
    const std::vector<int>& freeNodeOrder(const BlockMatrix3& K, const std::vector<char>& fixed);
    std::vector<int> nodeOrder;
    std::vector<char> nodeOrderFixed;  // the fixed set nodeOrder was made for (none yet: empty)
    /// The pattern of A over the free DOFs (the pattern's), and where each entry of its blocks
    /// and each mass diagonal lands in A's values.
    void buildPattern(const Rod& rod, const BlockMatrix3& pattern);
    /// A = massFactor M + stiffnessFactor K over the free DOFs, with `values` in K's block
    /// structure (a warped K), or K's own when null.
    void fill(const Rod& rod, const BlockMatrix3& K, const double* values, double massFactor, double stiffnessFactor);
    /// K z for the fixed nodes' motion over the step, z = dx_k + beta v+_k (zero when none moves).
    void drivenLoad(const Rod& rod, double beta, bool turnFrame, const double* tangent);
    /// rhs = M v_f + dt (f_f - K_fk z) in the solve's frame.
    void rightHandSide(const Rod& rod, double dt, bool turnFrame);

    Eigen::SparseMatrix<double> matrix;
    std::vector<int> index, diagonal;
    bool patternValid = false;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
    double factorisedDt = 0;  // the unwarped implicit A's dt
    bool factorised = false;  // the unwarped implicit A is factorised for factorisedDt
    bool analysed = false;    // ldlt's pattern analysed (the static solver's refactorisations)

    /// The entry (row, col) of A's values and the `count` - 1 below it, consecutive there, or
    /// null when the pattern does not hold them all.
    double* entry(Eigen::Index row, Eigen::Index col, int count = 1);

    // The Newton step's factorisation (its pattern analysed once, as A's pattern changes only
    // with the free nodes: block_ldlt.h) and, for the linear model turned by its placement, K in
    // the world.
    detail::BlockLdlt newtonLdlt;
    /// newtonLdlt of the present A (its pattern analysed the first time); whether it succeeded.
    bool factoriseNewton();
    bool newtonAnalysed = false;
    // The Newton step's last fresh matrix, held across its iterations and steps as the
    // quasi-Newton iteration's initial inverse (implicit_newton_reuse.cpp): newtonLdlt factorises
    // its rod block; its rod-body block, L^-1 A_rb and the bodies' Schur complement, and
    // what it was made for. Any other factorisation of newtonLdlt drops it.
    struct HeldMatrix {
        bool valid = false;
        double dt = 0;
        std::vector<int> bodies;  // the batch's moving bodies, in the step's slot order
        std::vector<int> touch;   // the couplings and contacts' state in it (NewtonStep::touchState)
        Eigen::MatrixXd Arb, Y;           // A_rb, L^-1 A_rb (implicit_newton_reuse.cpp)
        Eigen::LDLT<Eigen::MatrixXd> Sb;  // A_bb - Y^T D^-1 Y
    } held;
    std::vector<double> worldK;
    double stiffestK = -1, restSize = -1;  // the largest |K| entry, the rest shape's size: once

    // The implicit step's work vectors, kept so that the step itself does not allocate (Eigen's
    // solvers may still allocate their own temporaries).
    std::vector<cga::Vec3> x0, v0;    // the state at the step's start
    Eigen::VectorXd z, Kz, rhs, vNext;  // driven DOFs' displacements, K z, right side, v+
};

}  // namespace cgarods
