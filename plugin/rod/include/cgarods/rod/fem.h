// Real-time linear FEM (paper, section 4): Cauchy strain, element stiffness matrices and the
// global stiffness K, assembled once, so that the elastic forces are f = -K (x - x0); and the
// lumped masses.
//
// Degrees of freedom are node-major: (x, y, z) of node 0, then node 1, ... Strains and stresses
// are in Voigt order (xx, yy, zz, xy, yz, zx) with engineering shear strains (gamma = 2 eps).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "cgarods/rod/material.h"
#include "cgarods/rod/mesh.h"

namespace cgarods {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
/// The global stiffness: row-major, so that K u streams through memory once.
using StiffnessMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

/// A symmetric matrix of 3 x 3 blocks, one block row per node (block sparse row storage): the
/// form of K that the step loop multiplies. One column index per block instead of per entry
/// streams a quarter less memory than K's CSR form, and each block row sums into three
/// independent accumulators.
class BlockMatrix3 {
public:
    BlockMatrix3() = default;
    /// The blocks of a 3n x 3n matrix (entries outside a block's 3 x 3 pattern become zeros).
    explicit BlockMatrix3(const StiffnessMatrix& K);

    /// Number of block rows (nodes).
    int blockRows() const { return static_cast<int>(m_rowStart.size()) - 1; }
    /// Number of stored 3 x 3 blocks.
    long blockCount() const { return static_cast<long>(m_columns.size()); }
    /// Index of the block (row i, column j), or -1.
    int blockIndex(int i, int j) const;
    /// Bytes one product streams from the matrix itself.
    size_t bytes() const;
    /// y = A x for x, y of 3 n doubles (node-major xyz); `values` (9 a block) replaces the
    /// stored ones when given (a matrix of the same pattern, e.g. a warped K).
    void multiply(const double* x, double* y, const double* values = nullptr) const;
    /// y1 = A x1 and y2 = A x2 in one pass over A.
    void multiply2(const double* x1, const double* x2, double* y1, double* y2) const;

    const std::vector<int>& rowStart() const { return m_rowStart; }
    const std::vector<int>& columns() const { return m_columns; }
    /// 9 doubles per block, row-major.
    const std::vector<double>& values() const { return m_values; }

private:
    std::vector<int> m_rowStart;
    std::vector<int> m_columns;
    std::vector<double> m_values;
};

/// Isotropic elasticity matrix D: stress = D strain.
Matrix6d elasticityMatrix(const Material& material);

/// Strain-displacement matrix B (6 x 3k) of element e at the barycentric point (L1, L2, L3)
/// (L0 = 1 - L1 - L2 - L3); detJ receives det(dx/dxi) (6 times the volume for a linear tet).
Eigen::MatrixXd strainDisplacement(const TetMesh& mesh, int e, double L1, double L2, double L3, double* detJ);

/// Element stiffness Ke = integral of B^T D B (3k x 3k): one point for linear elements, the
/// 4-point Gauss rule for quadratic ones (exact for straight-sided elements).
Eigen::MatrixXd elementStiffness(const TetMesh& mesh, int e, const Matrix6d& D);

/// Strain of element e at its centroid for the nodal displacements u (3 n).
Vector6d elementStrain(const TetMesh& mesh, int e, const Eigen::VectorXd& u);

/// The global stiffness K (3n x 3n), assembled once.
StiffnessMatrix assembleStiffness(const TetMesh& mesh, const Material& material);

/// Lumped node masses in kg, all > 0: rho V / 4 per corner for linear elements; HRZ lumping
/// (the consistent mass diagonal, scaled to the element's mass) for quadratic ones, where row
/// sums would give the corners negative masses.
std::vector<double> lumpedMasses(const TetMesh& mesh, double density);

/// Volume of element e in m^3 (isoparametric for quadratic elements).
double elementVolume(const TetMesh& mesh, int e);

}  // namespace cgarods
