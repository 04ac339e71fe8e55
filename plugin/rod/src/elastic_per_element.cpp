// Corotational elements (Warping::PerElement): f_e = -R_e Ke (R_e^T (x - x_0) - (X - X_0)),
// offsets from the element's first node, R_e the rotation of the deformation gradient
// F = sum_a x_a (dN_a/dX)^T at the centroid. The forces of an element sum to zero (Ke's rows do).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "cgarods/rod/rod.h"
#include "corotational_tangent.h"
#include "elastic_model.h"
#include "rod_internal.h"

namespace cgarods {
namespace {

using detail::kRotationIterations;
using detail::times;
using detail::timesTransposed;

Eigen::Matrix3d toEigen(const std::array<double, 9>& m) {
    Eigen::Matrix3d M;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) M(r, c) = m[static_cast<size_t>(3 * r + c)];
    return M;
}

class PerElementModel final : public ElasticModel {
public:
    PerElementModel(const RodSettings& settings, const cga::Rotor& placement)
        : m_settings(settings), m_mesh(settings.mesh()) {
        const Material& mat = settings.material();
        const double nu = mat.poissonRatio(), E = mat.youngsModulus();
        m_lambda = E * nu / ((1 + nu) * (1 - 2 * nu));
        m_mu = E / (2 * (1 + nu));
        const size_t ne = static_cast<size_t>(m_mesh.elementCount());
        m_rotors.assign(ne, placement);  // warm starts: the placement's turn
        m_rotationMatrices.assign(ne, cga::toMatrix(placement));
    }

    double forces(const NodeState& s, double beta, std::vector<cga::Vec3>& force, std::vector<cga::Vec3>*,
                  bool extractRotations) override {
        std::fill(force.begin(), force.end(), cga::Vec3{});
        const bool linear = m_mesh.order == ElementOrder::Linear;
        double energy = 0;
        for (int e = 0; e < m_mesh.elementCount(); ++e) {
            const std::array<double, 9> F = deformationGradient(e, s.x);
            if (extractRotations) extractRotation(e, F);
            if (linear)
                energy += constantStrainForces(e, F, s.v, beta, force);
            else
                energy += 0.5 * quadraticForces(e, F, s, beta, force);
        }
        return energy;
    }

    void refreshRotations(const NodeState& s) override {
        for (int e = 0; e < m_mesh.elementCount(); ++e) extractRotation(e, deformationGradient(e, s.x));
    }

    const BlockMatrix3& pattern() const override { return m_settings.stiffnessBlocks(); }

    // K_R = sum_e R_e Ke R_e^T in K's block structure, or (exact) sum_e R_e L_e R_e^T with L_e
    // the element's whole derivative (corotational_tangent.h).
    const double* tangent(const NodeState& s, bool exact) override {
        m_warped.assign(pattern().values().size(), 0.0);
        const int k = m_mesh.nodesPerElement(), k3 = 3 * k;
        cga::Vec3 xe[10], Xe[10];
        for (int e = 0; e < m_mesh.elementCount(); ++e) {
            const double* Ke = m_settings.elementStiffness().data() + static_cast<size_t>(e) * static_cast<size_t>(k3 * k3);
            const int* blocks = m_settings.elementBlocks().data() + static_cast<size_t>(e) * static_cast<size_t>(k * k);
            const std::array<double, 9>& Rm = m_rotationMatrices[static_cast<size_t>(e)];
            if (exact) {
                const TetNodes& el = m_mesh.elements[static_cast<size_t>(e)];
                for (int a = 0; a < k; ++a) {
                    xe[a] = s.x[static_cast<size_t>(el[static_cast<size_t>(a)])];
                    Xe[a] = m_mesh.nodes[static_cast<size_t>(el[static_cast<size_t>(a)])];
                }
                const std::array<double, 9> F = deformationGradient(e, s.x);
                detail::corotationalTangent({k, Ke, gradients(e), &Rm, &F, xe, Xe}, m_exact);
                Ke = m_exact;
            }
            for (int a = 0; a < k; ++a)
                for (int b = 0; b < k; ++b) {
                    double B[9];
                    for (int r = 0; r < 3; ++r)
                        for (int c = 0; c < 3; ++c) B[3 * r + c] = Ke[(3 * a + r) * k3 + 3 * b + c];
                    detail::addTurnedBlock(m_warped.data() + 9 * blocks[a * k + b], Rm, B, Rm);
                }
        }
        return m_warped.data();
    }

    const std::vector<cga::Rotor>& rotations() const override { return m_rotors; }

private:
    // R_e, the rotation of F (warm-started from the last), and its matrix.
    void extractRotation(int e, const std::array<double, 9>& F) {
        cga::Rotor& R = m_rotors[static_cast<size_t>(e)];
        R = cga::polarRotor(F, R, kRotationIterations);
        m_rotationMatrices[static_cast<size_t>(e)] = cga::toMatrix(R);
    }

    // The element's rest shape gradients dN_a/dX at the centroid, k rows of 3.
    const double* gradients(int e) const {
        return m_settings.elementGradients().data() + static_cast<size_t>(e) * static_cast<size_t>(3 * m_mesh.nodesPerElement());
    }

    // F = sum_a x_a (dN_a/dX)^T at the centroid, row-major.
    std::array<double, 9> deformationGradient(int e, const std::vector<cga::Vec3>& x) const {
        const TetNodes& el = m_mesh.elements[static_cast<size_t>(e)];
        const double* G = gradients(e);
        std::array<double, 9> F{};
        for (int a = 0; a < m_mesh.nodesPerElement(); ++a) {
            const cga::Vec3& xa = x[static_cast<size_t>(el[static_cast<size_t>(a)])];
            for (int j = 0; j < 3; ++j) {
                F[static_cast<size_t>(j)] += xa.x * G[3 * a + j];
                F[static_cast<size_t>(3 + j)] += xa.y * G[3 * a + j];
                F[static_cast<size_t>(6 + j)] += xa.z * G[3 * a + j];
            }
        }
        return F;
    }

    // Linear elements, constant strain: Ke u is V B^T D B u, and B u in the element's frame is
    // the strain sym(R^T F) - I. So f_a = -V R sigma g_a, sigma = lambda tr(eps) I + 2 mu eps, at
    // a fraction of Ke's cost and memory. Stiffness damping from the strain rate alike. Returns
    // the element's energy.
    double constantStrainForces(int e, const std::array<double, 9>& F, const std::vector<cga::Vec3>& v, double beta,
                                std::vector<cga::Vec3>& force) const {
        const TetNodes& el = m_mesh.elements[static_cast<size_t>(e)];
        const double* G = gradients(e);
        const Eigen::Matrix3d Fe = toEigen(F), Re = toEigen(m_rotationMatrices[static_cast<size_t>(e)]);
        const Eigen::Matrix3d S = Re.transpose() * Fe;
        const Eigen::Matrix3d eps = 0.5 * (S + S.transpose()) - Eigen::Matrix3d::Identity();
        Eigen::Matrix3d sigma = (m_lambda * eps.trace()) * Eigen::Matrix3d::Identity() + (2 * m_mu) * eps;
        const double V = m_settings.elementVolumes()[static_cast<size_t>(e)];
        const double energy = 0.5 * V * (sigma.array() * eps.array()).sum();
        if (beta > 0) {
            Eigen::Matrix3d Fdot = Eigen::Matrix3d::Zero();
            for (int a = 0; a < 4; ++a) {
                const cga::Vec3& va = v[static_cast<size_t>(el[static_cast<size_t>(a)])];
                Fdot += Eigen::Vector3d(va.x, va.y, va.z) * Eigen::RowVector3d(G[3 * a], G[3 * a + 1], G[3 * a + 2]);
            }
            const Eigen::Matrix3d Sd = Re.transpose() * Fdot;
            const Eigen::Matrix3d rate = 0.5 * (Sd + Sd.transpose());
            sigma += beta * ((m_lambda * rate.trace()) * Eigen::Matrix3d::Identity() + (2 * m_mu) * rate);
        }
        const Eigen::Matrix3d P = V * (Re * sigma);  // f_a = -P g_a
        for (int a = 0; a < 4; ++a) {
            const Eigen::Vector3d fa = P * Eigen::Vector3d(G[3 * a], G[3 * a + 1], G[3 * a + 2]);
            cga::Vec3& f = force[static_cast<size_t>(el[static_cast<size_t>(a)])];
            f = f - cga::Vec3{fa.x(), fa.y(), fa.z()};
        }
        return energy;
    }

    // Quadratic elements: Ke times the element's displacements in its rotated frame, plus the
    // rotation's share of the gradient (rotationShare). Returns u^T Ke u, twice the energy.
    double quadraticForces(int e, const std::array<double, 9>& F, const NodeState& s, double beta,
                           std::vector<cga::Vec3>& force) {
        const TetNodes& el = m_mesh.elements[static_cast<size_t>(e)];
        const int k = m_mesh.nodesPerElement(), k3 = 3 * k;
        const std::array<double, 9>& Rm = m_rotationMatrices[static_cast<size_t>(e)];
        const cga::Vec3 x0 = s.x[static_cast<size_t>(el[0])], X0 = m_mesh.nodes[static_cast<size_t>(el[0])];
        for (int a = 0; a < k; ++a) {
            const size_t na = static_cast<size_t>(el[static_cast<size_t>(a)]);
            const cga::Vec3 t = timesTransposed(Rm, s.x[na] - x0);
            const cga::Vec3 d = t - (m_mesh.nodes[na] - X0);
            m_turned[3 * a] = t.x;
            m_turned[3 * a + 1] = t.y;
            m_turned[3 * a + 2] = t.z;
            m_du[3 * a] = d.x;
            m_du[3 * a + 1] = d.y;
            m_du[3 * a + 2] = d.z;
            const cga::Vec3 dv = beta > 0 ? timesTransposed(Rm, s.v[na]) : cga::Vec3{};
            m_dw[3 * a] = d.x + beta * dv.x;
            m_dw[3 * a + 1] = d.y + beta * dv.y;
            m_dw[3 * a + 2] = d.z + beta * dv.z;
        }
        // Ke u and Ke w by Eigen's vectorised products with the 30 x 30 Ke (k = 10: quadratic,
        // row-major); without stiffness damping w = u, one product.
        const double* Ke = m_settings.elementStiffness().data() + static_cast<size_t>(e) * static_cast<size_t>(k3 * k3);
        const Eigen::Map<const Eigen::Matrix<double, 30, 30, Eigen::RowMajor>> KeMap(Ke);
        Eigen::Map<Eigen::Matrix<double, 30, 1>> yu(m_yu), y(m_y);
        const Eigen::Map<const Eigen::Matrix<double, 30, 1>> du(m_du), dw(m_dw);
        yu.noalias() = KeMap * du;
        if (beta > 0)
            y.noalias() = KeMap * dw;
        else
            y = yu;
        const double eu = du.dot(yu);
        const cga::Vec3 q = rotationShare(F, Rm, k);
        const double* G = gradients(e);
        for (int a = 0; a < k; ++a) {
            cga::Vec3& f = force[static_cast<size_t>(el[static_cast<size_t>(a)])];
            const cga::Vec3 turn = cga::cross(q, {G[3 * a], G[3 * a + 1], G[3 * a + 2]});
            f = f - times(Rm, cga::Vec3{m_y[3 * a], m_y[3 * a + 1], m_y[3 * a + 2]} + turn);
        }
        return eu;
    }

    // The rotation's share of the gradient. R is the polar rotation of the centroid's F, which
    // the quadratic field's strains elsewhere do not make stationary, so the energy
    // 1/2 u^T Ke u changes with R too: with tau = sum_a (Ke u)_a x t_a (t_a = R^T (x_a - x_0))
    // and H = tr(S) I - S (S = R^T F), the polar decomposition's derivative gives
    // f_b += -R (H^-1 tau) x g_b; this returns q = H^-1 tau. Without it the forces are not a
    // gradient: an undamped rod turned far gains energy, and angular momentum is not kept
    // (linear elements need no such term: their constant strain makes it vanish).
    cga::Vec3 rotationShare(const std::array<double, 9>& F, const std::array<double, 9>& Rm, int k) const {
        cga::Vec3 tau{0, 0, 0};
        for (int a = 0; a < k; ++a)
            tau = tau + cga::cross({m_yu[3 * a], m_yu[3 * a + 1], m_yu[3 * a + 2]},
                                   {m_turned[3 * a], m_turned[3 * a + 1], m_turned[3 * a + 2]});
        const Eigen::Matrix3d Fe = toEigen(F), Re = toEigen(Rm);
        Eigen::Matrix3d S = Re.transpose() * Fe;
        S = 0.5 * (S + S.transpose()).eval();
        const Eigen::Matrix3d H = S.trace() * Eigen::Matrix3d::Identity() - S;
        if (!(H.determinant() > 1e-12 * std::pow(std::abs(S.trace()), 3))) return {0, 0, 0};  // a collapsed element
        const Eigen::Vector3d sol = H.ldlt().solve(Eigen::Vector3d(tau.x, tau.y, tau.z));
        return {sol.x(), sol.y(), sol.z()};
    }

    const RodSettings& m_settings;
    const TetMesh& m_mesh;
    double m_lambda = 0, m_mu = 0;  // Lame's parameters, Pa
    std::vector<cga::Rotor> m_rotors;  // per element; warm starts of the next extraction
    std::vector<std::array<double, 9>> m_rotationMatrices;
    // One quadratic element's displacements (u), displacements plus beta times velocities (w),
    // turned offsets (t) and Ke times w and u: 3k <= 30 each.
    double m_du[30], m_dw[30], m_turned[30], m_y[30], m_yu[30];
    std::vector<double> m_warped;  // K_R in K's block structure
    double m_exact[900];           // one element's exact tangent L_e (3k)^2
};

}  // namespace

std::unique_ptr<ElasticModel> makePerElementModel(const RodSettings& settings, const cga::Rotor& placement) {
    return std::make_unique<PerElementModel>(settings, placement);
}

}  // namespace cgarods
