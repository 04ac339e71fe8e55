// Per-vertex stiffness warping (Warping::PerVertex, Mueller et al. 2002): node i's rotation R_i
// is the best fit of its rest offsets to its neighbours onto the deformed ones, and turns its
// row of K: f_i = -R_i sum_j K_ij (R_i^T (x_j - x_i) - (X_j - X_i)).
// Limitation: the forces turn rows only, so they have no exact potential and are not exactly
// momentum-conserving (the tests measure these "ghost" forces).
#include <Eigen/Core>

#include "cgarods/rod/rod.h"
#include "elastic_model.h"
#include "rod_internal.h"

namespace cgarods {
namespace {

using detail::kRotationIterations;
using detail::times;
using detail::timesTransposed;

// fit += d D^T, the cross-covariance of two offsets.
void addOuter(std::array<double, 9>& fit, const cga::Vec3& d, const cga::Vec3& D) {
    fit[0] += d.x * D.x, fit[1] += d.x * D.y, fit[2] += d.x * D.z;
    fit[3] += d.y * D.x, fit[4] += d.y * D.y, fit[5] += d.y * D.z;
    fit[6] += d.z * D.x, fit[7] += d.z * D.y, fit[8] += d.z * D.z;
}

class PerVertexModel final : public ElasticModel {
public:
    PerVertexModel(const RodSettings& settings, const cga::Rotor& placement)
        : m_mesh(settings.mesh()), m_K(settings.stiffnessBlocks()) {
        const size_t n = m_mesh.nodes.size();
        m_u.resize(static_cast<Eigen::Index>(3 * n));
        m_Ku.resize(m_u.size());
        m_rotors.assign(n, placement);  // warm starts: the placement's turn
        m_rotationMatrices.assign(n, cga::toMatrix(placement));
    }

    double forces(const NodeState& s, double beta, std::vector<cga::Vec3>& force, std::vector<cga::Vec3>*,
                  bool extractRotations) override {
        const double energy = bestFitEnergy(s.x, extractRotations);
        const std::vector<int>& start = m_K.rowStart();
        const std::vector<int>& cols = m_K.columns();
        const double* blocks = m_K.values().data();
        for (size_t i = 0; i < s.x.size(); ++i) {
            if (extractRotations) extractRotation(i, s.x);
            const std::array<double, 9>& Rm = m_rotationMatrices[i];
            cga::Vec3 y{0, 0, 0};
            for (int b = start[i]; b < start[i + 1]; ++b) {
                const size_t j = static_cast<size_t>(cols[static_cast<size_t>(b)]);
                cga::Vec3 d = timesTransposed(Rm, s.x[j] - s.x[i]) - (m_mesh.nodes[j] - m_mesh.nodes[i]);
                if (beta > 0) d = d + beta * timesTransposed(Rm, s.v[j]);
                const double* B = blocks + 9 * b;
                y = y + cga::Vec3{B[0] * d.x + B[1] * d.y + B[2] * d.z, B[3] * d.x + B[4] * d.y + B[5] * d.z,
                                  B[6] * d.x + B[7] * d.y + B[8] * d.z};
            }
            force[i] = -1.0 * times(Rm, y);
        }
        return energy;
    }

    void refreshRotations(const NodeState& s) override {
        bestFit(s.x);
        for (size_t i = 0; i < s.x.size(); ++i) extractRotation(i, s.x);
    }

    const BlockMatrix3& pattern() const override { return m_K; }

    // K_R with blocks R_i K_ij R_j^T (symmetric; the forces turn rows only, so this is their
    // Jacobian up to that asymmetry). No exact one: the forces have no potential.
    const double* tangent(const NodeState&, bool) override {
        m_warped.assign(m_K.values().size(), 0.0);
        const std::vector<int>& start = m_K.rowStart();
        const std::vector<int>& cols = m_K.columns();
        for (size_t i = 0; i + 1 < start.size(); ++i)
            for (int b = start[i]; b < start[i + 1]; ++b)
                detail::addTurnedBlock(m_warped.data() + 9 * b, m_rotationMatrices[i], m_K.values().data() + 9 * b,
                                       m_rotationMatrices[static_cast<size_t>(cols[static_cast<size_t>(b)])]);
        return m_warped.data();
    }

    const std::vector<cga::Rotor>& rotations() const override { return m_rotors; }

private:
    // Per-vertex warping has no exact potential. Its energy is reported as the linear model's in
    // the rod's best-fit frame (displacements about the centroids, turned back by the rotation
    // that best maps the rest shape onto the present one): never negative, zero for rigid
    // motions, the linear energy for small rotations.
    double bestFitEnergy(const std::vector<cga::Vec3>& x, bool extractRotation) {
        const size_t n = x.size();
        cga::Vec3 c, C;
        centroids(x, c, C);
        if (extractRotation) bestFit(x);
        const std::array<double, 9> Fm = cga::toMatrix(m_bestFit);
        for (size_t i = 0; i < n; ++i) {
            const cga::Vec3 d = timesTransposed(Fm, x[i] - c) - (m_mesh.nodes[i] - C);
            m_u.segment<3>(static_cast<Eigen::Index>(3 * i)) << d.x, d.y, d.z;
        }
        m_K.multiply(m_u.data(), m_Ku.data());
        return 0.5 * m_u.dot(m_Ku);
    }

    // The centroids of the present (c) and rest (C) nodes.
    void centroids(const std::vector<cga::Vec3>& x, cga::Vec3& c, cga::Vec3& C) const {
        const size_t n = x.size();
        c = C = cga::Vec3{0, 0, 0};
        for (size_t i = 0; i < n; ++i) {
            c = c + x[i];
            C = C + m_mesh.nodes[i];
        }
        c = (1.0 / static_cast<double>(n)) * c;
        C = (1.0 / static_cast<double>(n)) * C;
    }

    // The rod's best-fit rotation of its rest shape onto x (warm-started from the last).
    void bestFit(const std::vector<cga::Vec3>& x) {
        cga::Vec3 c, C;
        centroids(x, c, C);
        std::array<double, 9> fit{};
        for (size_t i = 0; i < x.size(); ++i) addOuter(fit, x[i] - c, m_mesh.nodes[i] - C);
        m_bestFit = cga::polarRotor(fit, m_bestFit, kRotationIterations);
    }

    // Node i's rotation: the best fit of its rest offsets to its neighbours onto the present
    // ones (warm-started from the last), and its matrix.
    void extractRotation(size_t i, const std::vector<cga::Vec3>& x) {
        const std::vector<int>& start = m_K.rowStart();
        const std::vector<int>& cols = m_K.columns();
        std::array<double, 9> A{};
        for (int b = start[i]; b < start[i + 1]; ++b) {
            const size_t j = static_cast<size_t>(cols[static_cast<size_t>(b)]);
            addOuter(A, x[j] - x[i], m_mesh.nodes[j] - m_mesh.nodes[i]);
        }
        m_rotors[i] = cga::polarRotor(A, m_rotors[i], kRotationIterations);
        m_rotationMatrices[i] = cga::toMatrix(m_rotors[i]);
    }

    const TetMesh& m_mesh;
    const BlockMatrix3& m_K;
    std::vector<cga::Rotor> m_rotors;  // per node; warm starts of the next extraction
    std::vector<std::array<double, 9>> m_rotationMatrices;
    cga::Rotor m_bestFit;  // the rod's best-fit rotation, for its energy
    Eigen::VectorXd m_u, m_Ku;
    std::vector<double> m_warped;  // K_R in K's block structure
};

}  // namespace

std::unique_ptr<ElasticModel> makePerVertexModel(const RodSettings& settings, const cga::Rotor& placement) {
    return std::make_unique<PerVertexModel>(settings, placement);
}

}  // namespace cgarods
