// The Newton step's sparse LDL^T over node blocks (private: not installed). A = L D L^T with L unit
// lower triangular in 3 x 3 blocks and D block diagonal (3 x 3 symmetric blocks), for a symmetric
// A whose free DOFs come three to a node, consecutive, in a fill-reducing node order
// (LinearSystem::freeNodeOrder), as the rods' matrices are: a node's DOFs share their pattern.
// Eigen's SimplicialLDLT factorises such a matrix entry by entry, finding each update's place as it
// goes; here the block pattern of L and the place of every block update are found once (analyse),
// and a factorisation is 3 x 3 products in a fixed order. Measured on matrices dumped from the
// demos (243-459 DOF): a factorisation 2.4-3.5 times faster, a solve 2.3-2.9 times.
#pragma once

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <array>
#include <vector>

namespace cgarods::detail {

class BlockLdlt {
public:
    /// The block pattern of L for A's pattern (both triangles stored, 3 k rows); false when A is
    /// not square or its size not a multiple of 3.
    bool analyse(const Eigen::SparseMatrix<double>& A);
    /// L and D of A (A's pattern that of analyse); false where a block of D is singular or the
    /// factors are not finite.
    bool factorise(const Eigen::SparseMatrix<double>& A);

    /// A^-1 b.
    Eigen::VectorXd solve(const Eigen::VectorXd& b) const;
    /// X <- L^-1 X, column by column.
    void forwardInPlace(Eigen::Ref<Eigen::MatrixXd> X) const;
    /// X <- D^-1 X.
    void diagonalInPlace(Eigen::Ref<Eigen::MatrixXd> X) const;
    /// x <- L^-T x.
    void backwardInPlace(Eigen::Ref<Eigen::VectorXd> x) const;

private:
    using Mat3 = Eigen::Matrix3d;
    int m_blocks = 0;                       // A's size / 3
    std::vector<int> m_columnStart, m_rows;  // L's strictly lower blocks by column, rows ascending
    std::vector<Mat3> m_L, m_D, m_Dinverse;
    // Per block column j, the columns k < j whose L has a block in row j, and where it is in m_L.
    std::vector<int> m_rowStart, m_rowColumn, m_rowBlock;
    // A's blocks on and below the diagonal, by column: their block row and where their nine
    // entries are in A's values (-1: not stored, zero).
    std::vector<int> m_aStart, m_aRow;
    std::vector<std::array<int, 9>> m_aEntries;
    std::vector<Mat3> m_work;  // the column being made, by block row (zero between columns)
};

}  // namespace cgarods::detail
