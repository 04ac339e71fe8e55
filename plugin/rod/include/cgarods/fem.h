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

#include "cgarods/material.h"
#include "cgarods/mesh.h"

namespace cgarods {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
/// The global stiffness: row-major, so that K u streams through memory once.
using StiffnessMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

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
