// The rod's state, its boundary conditions and loads: construction, screws and twists, pins and
// drives, gravity and external wrenches, and the total force on the nodes that they make.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "elastic_model.h"
#include "implicit_system.h"
#include "rod_internal.h"

namespace cgarods {

using detail::inverse;
using detail::isIdentity;
using detail::requireNode;
using detail::turn;

Rod::~Rod() = default;

Rod::Rod(std::shared_ptr<const RodSettings> settings, const cga::Motor& placement) : m_settings(std::move(settings)) {
    if (!m_settings) throw std::invalid_argument("Rod: settings are null");
    m_stepIntegrator = m_settings->integrator();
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
    m_elastic.assign(n, cga::Vec3{});
    m_elasticModel = makeElasticModel(*m_settings, m_restPositions, m_placementRotor);
    m_system = std::make_unique<LinearSystem>();
    markConstraintsChanged();
}

void Rod::reset() {
    if (m_couplings) throw std::logic_error("Rod::reset: within a batch of couplings (call it between steps)");
    const cga::Motor R = cga::toMotor(m_placementRotor);
    for (size_t i = 0; i < m_screws.size(); ++i) m_screws[i] = cga::toMotor(cga::translator(m_restPositions[i])) * R;
    for (const Drive& d : m_drives) {
        const cga::Motor U = cga::normalised(d.motion(m_time - d.startTime));
        if (!cga::isFinite(U)) throw std::domain_error("Rod::reset: a drive's motion returned a non-finite motor");
        for (size_t k = 0; k < d.nodes.size(); ++k) m_screws[static_cast<size_t>(d.nodes[k])] = U * d.start[k];
    }
    m_twists.assign(m_screws.size(), cga::Twist{});
    m_accelerations.assign(m_screws.size(), cga::Twist{});
    for (size_t p = 0; p < m_planes.size(); ++p) {
        m_anchored[p].assign(m_screws.size(), 0);
        m_planeTouch[p].assign(m_screws.size(), 0);
        m_planeSlide[p].assign(m_screws.size(), FrictionSlide{});
    }
    // The rotations' warm starts from the rest again (a failed rod's may be anything).
    m_elasticModel = makeElasticModel(*m_settings, m_restPositions, m_placementRotor);
    m_error.clear();
    m_diagnostics = RodDiagnostics{};
    m_diagnostics.time = m_time;
    m_drivePower = m_loadPower = m_fixedKinetic = 0;
    m_newtonIterations = 0;
    m_newtonFactorisations = 0;
    m_newtonConverged = true;
    refreshPositions();
    markConstraintsChanged();  // forces, accelerations and the energy budget from this state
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

void Rod::setVelocity(int node, const cga::Vec3& v) {
    requireNode(*this, node, "setVelocity");
    if (!cga::isFinite(v)) throw std::invalid_argument("Rod::setVelocity: velocity is not finite");
    if (m_fixed[static_cast<size_t>(node)]) throw std::invalid_argument("Rod::setVelocity: the node is pinned or driven");
    const cga::Rotor R = cga::rotorPart(m_screws[static_cast<size_t>(node)]);
    m_twists[static_cast<size_t>(node)] = cga::twist(cga::angular(m_twists[static_cast<size_t>(node)]), turn(inverse(R), v));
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
    if (m_forcesHoldEndedBatch) settleForces(false);  // the ended batch's budget, with the old loads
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
    if (m_forcesHoldEndedBatch) settleForces(false);  // the ended batch's budget, with the old loads
    for (int i : nodes) {
        const cga::Vec3 r = m_positions[static_cast<size_t>(i)] - c;
        m_externalForces[static_cast<size_t>(i)] = share * F + share * cga::cross({w.x(), w.y(), w.z()}, r);
        m_externalTorques[static_cast<size_t>(i)] = cga::Vec3{};
    }
    m_hasExternalWrenches = true;
    m_accelerationsValid = false;
}

void Rod::clearExternalWrenches() {
    if (m_forcesHoldEndedBatch) settleForces(false);  // the ended batch's budget, with the old loads
    std::fill(m_externalForces.begin(), m_externalForces.end(), cga::Vec3{});
    std::fill(m_externalTorques.begin(), m_externalTorques.end(), cga::Vec3{});
    m_hasExternalWrenches = false;
    m_accelerationsValid = false;
}

// After any change of state or constraints from outside: the stored accelerations, the
// factorisation and the energy budget start again from the present state.
void Rod::markConstraintsChanged() {
    m_freeNodes.clear();
    m_freeDof.assign(m_screws.size(), -1);
    for (size_t i = 0; i < m_screws.size(); ++i)
        if (!m_fixed[i]) m_freeNodes.push_back(static_cast<int>(i));
    // The free DOFs in a fill-reducing order of their nodes (the implicit solves' LDL^T).
    int dof = 0;
    for (int i : m_system->freeNodeOrder(m_elasticModel->pattern(), m_fixed)) {
        m_freeDof[static_cast<size_t>(i)] = dof;
        dof += 3;
    }
    m_accelerationsValid = false;
    m_bdfValid = false;
    m_system->invalidate();
    m_forcesHoldEndedBatch = false;  // the budget starts again below
    computeForces(m_positions, m_velocities, m_forces, false);
    updateDiagnostics(0.0);
    m_diagnostics.energyBudget = m_diagnostics.totalEnergy();
}

// World force on every node at positions x and velocities v: elastic (the elastic model's),
// Rayleigh damping, gravity, external wrenches and plane contact
// (eqs. 19, 20). Also the elastic and contact energies of that state.
void Rod::computeForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v,
                        std::vector<cga::Vec3>& force, bool updateAnchors, bool damping, bool extractRotations) {
    const size_t n = x.size();
    const auto& masses = m_settings->masses();
    const Material& mat = m_settings->material();
    const double alpha = damping ? mat.rayleighAlpha() : 0.0;
    ++m_forceEvaluations;
    m_diagnostics.elasticEnergy =
        m_elasticModel->forces({m_screws, x, v}, damping ? mat.rayleighBeta() : 0.0, m_elastic, nullptr, extractRotations);
    m_contactEnergy = 0;
    m_maxPenetration = 0;
    m_contactCount = 0;
    for (size_t i = 0; i < n; ++i) {
        cga::Vec3 f = m_elastic[i] + masses[i] * (m_loadScale * m_gravity - alpha * v[i]) + m_loadScale * m_externalForces[i];

        addPlaneContact(i, x[i], v[i], f, updateAnchors);
        force[i] = f;
    }
    if (m_couplings) couplingForces(x, v, force, updateAnchors);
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

const std::vector<cga::Rotor>& Rod::rotations() const { return m_elasticModel->rotations(); }

}  // namespace cgarods
