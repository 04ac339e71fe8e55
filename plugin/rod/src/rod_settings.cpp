// RodSettings: what many rods share, built and validated once (the rest mesh and material, the
// integrator and warping chosen), and what is assembled from them: K, the lumped masses, the
// boundary faces, the highest frequency, and the per-element data of corotational warping.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "cgarods/rod/rod.h"

namespace cgarods {

namespace {

// Largest eigenvalue of M^-1/2 K M^-1/2 by power iteration, stopped when the Rayleigh quotient
// settles (it approaches from below).
double maxEigenvalue(const BlockMatrix3& K, const std::vector<double>& masses) {
    const Eigen::Index n = 3 * static_cast<Eigen::Index>(K.blockRows());
    if (n == 0) return 0;
    Eigen::VectorXd invSqrtM(n);
    for (Eigen::Index i = 0; i < n; ++i) invSqrtM[i] = 1.0 / std::sqrt(masses[static_cast<size_t>(i / 3)]);
    Eigen::VectorXd x(n);
    for (Eigen::Index i = 0; i < n; ++i) x[i] = std::sin(1.0 + 12.9898 * static_cast<double>(i));  // fixed, mode-rich
    x.normalize();
    double lambda = 0;
    Eigen::VectorXd scaled(n), y(n);
    for (int it = 0; it < 500; ++it) {
        scaled = invSqrtM.cwiseProduct(x);
        K.multiply(scaled.data(), y.data());
        y = invSqrtM.cwiseProduct(y);
        const double next = x.dot(y);
        const double norm = y.norm();
        if (!(norm > 0)) return 0;
        x = y / norm;
        if (it > 20 && std::abs(next - lambda) <= 1e-5 * std::abs(next)) return next;
        lambda = next;
    }
    return lambda;
}

}  // namespace

RodSettings::RodSettings(TetMesh mesh, const Material& material, Integrator integrator, Warping warping)
    : m_mesh(std::move(mesh)), m_material(material), m_integrator(integrator), m_warping(warping) {
    validate(m_mesh);
    m_stiffness = assembleStiffness(m_mesh, m_material);
    m_stiffnessBlocks = BlockMatrix3(m_stiffness);
    if (m_warping == Warping::PerElement) {
        // Each element's Ke, its rest shape gradients at the centroid (for F), and where its
        // node pairs sit in K's blocks (for the warped K of implicit and static solves).
        const Matrix6d D = elasticityMatrix(m_material);
        const int k = m_mesh.nodesPerElement();
        const size_t ne = static_cast<size_t>(m_mesh.elementCount());
        m_elementStiffness.resize(ne * static_cast<size_t>(9 * k * k));
        m_elementGradients.resize(ne * static_cast<size_t>(3 * k));
        m_elementBlocks.resize(ne * static_cast<size_t>(k * k));
        m_elementVolumes.resize(ne);
        for (int e = 0; e < m_mesh.elementCount(); ++e) {
            const Eigen::MatrixXd Ke = cgarods::elementStiffness(m_mesh, e, D);
            Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
                m_elementStiffness.data() + static_cast<size_t>(e) * static_cast<size_t>(9 * k * k), 3 * k, 3 * k) = Ke;
            double detJ;
            const Eigen::MatrixXd B = strainDisplacement(m_mesh, e, 0.25, 0.25, 0.25, &detJ);
            m_elementVolumes[static_cast<size_t>(e)] = elementVolume(m_mesh, e);
            const TetNodes& el = m_mesh.elements[static_cast<size_t>(e)];
            for (int a = 0; a < k; ++a) {
                for (int j = 0; j < 3; ++j)
                    m_elementGradients[static_cast<size_t>(e * 3 * k + 3 * a + j)] = B(j, 3 * a + j);
                for (int b = 0; b < k; ++b)
                    m_elementBlocks[static_cast<size_t>(e * k * k + a * k + b)] =
                        m_stiffnessBlocks.blockIndex(el[static_cast<size_t>(a)], el[static_cast<size_t>(b)]);
            }
        }
    }
    m_masses = lumpedMasses(m_mesh, m_material.density());
    for (double m : m_masses) m_totalMass += m;
    m_boundaryFaces = cgarods::boundaryFaces(m_mesh);
    m_omegaMax = std::sqrt(std::max(0.0, maxEigenvalue(m_stiffnessBlocks, m_masses)));
}

RodSettings::~RodSettings() = default;

}  // namespace cgarods
