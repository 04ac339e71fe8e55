// Linear and quadratic tetrahedra: shape functions, B matrices, stiffness, HRZ-lumped masses.
#include "cgarods/rod/fem.h"

#include <Eigen/LU>
#include <cmath>

namespace cgarods {

namespace {

// Edges of the midside nodes 4..9 (mesh.h's order).
constexpr int kEdge[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};

// Derivatives of the shape functions with respect to the barycentric coordinates L1, L2, L3
// (L0 = 1 - L1 - L2 - L3), one row per node.
Eigen::MatrixXd shapeDerivatives(int nodesPerElement, const double L[4]) {
    Eigen::MatrixXd dN(nodesPerElement, 3);
    // dN/dLk for the four barycentric coordinates, then chain rule through L0.
    Eigen::Matrix<double, 10, 4> dL = Eigen::Matrix<double, 10, 4>::Zero();
    if (nodesPerElement == 4) {
        for (int i = 0; i < 4; ++i) dL(i, i) = 1.0;
    } else {
        for (int i = 0; i < 4; ++i) dL(i, i) = 4.0 * L[i] - 1.0;  // N = L (2L - 1)
        for (int m = 0; m < 6; ++m) {                              // N = 4 La Lb
            const int a = kEdge[m][0], b = kEdge[m][1];
            dL(4 + m, a) = 4.0 * L[b];
            dL(4 + m, b) = 4.0 * L[a];
        }
    }
    for (int i = 0; i < nodesPerElement; ++i)
        for (int j = 0; j < 3; ++j) dN(i, j) = dL(i, j + 1) - dL(i, 0);
    return dN;
}

// Shape function values at barycentric L.
Eigen::VectorXd shapeValues(int nodesPerElement, const double L[4]) {
    Eigen::VectorXd N(nodesPerElement);
    if (nodesPerElement == 4) {
        for (int i = 0; i < 4; ++i) N[i] = L[i];
    } else {
        for (int i = 0; i < 4; ++i) N[i] = L[i] * (2.0 * L[i] - 1.0);
        for (int m = 0; m < 6; ++m) N[4 + m] = 4.0 * L[kEdge[m][0]] * L[kEdge[m][1]];
    }
    return N;
}

struct QuadraturePoint {
    double L[4];
    double weight;  // sums to 1/6, the volume of the reference tetrahedron
};

// 4-point Gauss rule, degree 2: exact for the stiffness of straight quadratic elements.
const std::vector<QuadraturePoint>& gauss4() {
    static const std::vector<QuadraturePoint> q = [] {
        const double a = 0.5854101966249685, b = 0.1381966011250105;
        std::vector<QuadraturePoint> pts;
        for (int i = 0; i < 4; ++i) {
            QuadraturePoint p{{b, b, b, b}, 1.0 / 24.0};
            p.L[i] = a;
            pts.push_back(p);
        }
        return pts;
    }();
    return q;
}

// Keast's 11-point rule, degree 4: exact for the consistent mass of straight quadratic elements.
const std::vector<QuadraturePoint>& keast11() {
    static const std::vector<QuadraturePoint> q = [] {
        std::vector<QuadraturePoint> pts;
        pts.push_back({{0.25, 0.25, 0.25, 0.25}, -0.01315555555555556});
        const double a = 0.7857142857142857, b = 0.0714285714285714;
        for (int i = 0; i < 4; ++i) {
            QuadraturePoint p{{b, b, b, b}, 0.007622222222222222};
            p.L[i] = a;
            pts.push_back(p);
        }
        const double c = 0.3994035761667992, d = 0.1005964238332008;
        for (const auto& e : kEdge) {
            QuadraturePoint p{{d, d, d, d}, 0.02488888888888889};
            p.L[e[0]] = c;
            p.L[e[1]] = c;
            pts.push_back(p);
        }
        return pts;
    }();
    return q;
}

// Jacobian dx/dxi at a point, and the shape gradients dN/dx (rows: nodes).
Eigen::MatrixXd shapeGradients(const TetMesh& mesh, int e, const double L[4], double* detJ) {
    const int k = mesh.nodesPerElement();
    const Eigen::MatrixXd dN = shapeDerivatives(k, L);
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();  // J(i, j) = d x_i / d xi_j
    const TetNodes& el = mesh.elements[static_cast<size_t>(e)];
    for (int a = 0; a < k; ++a) {
        const cga::Vec3& x = mesh.nodes[static_cast<size_t>(el[static_cast<size_t>(a)])];
        J.col(0) += dN(a, 0) * Eigen::Vector3d(x.x, x.y, x.z);
        J.col(1) += dN(a, 1) * Eigen::Vector3d(x.x, x.y, x.z);
        J.col(2) += dN(a, 2) * Eigen::Vector3d(x.x, x.y, x.z);
    }
    // The sum over a of dN_a x_a^T is J^T; dN/dx = dN/dxi J^-1.
    *detJ = J.determinant();
    return dN * J.inverse();
}

}  // namespace

Matrix6d elasticityMatrix(const Material& material) {
    const double E = material.youngsModulus(), nu = material.poissonRatio();
    const double lambda = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    const double mu = E / (2.0 * (1.0 + nu));
    Matrix6d D = Matrix6d::Zero();
    D.topLeftCorner<3, 3>().setConstant(lambda);
    D.topLeftCorner<3, 3>().diagonal().array() += 2.0 * mu;
    D.bottomRightCorner<3, 3>().diagonal().setConstant(mu);
    return D;
}

Eigen::MatrixXd strainDisplacement(const TetMesh& mesh, int e, double L1, double L2, double L3, double* detJ) {
    const double L[4] = {1.0 - L1 - L2 - L3, L1, L2, L3};
    const Eigen::MatrixXd G = shapeGradients(mesh, e, L, detJ);
    const int k = mesh.nodesPerElement();
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(6, 3 * k);
    for (int a = 0; a < k; ++a) {
        const double gx = G(a, 0), gy = G(a, 1), gz = G(a, 2);
        B(0, 3 * a) = gx;
        B(1, 3 * a + 1) = gy;
        B(2, 3 * a + 2) = gz;
        B(3, 3 * a) = gy;  // gamma_xy
        B(3, 3 * a + 1) = gx;
        B(4, 3 * a + 1) = gz;  // gamma_yz
        B(4, 3 * a + 2) = gy;
        B(5, 3 * a) = gz;  // gamma_zx
        B(5, 3 * a + 2) = gx;
    }
    return B;
}

Eigen::MatrixXd elementStiffness(const TetMesh& mesh, int e, const Matrix6d& D) {
    const int k = mesh.nodesPerElement();
    Eigen::MatrixXd Ke = Eigen::MatrixXd::Zero(3 * k, 3 * k);
    if (mesh.order == ElementOrder::Linear) {
        double detJ;
        const Eigen::MatrixXd B = strainDisplacement(mesh, e, 0.25, 0.25, 0.25, &detJ);
        Ke.noalias() = (detJ / 6.0) * B.transpose() * D * B;
        return Ke;
    }
    for (const QuadraturePoint& q : gauss4()) {
        double detJ;
        const Eigen::MatrixXd B = strainDisplacement(mesh, e, q.L[1], q.L[2], q.L[3], &detJ);
        Ke.noalias() += (q.weight * detJ) * B.transpose() * D * B;
    }
    return Ke;
}

Vector6d elementStrain(const TetMesh& mesh, int e, const Eigen::VectorXd& u) {
    const int k = mesh.nodesPerElement();
    double detJ;
    const Eigen::MatrixXd B = strainDisplacement(mesh, e, 0.25, 0.25, 0.25, &detJ);
    Eigen::VectorXd ue(3 * k);
    const TetNodes& el = mesh.elements[static_cast<size_t>(e)];
    for (int a = 0; a < k; ++a) ue.segment<3>(3 * a) = u.segment<3>(3 * el[static_cast<size_t>(a)]);
    return B * ue;
}

StiffnessMatrix assembleStiffness(const TetMesh& mesh, const Material& material) {
    const Matrix6d D = elasticityMatrix(material);
    const int k = mesh.nodesPerElement();
    std::vector<Eigen::Triplet<double, int>> triplets;
    triplets.reserve(static_cast<size_t>(mesh.elementCount()) * static_cast<size_t>(9 * k * k));
    for (int e = 0; e < mesh.elementCount(); ++e) {
        const Eigen::MatrixXd Ke = elementStiffness(mesh, e, D);
        const TetNodes& el = mesh.elements[static_cast<size_t>(e)];
        for (int a = 0; a < k; ++a)
            for (int b = 0; b < k; ++b)
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j)
                        triplets.emplace_back(3 * el[static_cast<size_t>(a)] + i, 3 * el[static_cast<size_t>(b)] + j,
                                              Ke(3 * a + i, 3 * b + j));
    }
    StiffnessMatrix K(3 * mesh.nodeCount(), 3 * mesh.nodeCount());
    K.setFromTriplets(triplets.begin(), triplets.end());
    K.makeCompressed();
    return K;
}

double elementVolume(const TetMesh& mesh, int e) {
    if (mesh.order == ElementOrder::Linear) return cornerVolume(mesh, e);
    double v = 0;
    for (const QuadraturePoint& q : keast11()) {
        double detJ;
        shapeGradients(mesh, e, q.L, &detJ);
        v += q.weight * detJ;
    }
    return v;
}

std::vector<double> lumpedMasses(const TetMesh& mesh, double density) {
    std::vector<double> m(static_cast<size_t>(mesh.nodeCount()), 0.0);
    const int k = mesh.nodesPerElement();
    for (int e = 0; e < mesh.elementCount(); ++e) {
        const TetNodes& el = mesh.elements[static_cast<size_t>(e)];
        if (mesh.order == ElementOrder::Linear) {
            const double share = density * cornerVolume(mesh, e) / 4.0;
            for (int a = 0; a < 4; ++a) m[static_cast<size_t>(el[static_cast<size_t>(a)])] += share;
            continue;
        }
        // HRZ: diagonal of the consistent mass, integral of rho N_a^2, scaled to the element mass.
        Eigen::VectorXd diag = Eigen::VectorXd::Zero(k);
        double volume = 0;
        for (const QuadraturePoint& q : keast11()) {
            double detJ;
            shapeGradients(mesh, e, q.L, &detJ);
            const Eigen::VectorXd N = shapeValues(k, q.L);
            diag += (q.weight * detJ) * N.cwiseProduct(N);
            volume += q.weight * detJ;
        }
        diag *= density * volume / diag.sum();
        for (int a = 0; a < k; ++a) m[static_cast<size_t>(el[static_cast<size_t>(a)])] += diag[a];
    }
    return m;
}

BlockMatrix3::BlockMatrix3(const StiffnessMatrix& K) {
    const int n = static_cast<int>(K.rows() / 3);
    m_rowStart.assign(static_cast<size_t>(n) + 1, 0);
    std::vector<int> slot(static_cast<size_t>(n), -1);  // block column -> index in this block row
    for (int bi = 0; bi < n; ++bi) {
        const size_t rowBegin = m_columns.size();
        for (int r = 0; r < 3; ++r)
            for (StiffnessMatrix::InnerIterator it(K, 3 * bi + r); it; ++it) {
                const int bj = static_cast<int>(it.col() / 3);
                if (slot[static_cast<size_t>(bj)] < 0) {
                    slot[static_cast<size_t>(bj)] = static_cast<int>(m_columns.size());
                    m_columns.push_back(bj);
                    m_values.resize(m_values.size() + 9, 0.0);
                }
                m_values[static_cast<size_t>(9 * slot[static_cast<size_t>(bj)] + 3 * r + it.col() % 3)] = it.value();
            }
        for (size_t k = rowBegin; k < m_columns.size(); ++k) slot[static_cast<size_t>(m_columns[k])] = -1;
        m_rowStart[static_cast<size_t>(bi) + 1] = static_cast<int>(m_columns.size());
    }
}

size_t BlockMatrix3::bytes() const {
    return m_values.size() * sizeof(double) + m_columns.size() * sizeof(int) + m_rowStart.size() * sizeof(int);
}

int BlockMatrix3::blockIndex(int i, int j) const {
    for (int k = m_rowStart[static_cast<size_t>(i)]; k < m_rowStart[static_cast<size_t>(i) + 1]; ++k)
        if (m_columns[static_cast<size_t>(k)] == j) return k;
    return -1;
}

namespace {

// y_c = A x_c for N vectors in one pass over A's blocks: three accumulators per vector and row.
template <int N>
void multiplyBlocks(int n, const int* rowStart, const int* columns, const double* v, const double* const* x,
                    double* const* y) {
    for (int i = 0; i < n; ++i) {
        double a[N][3] = {};
        for (int k = rowStart[i]; k < rowStart[i + 1]; ++k) {
            const double* b = v + 9 * k;
            const int j = 3 * columns[k];
            for (int c = 0; c < N; ++c) {
                const double* p = x[c] + j;
                a[c][0] += b[0] * p[0] + b[1] * p[1] + b[2] * p[2];
                a[c][1] += b[3] * p[0] + b[4] * p[1] + b[5] * p[2];
                a[c][2] += b[6] * p[0] + b[7] * p[1] + b[8] * p[2];
            }
        }
        for (int c = 0; c < N; ++c)
            for (int r = 0; r < 3; ++r) y[c][3 * i + r] = a[c][r];
    }
}

}  // namespace

void BlockMatrix3::multiply(const double* x, double* y, const double* values) const {
    const double* xs[1] = {x};
    double* ys[1] = {y};
    multiplyBlocks<1>(blockRows(), m_rowStart.data(), m_columns.data(), values ? values : m_values.data(), xs, ys);
}

void BlockMatrix3::multiply2(const double* x1, const double* x2, double* y1, double* y2) const {
    const double* xs[2] = {x1, x2};
    double* ys[2] = {y1, y2};
    multiplyBlocks<2>(blockRows(), m_rowStart.data(), m_columns.data(), m_values.data(), xs, ys);
}

}  // namespace cgarods
