// The Newton step's node-blocked LDL^T (plugin/rod/src/block_ldlt.h) against Eigen's dense LDL^T
// on matrices made like the rods': 3 x 3 node blocks of element stiffnesses over a mesh-like node
// graph in a scrambled order, plus a mass diagonal; its pieces (L^-1, D^-1, L^-T) against the
// products they stand for in the bodies' Schur complement; and what it refuses.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <algorithm>
#include <numeric>
#include <random>

#include "../../../plugin/rod/src/block_ldlt.h"

namespace cgarods::test {
namespace {

// A symmetric positive definite matrix over `nodes` nodes: random 4-node "elements" along a chain
// of node slices (each a random symmetric positive semi-definite 12 x 12 block), a mass on every
// diagonal, the nodes numbered in a random order. Both triangles stored, as the rods' A is.
Eigen::SparseMatrix<double> meshLike(int nodes, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    std::vector<int> number(static_cast<size_t>(nodes));
    std::iota(number.begin(), number.end(), 0);
    std::shuffle(number.begin(), number.end(), rng);
    Eigen::MatrixXd A = Eigen::MatrixXd::Identity(3 * nodes, 3 * nodes) * 0.1;
    for (int first = 0; first + 3 < nodes; first += 2) {
        const Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(12, 12, [&] { return normal(rng); });
        const Eigen::MatrixXd Ke = B * B.transpose();
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b)
                A.block<3, 3>(3 * number[static_cast<size_t>(first + a)], 3 * number[static_cast<size_t>(first + b)]) +=
                    Ke.block<3, 3>(3 * a, 3 * b);
    }
    return A.sparseView();
}

TEST(BlockLdlt, SolvesAMeshLikeMatrixAsADenseLdltDoes) {
    for (int nodes : {2, 17, 81}) {
        const Eigen::SparseMatrix<double> A = meshLike(nodes, static_cast<unsigned>(nodes));
        detail::BlockLdlt ldlt;
        ASSERT_TRUE(ldlt.analyse(A));
        ASSERT_TRUE(ldlt.factorise(A));
        const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(A.rows(), -1.0, 2.0);
        const Eigen::VectorXd x = ldlt.solve(b);
        const Eigen::VectorXd reference = Eigen::MatrixXd(A).ldlt().solve(b);
        EXPECT_LT((A * x - b).norm() / b.norm(), 1e-12) << nodes << " nodes";
        EXPECT_LT((x - reference).norm() / reference.norm(), 1e-10) << nodes << " nodes";
    }
}

// A second factorisation of other values in the same pattern (the Newton step's every iteration).
TEST(BlockLdlt, RefactorisesNewValuesInTheAnalysedPattern) {
    Eigen::SparseMatrix<double> A = meshLike(30, 3);
    detail::BlockLdlt ldlt;
    ASSERT_TRUE(ldlt.analyse(A));
    ASSERT_TRUE(ldlt.factorise(A));
    for (int k = 0; k < A.nonZeros(); ++k) A.valuePtr()[k] *= 1.0 + 0.5 * std::sin(k);
    Eigen::SparseMatrix<double> sym = 0.5 * (A + Eigen::SparseMatrix<double>(A.transpose()));
    sym += 10.0 * Eigen::MatrixXd::Identity(A.rows(), A.cols()).sparseView();
    // The same pattern, other values: the analysis stands.
    ASSERT_EQ(sym.nonZeros(), A.nonZeros());
    ASSERT_TRUE(ldlt.factorise(sym));
    const Eigen::VectorXd b = Eigen::VectorXd::Ones(A.rows());
    EXPECT_LT((sym * ldlt.solve(b) - b).norm() / b.norm(), 1e-12);
}

// The bodies' Schur complement takes A_rb^T A^-1 A_rb as Y^T D^-1 Y with Y = L^-1 A_rb, and a
// solve's back half as L^-T D^-1 y (implicit_newton_reuse.cpp).
TEST(BlockLdlt, ItsHalvesMakeTheSchurComplement) {
    const Eigen::SparseMatrix<double> A = meshLike(40, 11);
    detail::BlockLdlt ldlt;
    ASSERT_TRUE(ldlt.analyse(A));
    ASSERT_TRUE(ldlt.factorise(A));
    const Eigen::MatrixXd Arb = Eigen::MatrixXd::NullaryExpr(A.rows(), 6, [](Eigen::Index i, Eigen::Index j) {
        return std::cos(0.3 * static_cast<double>(i) + static_cast<double>(j));
    });
    Eigen::MatrixXd Y = Arb;
    ldlt.forwardInPlace(Y);
    Eigen::MatrixXd DY = Y;
    ldlt.diagonalInPlace(DY);
    const Eigen::MatrixXd dense = Eigen::MatrixXd(A).ldlt().solve(Arb);
    EXPECT_LT((Y.transpose() * DY - Arb.transpose() * dense).norm() / (Arb.transpose() * dense).norm(), 1e-10);
    Eigen::VectorXd back = DY.col(2);
    ldlt.backwardInPlace(back);
    EXPECT_LT((back - dense.col(2)).norm() / dense.col(2).norm(), 1e-10);
}

// After a refused factorisation the next one in the same pattern (a step taken again in pieces)
// solves as a fresh factoriser would, fill-in blocks included, though the refusal left work
// blocks behind (5.3 at most here: BlockLdlt::factorise says why they do no harm).
TEST(BlockLdlt, AfterARefusalFactorisesAsFresh) {
    const Eigen::SparseMatrix<double> A = meshLike(40, 5);
    Eigen::SparseMatrix<double> bad = A;
    // A NaN on a diagonal half way along the node order: refused there, with columns below
    // already updated by the nodes before.
    for (Eigen::Index k = 0; k < bad.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator it(bad, k); it; ++it)
            if (it.row() == it.col() && it.row() == 60) it.valueRef() = std::nan("");
    detail::BlockLdlt reused, fresh;
    ASSERT_TRUE(reused.analyse(A));
    ASSERT_TRUE(fresh.analyse(A));
    ASSERT_FALSE(reused.factorise(bad));
    ASSERT_TRUE(reused.factorise(A));
    ASSERT_TRUE(fresh.factorise(A));
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(A.rows(), 1.0, -1.0);
    EXPECT_EQ(reused.solve(b), fresh.solve(b));
}

TEST(BlockLdlt, RefusesWhatItCannotFactorise) {
    detail::BlockLdlt ldlt;
    // Not three DOFs a node.
    EXPECT_FALSE(ldlt.analyse(Eigen::MatrixXd::Identity(4, 4).sparseView()));
    EXPECT_FALSE(ldlt.analyse(Eigen::SparseMatrix<double>(6, 3)));
    // A node with nothing on it: a singular block of D.
    Eigen::MatrixXd singular = Eigen::MatrixXd::Identity(6, 6);
    singular.block<3, 3>(3, 3).setZero();
    singular(3, 3) = 1e-20;  // stored, but the block is still singular
    const Eigen::SparseMatrix<double> S = singular.sparseView(0.0, 0.0);
    ASSERT_TRUE(ldlt.analyse(S));
    EXPECT_FALSE(ldlt.factorise(S));
    // Non-finite entries.
    Eigen::MatrixXd bad = Eigen::MatrixXd::Identity(6, 6);
    bad(1, 1) = std::nan("");
    const Eigen::SparseMatrix<double> B = bad.sparseView(0.0, 0.0);
    ASSERT_TRUE(ldlt.analyse(B));
    EXPECT_FALSE(ldlt.factorise(B));
}

}  // namespace
}  // namespace cgarods::test
