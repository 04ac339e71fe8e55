// The rod: forces, the three integrators, drives, plane contact, diagnostics and failure.
#include "cgarods/rod.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace cgarods {

namespace {

cga::Rotor inverse(const cga::Rotor& R) { return {R.s, -R.e12, -R.e13, -R.e23}; }

bool isIdentity(const cga::Rotor& R) { return R.s == 1.0 && R.e12 == 0.0 && R.e13 == 0.0 && R.e23 == 0.0; }

// R x ~R; a node's frame is usually not turned, and then this costs a compare.
cga::Vec3 turn(const cga::Rotor& R, const cga::Vec3& x) { return isIdentity(R) ? x : cga::apply(R, x); }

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

void requireNode(const Rod& rod, int node, const char* fn) {
    if (node < 0 || node >= rod.nodeCount()) {
        std::ostringstream msg;
        msg << "Rod::" << fn << ": node " << node << " out of range [0, " << rod.nodeCount() - 1 << "]";
        throw std::invalid_argument(msg.str());
    }
}

}  // namespace

// --- RodSettings -----------------------------------------------------------------------------

RodSettings::RodSettings(TetMesh mesh, const Material& material, Integrator integrator)
    : m_mesh(std::move(mesh)), m_material(material), m_integrator(integrator) {
    validate(m_mesh);
    m_stiffness = assembleStiffness(m_mesh, m_material);
    m_stiffnessBlocks = BlockMatrix3(m_stiffness);
    m_masses = lumpedMasses(m_mesh, m_material.density());
    for (double m : m_masses) m_totalMass += m;
    m_boundaryFaces = cgarods::boundaryFaces(m_mesh);
    m_omegaMax = std::sqrt(std::max(0.0, maxEigenvalue(m_stiffnessBlocks, m_masses)));
}

// --- Rod: set-up -----------------------------------------------------------------------------

Rod::Rod(std::shared_ptr<const RodSettings> settings, const cga::Motor& placement) : m_settings(std::move(settings)) {
    if (!m_settings) throw std::invalid_argument("Rod: settings are null");
    const cga::Motor P = cga::normalised(placement);
    m_placementRotor = cga::rotorPart(P);
    m_placementTurns = !isIdentity(m_placementRotor);
    const TetMesh& mesh = m_settings->mesh();
    const size_t n = mesh.nodes.size();
    m_screws.resize(n);
    m_restPositions.resize(n);
    for (size_t i = 0; i < n; ++i) {
        m_screws[i] = P * cga::toMotor(cga::translator(mesh.nodes[i]));
        m_restPositions[i] = cga::location(m_screws[i]);
    }
    m_twists.assign(n, cga::Twist{});
    m_accelerations.assign(n, cga::Twist{});
    m_positions = m_restPositions;
    m_velocities.assign(n, cga::Vec3{});
    m_fixed.assign(n, 0);
    m_externalForces.assign(n, cga::Vec3{});
    m_externalTorques.assign(n, cga::Vec3{});
    m_forces.assign(n, cga::Vec3{});
    m_u.resize(static_cast<Eigen::Index>(3 * n));
    m_Ku.resize(static_cast<Eigen::Index>(3 * n));
    markConstraintsChanged();
}

cga::Vec3 Rod::velocity(int node) const {
    requireNode(*this, node, "velocity");
    return m_velocities[static_cast<size_t>(node)];
}

void Rod::setVelocity(const cga::Vec3& v) {
    if (!cga::isFinite(v)) throw std::invalid_argument("Rod::setVelocity: velocity is not finite");
    for (int i : m_freeNodes) {
        const cga::Rotor R = cga::rotorPart(m_screws[static_cast<size_t>(i)]);
        m_twists[static_cast<size_t>(i)] = cga::twist({0, 0, 0}, cga::apply(inverse(R), v));
    }
    refreshPositions();
    markConstraintsChanged();
}

void Rod::applyMotor(const cga::Motor& M, const std::vector<int>& nodes) {
    if (!cga::isFinite(M)) throw std::invalid_argument("Rod::applyMotor: motor is not finite");
    const cga::Motor U = cga::normalised(M);
    if (nodes.empty()) {
        for (cga::Motor& S : m_screws) S = U * S;
    } else {
        for (int i : nodes) requireNode(*this, i, "applyMotor");
        for (int i : nodes) m_screws[static_cast<size_t>(i)] = U * m_screws[static_cast<size_t>(i)];
    }
    refreshPositions();
    markConstraintsChanged();
}

void Rod::setGravity(const cga::Vec3& g) {
    if (!cga::isFinite(g)) throw std::invalid_argument("Rod::setGravity: gravity is not finite");
    m_gravity = g;
    markConstraintsChanged();
}

void Rod::pin(const std::vector<int>& nodes) {
    for (int i : nodes) requireNode(*this, i, "pin");
    for (int i : nodes) {
        m_fixed[static_cast<size_t>(i)] = 1;
        m_twists[static_cast<size_t>(i)] = cga::Twist{};
    }
    refreshPositions();
    markConstraintsChanged();
}

int Rod::drive(const std::vector<int>& nodes, std::function<cga::Motor(double)> motion) {
    if (!motion) throw std::invalid_argument("Rod::drive: motion is empty");
    if (nodes.empty()) throw std::invalid_argument("Rod::drive: no nodes");
    for (int i : nodes) requireNode(*this, i, "drive");
    Drive d{nodes, {}, std::move(motion), m_time};
    for (int i : nodes) {
        d.start.push_back(m_screws[static_cast<size_t>(i)]);
        m_fixed[static_cast<size_t>(i)] = 1;
        m_twists[static_cast<size_t>(i)] = cga::Twist{};
    }
    m_drives.push_back(std::move(d));
    refreshPositions();
    markConstraintsChanged();
    return static_cast<int>(m_drives.size()) - 1;
}

void Rod::setExternalWrench(int node, const cga::Wrench& W) {
    requireNode(*this, node, "setExternalWrench");
    const cga::Vec3 f = cga::force(W), tau = cga::torque(W);
    if (!cga::isFinite(f) || !cga::isFinite(tau)) throw std::invalid_argument("Rod::setExternalWrench: wrench is not finite");
    m_externalForces[static_cast<size_t>(node)] = f;
    m_externalTorques[static_cast<size_t>(node)] = tau;
    m_hasExternalWrenches = true;
    m_accelerationsValid = false;
}

void Rod::setExternalWrench(const std::vector<int>& nodes, const cga::Wrench& W) {
    if (nodes.empty()) throw std::invalid_argument("Rod::setExternalWrench: no nodes");
    for (int i : nodes) requireNode(*this, i, "setExternalWrench");
    const cga::Vec3 F = cga::force(W), tauOrigin = cga::torque(W);
    if (!cga::isFinite(F) || !cga::isFinite(tauOrigin)) throw std::invalid_argument("Rod::setExternalWrench: wrench is not finite");
    // Equal shares of F, plus forces w x r_i about the centroid c with J w = tau_c, where
    // J = sum (|r|^2 I - r r^T) / n: they add up to no force and to the torque tau_c.
    const double share = 1.0 / static_cast<double>(nodes.size());
    cga::Vec3 c{0, 0, 0};
    for (int i : nodes) c = c + share * m_positions[static_cast<size_t>(i)];
    const cga::Vec3 tau = tauOrigin - cga::cross(c, F);
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
    for (int i : nodes) {
        const cga::Vec3 r = m_positions[static_cast<size_t>(i)] - c;
        const Eigen::Vector3d re(r.x, r.y, r.z);
        J += share * (re.squaredNorm() * Eigen::Matrix3d::Identity() - re * re.transpose());
    }
    const Eigen::Vector3d t(tau.x, tau.y, tau.z);
    const Eigen::Vector3d w = J.completeOrthogonalDecomposition().solve(t);
    if ((J * w - t).norm() > 1e-9 * std::max(1.0, t.norm()))
        throw std::invalid_argument("Rod::setExternalWrench: the nodes lie on a line, a torque about it cannot act on them");
    for (int i : nodes) {
        const cga::Vec3 r = m_positions[static_cast<size_t>(i)] - c;
        m_externalForces[static_cast<size_t>(i)] = share * F + share * cga::cross({w.x(), w.y(), w.z()}, r);
        m_externalTorques[static_cast<size_t>(i)] = cga::Vec3{};
    }
    m_hasExternalWrenches = true;
    m_accelerationsValid = false;
}

void Rod::clearExternalWrenches() {
    std::fill(m_externalForces.begin(), m_externalForces.end(), cga::Vec3{});
    std::fill(m_externalTorques.begin(), m_externalTorques.end(), cga::Vec3{});
    m_hasExternalWrenches = false;
    m_accelerationsValid = false;
}

int Rod::addPlane(const cga::Plane& plane) {
    const cga::Vec3 n{plane.e1, plane.e2, plane.e3};
    if (!cga::isFinite(n) || !std::isfinite(plane.einf) || std::abs(cga::norm(n) - 1.0) > 1e-9)
        throw std::invalid_argument("Rod::addPlane: plane must be finite and normalised (|n| = 1; use cga::plane)");
    m_planes.push_back(plane);
    m_anchors.emplace_back(m_screws.size(), cga::Vec3{});
    m_anchored.emplace_back(m_screws.size(), 0);
    markConstraintsChanged();
    return static_cast<int>(m_planes.size()) - 1;
}

void Rod::setContact(const ContactSettings& c) {
    auto check = [](double v, bool positive, const char* field) {
        if (!std::isfinite(v) || !(positive ? v > 0 : v >= 0)) {
            std::ostringstream msg;
            msg << "ContactSettings." << field << " must be finite and " << (positive ? "> 0" : ">= 0") << ", got " << v;
            throw std::invalid_argument(msg.str());
        }
    };
    check(c.hardness, true, "hardness");
    check(c.damping, false, "damping");
    check(c.friction, false, "friction");
    check(c.threshold, false, "threshold");
    m_contact = c;
    markConstraintsChanged();
}

// After any change of state or constraints from outside: the stored accelerations, the
// factorisation and the energy budget start again from the present state.
void Rod::markConstraintsChanged() {
    m_freeNodes.clear();
    m_freeDof.assign(m_screws.size(), -1);
    int dof = 0;
    for (size_t i = 0; i < m_screws.size(); ++i)
        if (!m_fixed[i]) {
            m_freeNodes.push_back(static_cast<int>(i));
            m_freeDof[i] = dof;
            dof += 3;
        }
    m_accelerationsValid = false;
    m_solverValid = false;
    computeForces(m_positions, m_velocities, m_forces, false);
    updateDiagnostics(0.0);
    m_diagnostics.energyBudget = m_diagnostics.totalEnergy();
}

double Rod::criticalTimeStep() const {
    // Central differences with modal damping ratio xi at the highest frequency omega:
    // dt < 2/omega (sqrt(1 + xi^2) - xi). Contact adds its spring and damper on the lightest node.
    const Material& mat = m_settings->material();
    double omega2 = m_settings->maxAngularFrequency() * m_settings->maxAngularFrequency();
    double contactDamping = 0;  // c / m, 1/s
    if (!m_planes.empty()) {
        const auto& m = m_settings->masses();
        const double mMin = *std::min_element(m.begin(), m.end());
        omega2 += m_contact.hardness / mMin;
        contactDamping = m_contact.damping / mMin;
    }
    const double omega = std::sqrt(omega2);
    if (!(omega > 0)) return INFINITY;
    const double xi = 0.5 * (mat.rayleighAlpha() / omega + mat.rayleighBeta() * omega + contactDamping / omega);
    return 2.0 / omega * (std::sqrt(1.0 + xi * xi) - xi);
}

// --- Forces ----------------------------------------------------------------------------------

// World force on every node at positions x and velocities v: elastic f = -K (x - x0) in the
// rest frame (eq. of section 4), Rayleigh damping, gravity, external wrenches and plane contact
// (eqs. 19, 20). Also the elastic and contact energies of that state.
void Rod::computeForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v,
                        std::vector<cga::Vec3>& force, bool updateAnchors) {
    const size_t n = x.size();
    const auto& masses = m_settings->masses();
    const Material& mat = m_settings->material();
    const double alpha = mat.rayleighAlpha(), beta = mat.rayleighBeta();
    const cga::Rotor toRest = inverse(m_placementRotor);

    for (size_t i = 0; i < n; ++i) {
        cga::Vec3 d = x[i] - m_restPositions[i];
        if (m_placementTurns) d = cga::apply(toRest, d);
        m_u[static_cast<Eigen::Index>(3 * i)] = d.x;
        m_u[static_cast<Eigen::Index>(3 * i + 1)] = d.y;
        m_u[static_cast<Eigen::Index>(3 * i + 2)] = d.z;
    }
    const BlockMatrix3& K = m_settings->stiffnessBlocks();
    if (beta > 0) {
        // K u and K v in one pass over K: the product is bound by K's memory traffic.
        m_v.resize(m_u.size());
        m_Kv.resize(m_u.size());
        for (size_t i = 0; i < n; ++i) {
            const cga::Vec3 w = m_placementTurns ? cga::apply(toRest, v[i]) : v[i];
            m_v[static_cast<Eigen::Index>(3 * i)] = w.x;
            m_v[static_cast<Eigen::Index>(3 * i + 1)] = w.y;
            m_v[static_cast<Eigen::Index>(3 * i + 2)] = w.z;
        }
        K.multiply2(m_u.data(), m_v.data(), m_Ku.data(), m_Kv.data());
    } else {
        K.multiply(m_u.data(), m_Ku.data());
    }
    m_diagnostics.elasticEnergy = 0.5 * m_u.dot(m_Ku);

    m_contactEnergy = 0;
    m_maxPenetration = 0;
    m_contactCount = 0;
    for (size_t i = 0; i < n; ++i) {
        const Eigen::Index r = static_cast<Eigen::Index>(3 * i);
        cga::Vec3 f{-m_Ku[r], -m_Ku[r + 1], -m_Ku[r + 2]};
        if (beta > 0) f = f - beta * cga::Vec3{m_Kv[r], m_Kv[r + 1], m_Kv[r + 2]};
        if (m_placementTurns) f = cga::apply(m_placementRotor, f);
        f = f + masses[i] * (m_gravity - alpha * v[i]) + m_externalForces[i];

        for (size_t p = 0; p < m_planes.size(); ++p) {
            const cga::Plane& pl = m_planes[p];
            // eq. (19): d = pi . (S e0 ~S), with x = S e0 ~S.
            const double dist = cga::kernels::planePointDistance(pl, cga::kernels::pointFromCoordinates(x[i]));
            const double eps = m_contact.threshold - dist;
            if (eps <= 0) {
                if (updateAnchors) m_anchored[p][i] = 0;
                continue;
            }
            const cga::Vec3 nrm{pl.e1, pl.e2, pl.e3};
            const double vn = cga::dot(v[i], nrm);
            // eq. (20) f = n eps k, plus damping; never pulling.
            const double fn = std::max(0.0, m_contact.hardness * eps - m_contact.damping * vn);
            // Friction: a tangential spring to the anchor where the node touched down, capped at
            // the Coulomb limit; beyond it the anchor slides along.
            cga::Vec3& anchor = m_anchors[p][i];
            if (!m_anchored[p][i]) anchor = x[i];
            cga::Vec3 slip = x[i] - anchor;
            slip = slip - cga::dot(slip, nrm) * nrm;
            const cga::Vec3 vt = v[i] - vn * nrm;
            cga::Vec3 ft = -m_contact.hardness * slip - m_contact.damping * vt;
            const double ftMag = cga::norm(ft), limit = m_contact.friction * fn;
            if (ftMag > limit) {
                ft = (ftMag > 0 ? limit / ftMag : 0.0) * ft;
                if (updateAnchors) {
                    // Slide: move the anchor so that the spring alone carries the limit.
                    const double slipMag = cga::norm(slip);
                    const double keep = m_contact.hardness > 0 ? limit / m_contact.hardness : 0.0;
                    if (slipMag > keep) anchor = anchor + ((slipMag - keep) / slipMag) * slip;
                }
            }
            if (updateAnchors) m_anchored[p][i] = 1;
            f = f + fn * nrm + ft;
            m_contactEnergy += 0.5 * m_contact.hardness * (eps * eps + cga::dot(slip, slip));
            m_maxPenetration = std::max(m_maxPenetration, eps);
            ++m_contactCount;
        }
        force[i] = f;
    }
}

// Body-frame acceleration of a node (eq. 12 with the generalized mass of eq. 13, identity
// inertia): force and torque turned into the body frame, plus the -w x v term that the body
// frame's turning adds to a mass point's linear acceleration (Newton-Euler in the body frame).
void Rod::bodyAcceleration(int node, const cga::Vec3& force, const cga::Twist& V, cga::Twist& acceleration) const {
    const size_t i = static_cast<size_t>(node);
    const cga::Rotor R = cga::rotorPart(m_screws[i]);
    const cga::Rotor Rinv = inverse(R);
    const double m = m_settings->masses()[i];
    const cga::Vec3 w = cga::angular(V), v = cga::linear(V);
    const cga::Vec3 a = (1.0 / m) * turn(Rinv, force) - cga::cross(w, v);
    const cga::Vec3 alpha = m_hasExternalWrenches ? turn(Rinv, m_externalTorques[i]) : cga::Vec3{};
    acceleration = cga::twist(alpha, a);
}

// Driven nodes to time t (+dt): S = motion(t - t0) S(t0), with the body twist that carries
// S(t) to S(t + dt) through exp(1/2 T dt).
void Rod::advanceDrives(double t, double dt) {
    for (Drive& d : m_drives) {
        const cga::Motor M = d.motion(t - d.startTime);
        if (!cga::isFinite(M)) throw std::domain_error("a drive's motion returned a non-finite motor");
        const cga::Motor U = cga::normalised(M);
        for (size_t k = 0; k < d.nodes.size(); ++k) {
            const size_t i = static_cast<size_t>(d.nodes[k]);
            const cga::Motor next = U * d.start[k];
            m_twists[i] = (2.0 / dt) * cga::log(cga::reverse(m_screws[i]) * next);
            m_screws[i] = next;
        }
    }
}

void Rod::refreshPositions() {
    for (size_t i = 0; i < m_screws.size(); ++i) m_positions[i] = cga::location(m_screws[i]);  // S e0 ~S
    refreshVelocities();
}

void Rod::refreshVelocities() {
    for (size_t i = 0; i < m_screws.size(); ++i)
        m_velocities[i] = turn(cga::rotorPart(m_screws[i]), cga::linear(m_twists[i]));
}

// --- Stepping --------------------------------------------------------------------------------

void Rod::stepExplicit(double dt, bool verlet) {
    if (!m_accelerationsValid) {
        computeForces(m_positions, m_velocities, m_forces, false);
        for (int i : m_freeNodes)
            bodyAcceleration(i, m_forces[static_cast<size_t>(i)], m_twists[static_cast<size_t>(i)],
                             m_accelerations[static_cast<size_t>(i)]);
        m_accelerationsValid = true;
    }
    // Verlet: eq. (16) half step of the twist; explicit IC: eq. (10), the full step.
    const double kick = verlet ? 0.5 * dt : dt;
    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        m_twists[k] = m_twists[k] + kick * m_accelerations[k];
        m_screws[k] = m_screws[k] * cga::exp(0.5 * dt * m_twists[k]);  // eqs. (11), (17)
    }
    advanceDrives(m_time + dt, dt);
    refreshPositions();
    computeForces(m_positions, m_velocities, m_forces, true);
    for (int i : m_freeNodes)
        bodyAcceleration(i, m_forces[static_cast<size_t>(i)], m_twists[static_cast<size_t>(i)],
                         m_accelerations[static_cast<size_t>(i)]);
    if (verlet) {
        for (int i : m_freeNodes) {  // eq. (18)
            const size_t k = static_cast<size_t>(i);
            m_twists[k] = m_twists[k] + (0.5 * dt) * m_accelerations[k];
        }
        refreshVelocities();
    }
}

void Rod::stepImplicit(double dt) {
    const auto& masses = m_settings->masses();
    const Material& mat = m_settings->material();
    const double alpha = mat.rayleighAlpha(), beta = mat.rayleighBeta();
    const StiffnessMatrix& K = m_settings->stiffness();
    const Eigen::Index nFree = static_cast<Eigen::Index>(3 * m_freeNodes.size());

    if (!m_solverValid || dt != m_solverDt) {
        // A = (1 + dt alpha) M + (dt beta + dt^2) K over the free DOFs, factorised once.
        std::vector<Eigen::Triplet<double>> t;
        t.reserve(static_cast<size_t>(K.nonZeros()));
        const double ks = dt * beta + dt * dt;
        for (Eigen::Index r = 0; r < K.outerSize(); ++r) {
            const int fr = m_freeDof[static_cast<size_t>(r / 3)];
            if (fr < 0) continue;
            for (StiffnessMatrix::InnerIterator it(K, r); it; ++it) {
                const int fc = m_freeDof[static_cast<size_t>(it.col() / 3)];
                if (fc >= 0) t.emplace_back(fr + static_cast<int>(r % 3), fc + static_cast<int>(it.col() % 3), ks * it.value());
            }
            t.emplace_back(fr + static_cast<int>(r % 3), fr + static_cast<int>(r % 3),
                           (1.0 + dt * alpha) * masses[static_cast<size_t>(r / 3)]);
        }
        Eigen::SparseMatrix<double> A(nFree, nFree);
        A.setFromTriplets(t.begin(), t.end());
        m_solver.compute(A);
        if (m_solver.info() != Eigen::Success) throw std::domain_error("the implicit system could not be factorised");
        m_solverDt = dt;
        m_solverValid = true;
    }

    // Loads other than elasticity and damping (gravity, wrenches, contact) at x(t): forces
    // with the elastic and damping parts taken out again.
    const std::vector<cga::Vec3> x0 = m_positions, v0 = m_velocities;
    computeForces(x0, v0, m_forces, true);
    const cga::Rotor toRest = inverse(m_placementRotor);
    const std::vector<double>& mass = masses;

    // Driven nodes to t + dt; then w = (u_f(t), u_k(t+dt) + beta v_k(t+dt)) in the rest frame.
    advanceDrives(m_time + dt, dt);
    refreshPositions();
    Eigen::VectorXd w(static_cast<Eigen::Index>(3 * m_screws.size()));
    for (size_t i = 0; i < m_screws.size(); ++i) {
        cga::Vec3 d = (m_fixed[i] ? m_positions[i] : x0[i]) - m_restPositions[i];
        if (m_fixed[i]) d = d + beta * m_velocities[i];
        if (m_placementTurns) d = cga::apply(toRest, d);
        w.segment<3>(static_cast<Eigen::Index>(3 * i)) << d.x, d.y, d.z;
    }
    const Eigen::VectorXd y = K * w;
    // m_forces holds -K(u + beta v) - alpha M v + other at x(t); add back the elastic and
    // damping parts to keep only the other loads.
    Eigen::VectorXd rhs(nFree);
    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        const Eigen::Index r = m_freeDof[k];
        const Eigen::Index r3 = static_cast<Eigen::Index>(3 * k);
        cga::Vec3 kuv{m_Ku[r3], m_Ku[r3 + 1], m_Ku[r3 + 2]};
        if (beta > 0) kuv = kuv + beta * cga::Vec3{m_Kv[r3], m_Kv[r3 + 1], m_Kv[r3 + 2]};
        if (m_placementTurns) kuv = cga::apply(m_placementRotor, kuv);
        const cga::Vec3 other = m_forces[k] + kuv + (mass[k] * alpha) * v0[k];
        cga::Vec3 b = mass[k] * v0[k] + dt * other;  // M v + dt f_other, world
        if (m_placementTurns) b = cga::apply(toRest, b);
        rhs.segment<3>(r) << b.x - dt * y[static_cast<Eigen::Index>(3 * k)], b.y - dt * y[static_cast<Eigen::Index>(3 * k + 1)],
            b.z - dt * y[static_cast<Eigen::Index>(3 * k + 2)];
    }
    const Eigen::VectorXd vNext = m_solver.solve(rhs);

    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        cga::Vec3 v{vNext[m_freeDof[k]], vNext[m_freeDof[k] + 1], vNext[m_freeDof[k] + 2]};
        if (m_placementTurns) v = cga::apply(m_placementRotor, v);
        const cga::Rotor Rinv = inverse(cga::rotorPart(m_screws[k]));
        cga::Vec3 omega = cga::angular(m_twists[k]);
        if (m_hasExternalWrenches) omega = omega + dt * turn(Rinv, m_externalTorques[k]);
        m_twists[k] = cga::twist(omega, turn(Rinv, v));
        m_screws[k] = m_screws[k] * cga::exp(0.5 * dt * m_twists[k]);  // eq. (11) with T(t + dt)
    }
    refreshPositions();
    computeForces(m_positions, m_velocities, m_forces, false);  // energies of the new state
}

StepReport Rod::step(double dt) {
    StepReport report;
    if (!std::isfinite(dt) || !(dt > 0)) {
        std::ostringstream msg;
        msg << "Rod::step: dt must be finite and > 0, got " << dt;
        throw std::invalid_argument(msg.str());
    }
    if (failed()) {
        report.ok = false;
        report.message = m_error;
        return report;
    }
    const Integrator integrator = m_settings->integrator();
    if (integrator != Integrator::Implicit && dt > criticalTimeStep()) {
        report.exceededCriticalStep = true;
        std::ostringstream msg;
        msg << "dt = " << dt << " s exceeds the explicit critical time step " << criticalTimeStep() << " s";
        report.message = msg.str();
    }

    m_savedScrews = m_screws;
    m_savedTwists = m_twists;
    std::string why;
    try {
        if (integrator == Integrator::Implicit)
            stepImplicit(dt);
        else
            stepExplicit(dt, integrator == Integrator::VerletIC);
        updateDiagnostics(dt);
        m_time += dt;
        m_diagnostics.time = m_time;
        checkState(why);
    } catch (const std::domain_error& e) {
        why = e.what();
    }
    if (!why.empty()) {
        // Keep the last finite state; nothing non-finite reaches the outputs.
        m_screws = m_savedScrews;
        m_twists = m_savedTwists;
        refreshPositions();
        m_accelerationsValid = false;
        std::ostringstream msg;
        msg << "rod stopped at t = " << m_time << " s: " << why;
        m_error = msg.str();
        report.ok = false;
        report.message = m_error;
    }
    return report;
}

void Rod::updateDiagnostics(double dt) {
    const auto& masses = m_settings->masses();
    double kinetic = 0, gravity = 0, maxDisp = 0, fixedKinetic = 0, drivePower = 0, loadPower = 0;
    for (size_t i = 0; i < m_screws.size(); ++i) {
        const cga::Vec3 w = cga::angular(m_twists[i]);
        const double ke = 0.5 * masses[i] * cga::dot(m_velocities[i], m_velocities[i]) + 0.5 * cga::dot(w, w);
        kinetic += ke;
        gravity -= masses[i] * cga::dot(m_gravity, m_positions[i]);
        const cga::Vec3 d = m_positions[i] - m_restPositions[i];
        maxDisp = std::max(maxDisp, cga::dot(d, d));
        if (m_fixed[i]) {
            fixedKinetic += ke;
            drivePower -= cga::dot(m_forces[i], m_velocities[i]);  // what the drive does against the rod
        } else if (m_hasExternalWrenches) {
            loadPower += cga::dot(m_externalForces[i], m_velocities[i]) +
                         cga::dot(cga::apply(cga::rotorPart(m_screws[i]), w), m_externalTorques[i]);
        }
    }
    // Energy budget: what the loads and drives put in (rectangle rule over the step), and the
    // kinetic energy the drives gave their own nodes.
    m_diagnostics.energyBudget += dt * (0.5 * (drivePower + m_drivePower) + 0.5 * (loadPower + m_loadPower));
    m_drivePower = drivePower;
    m_loadPower = loadPower;
    m_diagnostics.energyBudget += fixedKinetic - m_fixedKinetic;
    m_fixedKinetic = fixedKinetic;
    m_diagnostics.kineticEnergy = kinetic;
    m_diagnostics.potentialEnergy = gravity + m_contactEnergy;
    m_diagnostics.maxDisplacement = std::sqrt(maxDisp);
    m_diagnostics.maxPenetration = m_maxPenetration;
    m_diagnostics.contacts = m_contactCount;
}

bool Rod::checkState(std::string& why) const {
    for (size_t i = 0; i < m_screws.size(); ++i) {
        const cga::Twist& T = m_twists[i];
        if (!cga::isFinite(m_screws[i]) || !cga::isFinite(m_positions[i]) || !std::isfinite(T.e12) ||
            !std::isfinite(T.e13) || !std::isfinite(T.e23) || !std::isfinite(T.e1inf) || !std::isfinite(T.e2inf) ||
            !std::isfinite(T.e3inf)) {
            std::ostringstream msg;
            msg << "node " << i << " has a non-finite state";
            why = msg.str();
            return false;
        }
    }
    // Damping, friction and contact only take energy out, so the total cannot exceed the budget
    // by more than the integrator's error, a small fraction of the energy in motion. A blow-up
    // puts nearly all of the energy in motion above the budget.
    const RodDiagnostics& d = m_diagnostics;
    const double excess = d.totalEnergy() - d.energyBudget;
    const double active = d.kineticEnergy + d.elasticEnergy + m_contactEnergy;
    const double floor = 1e-6 * m_settings->totalMass();  // J: far below any motion worth simulating
    if (!std::isfinite(excess) || excess > 0.5 * active + floor) {
        std::ostringstream msg;
        msg << "unstable: energy " << d.totalEnergy() << " J exceeds what the loads and drives put in ("
            << d.energyBudget << " J)";
        why = msg.str();
        return false;
    }
    return true;
}

}  // namespace cgarods
