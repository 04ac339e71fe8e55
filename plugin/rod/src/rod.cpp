// The rod: forces, the three integrators, drives, plane contact, diagnostics and failure.
#include "cgarods/rod/rod.h"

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

// Penalty contact of one node with a surface (eqs. 19, 20): eps > 0 the penetration, n the unit
// normal, vRel the node's velocity relative to the surface, `anchor` where the node first touched
// (in the surface's present position). The force is eq. (20) f = n eps k plus damping, never
// pulling, and friction: a tangential spring to the anchor capped at the Coulomb limit, beyond
// which the anchor slides along. Adds the springs' energy to `energy`.
cga::Vec3 penaltyForce(double eps, const cga::Vec3& n, const cga::Vec3& x, const cga::Vec3& vRel, cga::Vec3& anchor,
                       bool& anchored, double k, double c, double mu, bool updateAnchors, double& energy) {
    const double vn = cga::dot(vRel, n);
    const double fn = std::max(0.0, k * eps - c * vn);
    if (!anchored) anchor = x;
    cga::Vec3 slip = x - anchor;
    slip = slip - cga::dot(slip, n) * n;
    cga::Vec3 ft = -k * slip - c * (vRel - vn * n);
    const double ftMag = cga::norm(ft), limit = mu * fn;
    double spring2 = cga::dot(slip, slip);  // the friction spring's squared stretch
    if (ftMag > limit) {
        spring2 = std::min(spring2, (limit / k) * (limit / k));  // sliding: it holds the limit only
        ft = (ftMag > 0 ? limit / ftMag : 0.0) * ft;
        if (updateAnchors) {
            // Slide: move the anchor so that the spring alone carries the limit.
            const double slipMag = cga::norm(slip);
            const double keep = limit / k;
            if (slipMag > keep) anchor = anchor + ((slipMag - keep) / slipMag) * slip;
        }
    }
    if (updateAnchors) anchored = true;
    energy += 0.5 * k * (eps * eps + spring2);
    return fn * n + ft;
}

cga::Vec3 times(const std::array<double, 9>& m, const cga::Vec3& x) {  // m x
    return {m[0] * x.x + m[1] * x.y + m[2] * x.z, m[3] * x.x + m[4] * x.y + m[5] * x.z,
            m[6] * x.x + m[7] * x.y + m[8] * x.z};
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

// --- Rod: set-up -----------------------------------------------------------------------------

Rod::~Rod() = default;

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
    m_elastic.assign(n, cga::Vec3{});
    m_u.resize(static_cast<Eigen::Index>(3 * n));
    m_Ku.resize(static_cast<Eigen::Index>(3 * n));
    const Warping warping = m_settings->warping();
    const size_t rotations = warping == Warping::PerElement ? static_cast<size_t>(mesh.elementCount())
                             : warping == Warping::PerVertex ? n
                                                             : 0;
    m_rotors.assign(rotations, m_placementRotor);  // warm starts: the placement's turn
    m_rotationMatrices.assign(rotations, cga::toMatrix(m_placementRotor));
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
    m_patternValid = false;
    m_lastSolution.resize(0);
    computeForces(m_positions, m_velocities, m_forces, false);
    updateDiagnostics(0.0);
    m_diagnostics.energyBudget = m_diagnostics.totalEnergy();
}

double Rod::criticalTimeStep() const {
    return stableStep(true, !m_planes.empty() || (m_couplings && !m_couplings->empty()));
}

double Rod::maxStableTimeStep(bool withContact, double bodyRate2, double bodyDampingRate) const {
    const bool contact = withContact || !m_planes.empty() || (m_couplings && !m_couplings->empty());
    if (m_settings->integrator() != Integrator::Implicit) return stableStep(true, contact, bodyRate2, bodyDampingRate);
    return contact ? stableStep(false, true, bodyRate2, bodyDampingRate) : INFINITY;
}

// Central differences with modal damping ratio xi at the highest frequency omega:
// dt < 2/omega (sqrt(1 + xi^2) - xi). `elastic`: the rod's own frequencies and Rayleigh damping;
// `contact`: the contact's (or coupling's) spring and damper on the lightest node; a coupled
// body's own rates add to them (a node and a body joined by a spring of stiffness k oscillate at
// omega^2 = k (1/m_node + 1/m_body)).
double Rod::stableStep(bool elastic, bool contact, double bodyRate2, double bodyDampingRate) const {
    const Material& mat = m_settings->material();
    double omega2 = elastic ? m_settings->maxAngularFrequency() * m_settings->maxAngularFrequency() : 0.0;
    double contactDamping = 0;  // c / m, 1/s
    if (contact) {
        // The planes' contact on the lightest node, or the stiffest coupling on its own node.
        const auto& m = m_settings->masses();
        const double mMin = *std::min_element(m.begin(), m.end());
        omega2 += std::max(m_contact.hardness / mMin, m_couplingRate2) + bodyRate2;
        contactDamping = std::max(m_contact.damping / mMin, m_couplingDampingRate) + bodyDampingRate;
    }
    const double omega = std::sqrt(omega2);
    if (!(omega > 0)) return INFINITY;
    const double rayleigh = elastic ? mat.rayleighAlpha() / omega + mat.rayleighBeta() * omega : 0.0;
    const double xi = 0.5 * (rayleigh + contactDamping / omega);
    return 2.0 / omega * (std::sqrt(1.0 + xi * xi) - xi);
}

// --- Forces ----------------------------------------------------------------------------------

// World force on every node at positions x and velocities v: elastic f = -K (x - x0) in the
// rest frame (eq. of section 4), Rayleigh damping, gravity, external wrenches and plane contact
// (eqs. 19, 20). Also the elastic and contact energies of that state.
void Rod::computeForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v,
                        std::vector<cga::Vec3>& force, bool updateAnchors, bool damping) {
    const size_t n = x.size();
    const auto& masses = m_settings->masses();
    const Material& mat = m_settings->material();
    const double alpha = damping ? mat.rayleighAlpha() : 0.0;
    elasticForces(x, v, damping ? mat.rayleighBeta() : 0.0);
    m_contactEnergy = 0;
    m_maxPenetration = 0;
    m_contactCount = 0;
    for (size_t i = 0; i < n; ++i) {
        cga::Vec3 f = m_elastic[i] + masses[i] * (m_gravity - alpha * v[i]) + m_externalForces[i];

        for (size_t p = 0; p < m_planes.size(); ++p) {
            const cga::Plane& pl = m_planes[p];
            // eq. (19): d = pi . (S e0 ~S), with x = S e0 ~S.
            const double dist = cga::kernels::planePointDistance(pl, cga::kernels::pointFromCoordinates(x[i]));
            const double eps = m_contact.threshold - dist;
            if (eps <= 0) {
                if (updateAnchors) m_anchored[p][i] = 0;
                continue;
            }
            bool anchored = m_anchored[p][i] != 0;
            f = f + penaltyForce(eps, {pl.e1, pl.e2, pl.e3}, x[i], v[i], m_anchors[p][i], anchored, m_contact.hardness,
                                 m_contact.damping, m_contact.friction, updateAnchors, m_contactEnergy);
            m_anchored[p][i] = anchored ? 1 : 0;
            m_maxPenetration = std::max(m_maxPenetration, eps);
            ++m_contactCount;
        }
        force[i] = f;
    }
    if (m_couplings) couplingForces(x, v, force, updateAnchors);
}

// Forces of the batch's couplings at positions x and velocities v, added to `force`: each
// coupling's point moves with its body (advanced to m_evalAhead past the bodies' state).
void Rod::couplingForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v,
                         std::vector<cga::Vec3>& force, bool updateAnchors) {
    m_couplingPower = 0;
    const double since = m_time + m_evalAhead - m_couplingStart;
    for (NodeCoupling& c : *m_couplings) {
        const size_t i = static_cast<size_t>(c.node);
        // The rod's side: its node, or a point of a surface triangle by its weights.
        cga::Vec3 xr = x[i], vr = v[i];
        if (c.onTriangle()) {
            xr = vr = cga::Vec3{0, 0, 0};
            for (size_t k = 0; k < 3; ++k) {
                xr = xr + c.weights[k] * x[static_cast<size_t>(c.nodes[k])];
                vr = vr + c.weights[k] * v[static_cast<size_t>(c.nodes[k])];
            }
        }
        cga::Vec3 p = c.point, vp = c.velocity;
        if (c.other) {
            p = c.otherOffset * c.normal;
            vp = cga::Vec3{0, 0, 0};
            for (size_t k = 0; k < 3; ++k) {
                p = p + c.otherWeights[k] * c.other->position(c.otherNodes[k]);
                vp = vp + c.otherWeights[k] * c.other->velocity(c.otherNodes[k]);
            }
        } else if (c.body >= 0) {
            const CouplingBody& b = (*m_couplingBodies)[static_cast<size_t>(c.body)];
            const cga::Vec3 turn = b.rotation + m_evalAhead * b.angularVelocity;
            const cga::Vec3 arm = c.point - b.centre;
            p = c.point + b.displacement + m_evalAhead * b.linearVelocity + cga::cross(turn, arm);
            vp = b.linearVelocity + cga::cross(b.angularVelocity, p - (b.centre + b.displacement));
        } else {
            p = p + since * vp;
        }
        const cga::Vec3 shift = p - c.point;  // the body's motion at the point since the batch began
        cga::Vec3 f{0, 0, 0};
        if (c.kind == NodeCoupling::Kind::Attachment) {
            const cga::Vec3 d = p - xr;
            f = c.hardness * d + c.damping * (vp - vr);
            m_contactEnergy += 0.5 * c.hardness * cga::dot(d, d);
            c.penetration = std::max(c.penetration, cga::norm(d));
        } else {
            double left = 0;  // the forgiven depth still left, receding at the recovery speed
            if (c.offset > 0) {
                left = std::max(0.0, c.offset - c.recoverySpeed * since);
                if (left > 0) {
                    p = p - left * c.normal;
                    vp = vp + c.recoverySpeed * c.normal;
                }
            }
            // eq. (19) for the plane through p with normal n: d = pi . x.
            const cga::Plane plane{c.normal.x, c.normal.y, c.normal.z, cga::dot(c.normal, p)};
            const double dist = cga::kernels::planePointDistance(plane, cga::kernels::pointFromCoordinates(xr));
            // The force the contact holds (pressure) as the spring's reach beyond its sphere:
            // f = pressure + k eps at the surface, continuous down to zero a reach above it.
            const double reach = c.pressure / c.hardness;
            c.depth = c.radius - dist;
            const double eps = c.depth + reach;
            if (eps <= 0) {
                // A node that chatters on a hard surface keeps its friction anchor until it is
                // clearly off (a quarter of its radius, at least 0.1 mm), so that static friction holds.
                if (updateAnchors && eps < -std::max(0.25 * c.radius, 1e-4)) c.anchored = false;
                c.force = f;
                continue;
            }
            cga::Vec3 anchor = c.anchor + shift;
            f = penaltyForce(eps, c.normal, xr, vr - vp, anchor, c.anchored, c.hardness, c.damping, c.friction,
                             updateAnchors, m_contactEnergy);
            if (updateAnchors) c.anchor = anchor - shift;
            c.penetration = std::max(c.penetration, c.depth + left);  // the true depth
            m_maxPenetration = std::max(m_maxPenetration, c.depth);
            ++m_contactCount;
        }
        c.force = f;
        if (c.onTriangle())
            for (size_t k = 0; k < 3; ++k) force[static_cast<size_t>(c.nodes[k])] = force[static_cast<size_t>(c.nodes[k])] + c.weights[k] * f;
        else
            force[i] = force[i] + f;
        m_couplingPower += cga::dot(f, vp);
    }
}

// The couplings' share of a velocity kick of `weight` seconds: their impulses, and the opposite
// impulse on their bodies, which changes the bodies' velocities at once.
void Rod::kickCouplings(double weight) {
    if (!m_couplings) return;
    for (NodeCoupling& c : *m_couplings) {
        const cga::Vec3 J = weight * c.force;
        c.impulse = c.impulse + J;
        if (c.body < 0) continue;
        CouplingBody& b = (*m_couplingBodies)[static_cast<size_t>(c.body)];
        // On the line of the node's force, so that linear and angular momentum pass exactly: about
        // the batch start's centre, where the owner applies the sum (and the body's centre then
        // moves with its final velocity, which adds no moment).
        const cga::Vec3 L = cga::cross(couplingPoint(c) - b.centre, J);
        b.impulse = b.impulse - J;
        b.angularImpulse = b.angularImpulse - L;
        b.linearVelocity = b.linearVelocity - b.inverseMass * J;
        b.angularVelocity = b.angularVelocity - times(b.inverseInertia, L);
    }
}

cga::Vec3 Rod::couplingPoint(const NodeCoupling& c) const {
    if (!c.onTriangle()) return m_positions[static_cast<size_t>(c.node)];
    cga::Vec3 x{0, 0, 0};
    for (size_t k = 0; k < 3; ++k) x = x + c.weights[k] * m_positions[static_cast<size_t>(c.nodes[k])];
    return x;
}

void Rod::advanceCouplingBody(CouplingBody& b, double dt) {
    b.displacement = b.displacement + dt * b.linearVelocity;
    b.rotation = b.rotation + dt * b.angularVelocity;
}

void Rod::advanceCouplingBodies(std::vector<CouplingBody>& bodies, double dt) {
    for (CouplingBody& b : bodies) advanceCouplingBody(b, dt);
}

void Rod::setCouplings(std::vector<CouplingBody>* bodies, std::vector<NodeCoupling>* couplings) {
    if (couplings) {
        const size_t nBodies = bodies ? bodies->size() : 0;
        // What is wrong with a coupling, or null; the message is built only for a bad one
        // (this runs for every coupling at every substep).
        auto problem = [&](const NodeCoupling& c) -> const char* {
            if (c.node < 0 || c.node >= nodeCount()) return "node out of range";
            if (c.onTriangle()) {
                double sum = 0;
                for (size_t k = 0; k < 3; ++k) {
                    if (c.nodes[k] < 0 || c.nodes[k] >= nodeCount()) return "a triangle node out of range";
                    if (!std::isfinite(c.weights[k]) || c.weights[k] < -1e-9) return "a triangle weight is negative or not finite";
                    sum += c.weights[k];
                }
                if (std::abs(sum - 1.0) > 1e-6 || c.nodes[0] != c.node) return "triangle weights must sum to 1 and nodes[0] be the node";
            }
            if (c.other)
                for (int i : c.otherNodes)
                    if (i < 0 || i >= c.other->nodeCount()) return "a node of the other rod is out of range";
            if (c.body < -1 || c.body >= static_cast<int>(nBodies)) return "body index out of range";
            if (!std::isfinite(c.hardness) || !(c.hardness > 0) || !std::isfinite(c.damping) || c.damping < 0 ||
                !std::isfinite(c.friction) || c.friction < 0 || !std::isfinite(c.radius) || c.radius < 0 ||
                !std::isfinite(c.offset) || c.offset < 0 || !std::isfinite(c.recoverySpeed) || c.recoverySpeed < 0 ||
                !std::isfinite(c.pressure) || c.pressure < 0)
                return "hardness must be > 0 and damping, friction, radius, offset, recovery speed and pressure >= 0, all finite";
            if (!cga::isFinite(c.point) || !cga::isFinite(c.velocity) || !cga::isFinite(c.anchor) ||
                (c.kind == NodeCoupling::Kind::Contact && std::abs(cga::norm(c.normal) - 1.0) > 1e-6))
                return "point, velocity and anchor must be finite and a contact's normal of unit length";
            return nullptr;
        };
        for (size_t k = 0; k < couplings->size(); ++k) {
            const NodeCoupling& c = (*couplings)[k];
            if (const char* why = problem(c)) {
                std::ostringstream msg;
                msg << "Rod::setCouplings: coupling " << k << " (node " << c.node << ", body " << c.body << "): " << why;
                throw std::invalid_argument(msg.str());
            }
        }
    }
    m_couplingBodies = couplings ? bodies : nullptr;
    m_couplings = couplings;
    m_couplingStart = m_time;
    // The stable step counts every coupling on a node together: k and c summed per node.
    m_couplingRate2 = m_couplingDampingRate = m_couplingPower = 0;
    if (couplings) {
        m_nodeCouplingSums.assign(m_screws.size(), {0.0, 0.0});
        for (NodeCoupling& c : *couplings) {
            c.impulse = c.force = cga::Vec3{0, 0, 0};
            c.penetration = c.depth = 0;
            if (!c.reachable) continue;
            // A triangle's spring k w w^T adds at most k w_k to node k's row (its Gershgorin
            // bound), so the per-node sums stay an upper bound of the coupling's frequency.
            for (size_t k = 0; k < (c.onTriangle() ? 3u : 1u); ++k) {
                auto& sum = m_nodeCouplingSums[static_cast<size_t>(c.onTriangle() ? c.nodes[k] : c.node)];
                const double w = c.onTriangle() ? c.weights[k] : 1.0;
                sum[0] += c.hardness * w;
                sum[1] += c.damping * w;
            }
        }
        for (size_t i = 0; i < m_screws.size(); ++i) {
            const double mass = m_settings->masses()[i];
            m_couplingRate2 = std::max(m_couplingRate2, m_nodeCouplingSums[i][0] / mass);
            m_couplingDampingRate = std::max(m_couplingDampingRate, m_nodeCouplingSums[i][1] / mass);
        }
    }
    // The forces change with the couplings; so does the contact energy, by what the new
    // couplings hold at once (not work done by the rod), which the energy budget takes in.
    const double before = m_diagnostics.totalEnergy();
    presentAccelerations();
    updateDiagnostics(0.0);
    m_diagnostics.energyBudget += m_diagnostics.totalEnergy() - before;
}

// Elastic (and stiffness-proportional damping) forces at x, v into m_elastic, world frame, and
// the elastic energy.
void Rod::elasticForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v, double beta) {
    switch (m_settings->warping()) {
        case Warping::PerElement: elasticForcesPerElement(x, v, beta); return;
        case Warping::PerVertex: elasticForcesPerVertex(x, v, beta); return;
        case Warping::None: break;
    }
    // The paper's linear model: f = -K (x - x0), in the placement's rest frame.
    const size_t n = x.size();
    const cga::Rotor toRest = inverse(m_placementRotor);
    for (size_t i = 0; i < n; ++i) {
        cga::Vec3 d = x[i] - m_restPositions[i];
        if (m_placementTurns) d = cga::apply(toRest, d);
        m_u.segment<3>(static_cast<Eigen::Index>(3 * i)) << d.x, d.y, d.z;
    }
    const BlockMatrix3& K = m_settings->stiffnessBlocks();
    if (beta > 0) {
        // K u and K v in one pass over K: the product is bound by K's memory traffic.
        m_v.resize(m_u.size());
        m_Kv.resize(m_u.size());
        for (size_t i = 0; i < n; ++i) {
            const cga::Vec3 w = m_placementTurns ? cga::apply(toRest, v[i]) : v[i];
            m_v.segment<3>(static_cast<Eigen::Index>(3 * i)) << w.x, w.y, w.z;
        }
        K.multiply2(m_u.data(), m_v.data(), m_Ku.data(), m_Kv.data());
    } else {
        K.multiply(m_u.data(), m_Ku.data());
    }
    m_diagnostics.elasticEnergy = 0.5 * m_u.dot(m_Ku);
    for (size_t i = 0; i < n; ++i) {
        const Eigen::Index r = static_cast<Eigen::Index>(3 * i);
        cga::Vec3 f{-m_Ku[r], -m_Ku[r + 1], -m_Ku[r + 2]};
        if (beta > 0) f = f - beta * cga::Vec3{m_Kv[r], m_Kv[r + 1], m_Kv[r + 2]};
        m_elastic[i] = m_placementTurns ? cga::apply(m_placementRotor, f) : f;
    }
}

namespace {

cga::Vec3 timesTransposed(const std::array<double, 9>& m, const cga::Vec3& x) {  // m^T x
    return {m[0] * x.x + m[3] * x.y + m[6] * x.z, m[1] * x.x + m[4] * x.y + m[7] * x.z,
            m[2] * x.x + m[5] * x.y + m[8] * x.z};
}

// The rotation extraction of one step: warm-started, so a few Newton iterations at most.
constexpr int kRotationIterations = 8;

}  // namespace

// Corotational elements: f_e = -R_e Ke (R_e^T (x - x_0) - (X - X_0)), offsets from the element's
// first node, R_e the rotation of the deformation gradient F = sum_a x_a (dN_a/dX)^T at the
// centroid. The forces of an element sum to zero (Ke's rows do).
void Rod::elasticForcesPerElement(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v, double beta) {
    const TetMesh& mesh = m_settings->mesh();
    const int k = mesh.nodesPerElement(), k3 = 3 * k;
    const double* KeAll = m_settings->elementStiffness().data();
    const double* GAll = m_settings->elementGradients().data();
    std::fill(m_elastic.begin(), m_elastic.end(), cga::Vec3{});
    const bool linear = mesh.order == ElementOrder::Linear;
    const Material& mat = m_settings->material();
    const double nu = mat.poissonRatio(), E = mat.youngsModulus();
    const double lambda = E * nu / ((1 + nu) * (1 - 2 * nu)), mu = E / (2 * (1 + nu));
    double energy = 0;
    double u[30], w[30], y[30], yu[30], turned[30];
    for (int e = 0; e < mesh.elementCount(); ++e) {
        const TetNodes& el = mesh.elements[static_cast<size_t>(e)];
        const double* G = GAll + static_cast<size_t>(e) * static_cast<size_t>(k3);
        std::array<double, 9> F{};
        for (int a = 0; a < k; ++a) {
            const cga::Vec3& xa = x[static_cast<size_t>(el[static_cast<size_t>(a)])];
            for (int j = 0; j < 3; ++j) {
                F[static_cast<size_t>(j)] += xa.x * G[3 * a + j];
                F[static_cast<size_t>(3 + j)] += xa.y * G[3 * a + j];
                F[static_cast<size_t>(6 + j)] += xa.z * G[3 * a + j];
            }
        }
        cga::Rotor& R = m_rotors[static_cast<size_t>(e)];
        R = cga::polarRotor(F, R, kRotationIterations);
        std::array<double, 9>& Rm = m_rotationMatrices[static_cast<size_t>(e)];
        Rm = cga::toMatrix(R);
        if (linear) {
            // Constant strain: Ke u is V B^T D B u, and B u in the element's frame is the strain
            // sym(R^T F) - I. So f_a = -V R sigma g_a, sigma = lambda tr(eps) I + 2 mu eps, at a
            // fraction of Ke's cost and memory. Stiffness damping from the strain rate alike.
            Eigen::Matrix3d Fe, Re;
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) {
                    Fe(r, c) = F[static_cast<size_t>(3 * r + c)];
                    Re(r, c) = Rm[static_cast<size_t>(3 * r + c)];
                }
            const Eigen::Matrix3d S = Re.transpose() * Fe;
            const Eigen::Matrix3d eps = 0.5 * (S + S.transpose()) - Eigen::Matrix3d::Identity();
            Eigen::Matrix3d sigma = (lambda * eps.trace()) * Eigen::Matrix3d::Identity() + (2 * mu) * eps;
            const double V = m_settings->elementVolumes()[static_cast<size_t>(e)];
            energy += 0.5 * V * (sigma.array() * eps.array()).sum();
            if (beta > 0) {
                Eigen::Matrix3d Fdot = Eigen::Matrix3d::Zero();
                for (int a = 0; a < 4; ++a) {
                    const cga::Vec3& va = v[static_cast<size_t>(el[static_cast<size_t>(a)])];
                    Fdot += Eigen::Vector3d(va.x, va.y, va.z) * Eigen::RowVector3d(G[3 * a], G[3 * a + 1], G[3 * a + 2]);
                }
                const Eigen::Matrix3d Sd = Re.transpose() * Fdot;
                const Eigen::Matrix3d rate = 0.5 * (Sd + Sd.transpose());
                sigma += beta * ((lambda * rate.trace()) * Eigen::Matrix3d::Identity() + (2 * mu) * rate);
            }
            const Eigen::Matrix3d P = V * (Re * sigma);  // f_a = -P g_a
            for (int a = 0; a < 4; ++a) {
                const Eigen::Vector3d fa = P * Eigen::Vector3d(G[3 * a], G[3 * a + 1], G[3 * a + 2]);
                cga::Vec3& f = m_elastic[static_cast<size_t>(el[static_cast<size_t>(a)])];
                f = f - cga::Vec3{fa.x(), fa.y(), fa.z()};
            }
            continue;
        }
        const cga::Vec3 x0 = x[static_cast<size_t>(el[0])], X0 = mesh.nodes[static_cast<size_t>(el[0])];
        for (int a = 0; a < k; ++a) {
            const size_t na = static_cast<size_t>(el[static_cast<size_t>(a)]);
            const cga::Vec3 t = timesTransposed(Rm, x[na] - x0);
            const cga::Vec3 d = t - (mesh.nodes[na] - X0);
            turned[3 * a] = t.x;
            turned[3 * a + 1] = t.y;
            turned[3 * a + 2] = t.z;
            u[3 * a] = d.x;
            u[3 * a + 1] = d.y;
            u[3 * a + 2] = d.z;
            const cga::Vec3 dv = beta > 0 ? timesTransposed(Rm, v[na]) : cga::Vec3{};
            w[3 * a] = d.x + beta * dv.x;
            w[3 * a + 1] = d.y + beta * dv.y;
            w[3 * a + 2] = d.z + beta * dv.z;
        }
        const double* Ke = KeAll + static_cast<size_t>(e) * static_cast<size_t>(k3 * k3);
        double eu = 0;
        for (int r = 0; r < k3; ++r) {
            const double* row = Ke + r * k3;
            double sw = 0, su = 0;
            for (int c = 0; c < k3; ++c) {
                sw += row[c] * w[c];
                su += row[c] * u[c];
            }
            y[r] = sw;
            yu[r] = su;
            eu += u[r] * su;
        }
        energy += 0.5 * eu;
        // The rotation's share of the gradient. R is the polar rotation of the centroid's F,
        // which the quadratic field's strains elsewhere do not make stationary, so the energy
        // 1/2 u^T Ke u changes with R too: with tau = sum_a (Ke u)_a x t_a (t_a = R^T (x_a - x_0))
        // and H = tr(S) I - S (S = R^T F), the polar decomposition's derivative gives
        // f_b += -R (H^-1 tau) x g_b. Without it the forces are not a gradient: an undamped rod
        // turned far gains energy, and angular momentum is not kept (linear elements need no
        // such term: their constant strain makes it vanish).
        cga::Vec3 tau{0, 0, 0};
        for (int a = 0; a < k; ++a)
            tau = tau + cga::cross({yu[3 * a], yu[3 * a + 1], yu[3 * a + 2]}, {turned[3 * a], turned[3 * a + 1], turned[3 * a + 2]});
        Eigen::Matrix3d Fe, Re;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                Fe(i, j) = F[static_cast<size_t>(3 * i + j)];
                Re(i, j) = Rm[static_cast<size_t>(3 * i + j)];
            }
        Eigen::Matrix3d S = Re.transpose() * Fe;
        S = 0.5 * (S + S.transpose()).eval();
        const Eigen::Matrix3d H = S.trace() * Eigen::Matrix3d::Identity() - S;
        cga::Vec3 q{0, 0, 0};
        if (H.determinant() > 1e-12 * std::pow(std::abs(S.trace()), 3)) {  // not for a collapsed element
            const Eigen::Vector3d sol = H.ldlt().solve(Eigen::Vector3d(tau.x, tau.y, tau.z));
            q = {sol.x(), sol.y(), sol.z()};
        }
        for (int a = 0; a < k; ++a) {
            cga::Vec3& f = m_elastic[static_cast<size_t>(el[static_cast<size_t>(a)])];
            const cga::Vec3 turn = cga::cross(q, {G[3 * a], G[3 * a + 1], G[3 * a + 2]});
            f = f - times(Rm, cga::Vec3{y[3 * a], y[3 * a + 1], y[3 * a + 2]} + turn);
        }
    }
    m_diagnostics.elasticEnergy = energy;
}

// Per-vertex warping (Mueller et al. 2002): node i's rotation R_i is the best fit of its rest
// offsets to its neighbours onto the deformed ones, and turns its row of K:
// f_i = -R_i sum_j K_ij (R_i^T (x_j - x_i) - (X_j - X_i)).
void Rod::elasticForcesPerVertex(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v, double beta) {
    const TetMesh& mesh = m_settings->mesh();
    const BlockMatrix3& K = m_settings->stiffnessBlocks();
    const std::vector<int>& start = K.rowStart();
    const std::vector<int>& cols = K.columns();
    const double* blocks = K.values().data();
    const size_t n = x.size();
    // Per-vertex warping has no exact potential. Its energy is reported as the linear model's in
    // the rod's best-fit frame (displacements about the centroids, turned back by the rotation
    // that best maps the rest shape onto the present one): never negative, zero for rigid
    // motions, the linear energy for small rotations.
    cga::Vec3 c{0, 0, 0}, C{0, 0, 0};
    for (size_t i = 0; i < n; ++i) {
        c = c + x[i];
        C = C + mesh.nodes[i];
    }
    c = (1.0 / static_cast<double>(n)) * c;
    C = (1.0 / static_cast<double>(n)) * C;
    std::array<double, 9> fit{};
    for (size_t i = 0; i < n; ++i) {
        const cga::Vec3 d = x[i] - c, D = mesh.nodes[i] - C;
        fit[0] += d.x * D.x, fit[1] += d.x * D.y, fit[2] += d.x * D.z;
        fit[3] += d.y * D.x, fit[4] += d.y * D.y, fit[5] += d.y * D.z;
        fit[6] += d.z * D.x, fit[7] += d.z * D.y, fit[8] += d.z * D.z;
    }
    m_bestFit = cga::polarRotor(fit, m_bestFit, kRotationIterations);
    const std::array<double, 9> Fm = cga::toMatrix(m_bestFit);
    for (size_t i = 0; i < n; ++i) {
        const cga::Vec3 d = timesTransposed(Fm, x[i] - c) - (mesh.nodes[i] - C);
        m_u.segment<3>(static_cast<Eigen::Index>(3 * i)) << d.x, d.y, d.z;
    }
    K.multiply(m_u.data(), m_Ku.data());
    m_diagnostics.elasticEnergy = 0.5 * m_u.dot(m_Ku);
    for (size_t i = 0; i < n; ++i) {
        std::array<double, 9> A{};
        for (int b = start[i]; b < start[i + 1]; ++b) {
            const size_t j = static_cast<size_t>(cols[static_cast<size_t>(b)]);
            const cga::Vec3 d = x[j] - x[i], D = mesh.nodes[j] - mesh.nodes[i];
            A[0] += d.x * D.x, A[1] += d.x * D.y, A[2] += d.x * D.z;
            A[3] += d.y * D.x, A[4] += d.y * D.y, A[5] += d.y * D.z;
            A[6] += d.z * D.x, A[7] += d.z * D.y, A[8] += d.z * D.z;
        }
        cga::Rotor& R = m_rotors[i];
        R = cga::polarRotor(A, R, kRotationIterations);
        std::array<double, 9>& Rm = m_rotationMatrices[i];
        Rm = cga::toMatrix(R);
        cga::Vec3 y{0, 0, 0};
        for (int b = start[i]; b < start[i + 1]; ++b) {
            const size_t j = static_cast<size_t>(cols[static_cast<size_t>(b)]);
            cga::Vec3 d = timesTransposed(Rm, x[j] - x[i]) - (mesh.nodes[j] - mesh.nodes[i]);
            if (beta > 0) d = d + beta * timesTransposed(Rm, v[j]);
            const double* B = blocks + 9 * b;
            y = y + cga::Vec3{B[0] * d.x + B[1] * d.y + B[2] * d.z, B[3] * d.x + B[4] * d.y + B[5] * d.z,
                              B[6] * d.x + B[7] * d.y + B[8] * d.z};
        }
        m_elastic[i] = -1.0 * times(Rm, y);
    }
}

// K_R = R K R^T of this state's rotations, in K's block structure: per element
// sum_e R_e Ke R_e^T, per vertex R_i K_ij R_j^T (symmetric; the per-vertex forces turn rows
// only, so this is their Jacobian up to that asymmetry).
void Rod::assembleWarpedStiffness() {
    const BlockMatrix3& K = m_settings->stiffnessBlocks();
    m_warpedValues.assign(K.values().size(), 0.0);
    auto addTurned = [&](double* out, const std::array<double, 9>& Ra, const double* B, const std::array<double, 9>& Rb,
                         bool transposedB) {
        double T[9];  // B Rb^T
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
                double t = 0;
                for (int q = 0; q < 3; ++q) t += (transposedB ? B[3 * q + r] : B[3 * r + q]) * Rb[static_cast<size_t>(3 * c + q)];
                T[3 * r + c] = t;
            }
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
                double t = 0;
                for (int q = 0; q < 3; ++q) t += Ra[static_cast<size_t>(3 * r + q)] * T[3 * q + c];
                out[3 * r + c] += t;
            }
    };
    if (m_settings->warping() == Warping::PerElement) {
        const TetMesh& mesh = m_settings->mesh();
        const int k = mesh.nodesPerElement(), k3 = 3 * k;
        for (int e = 0; e < mesh.elementCount(); ++e) {
            const double* Ke = m_settings->elementStiffness().data() + static_cast<size_t>(e) * static_cast<size_t>(k3 * k3);
            const int* blocks = m_settings->elementBlocks().data() + static_cast<size_t>(e) * static_cast<size_t>(k * k);
            const std::array<double, 9>& Rm = m_rotationMatrices[static_cast<size_t>(e)];
            for (int a = 0; a < k; ++a)
                for (int b = 0; b < k; ++b) {
                    double B[9];
                    for (int r = 0; r < 3; ++r)
                        for (int c = 0; c < 3; ++c) B[3 * r + c] = Ke[(3 * a + r) * k3 + 3 * b + c];
                    addTurned(m_warpedValues.data() + 9 * blocks[a * k + b], Rm, B, Rm, false);
                }
        }
    } else {
        const std::vector<int>& start = K.rowStart();
        const std::vector<int>& cols = K.columns();
        for (size_t i = 0; i + 1 < start.size(); ++i)
            for (int b = start[i]; b < start[i + 1]; ++b)
                addTurned(m_warpedValues.data() + 9 * b, m_rotationMatrices[i], K.values().data() + 9 * b,
                          m_rotationMatrices[static_cast<size_t>(cols[static_cast<size_t>(b)])], false);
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

// Forces and body accelerations of the present state, for the next explicit step's first kick.
void Rod::presentAccelerations() {
    m_evalAhead = 0;
    computeForces(m_positions, m_velocities, m_forces, false);
    for (int i : m_freeNodes)
        bodyAcceleration(i, m_forces[static_cast<size_t>(i)], m_twists[static_cast<size_t>(i)],
                         m_accelerations[static_cast<size_t>(i)]);
    m_accelerationsValid = true;
}

void Rod::stepExplicit(double dt, bool verlet) {
    if (!m_accelerationsValid) presentAccelerations();
    // Verlet: eq. (16) half step of the twist; explicit IC: eq. (10), the full step.
    const double kick = verlet ? 0.5 * dt : dt;
    kickCouplings(kick);
    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        m_twists[k] = m_twists[k] + kick * m_accelerations[k];
        m_screws[k] = m_screws[k] * cga::exp(0.5 * dt * m_twists[k]);  // eqs. (11), (17)
    }
    advanceDrives(m_time + dt, dt);
    refreshPositions();
    m_evalAhead = dt;  // the coupled bodies advance after this step
    computeForces(m_positions, m_velocities, m_forces, true);
    m_evalAhead = 0;
    for (int i : m_freeNodes)
        bodyAcceleration(i, m_forces[static_cast<size_t>(i)], m_twists[static_cast<size_t>(i)],
                         m_accelerations[static_cast<size_t>(i)]);
    if (verlet) {
        kickCouplings(0.5 * dt);
        for (int i : m_freeNodes) {  // eq. (18)
            const size_t k = static_cast<size_t>(i);
            m_twists[k] = m_twists[k] + (0.5 * dt) * m_accelerations[k];
        }
        refreshVelocities();
    }
}

// The pattern of A = a M + b K over the free DOFs (K's pattern), and where each entry of K's
// blocks and each mass diagonal lands in A's values.
void Rod::buildSystemPattern() {
    const BlockMatrix3& K = m_settings->stiffnessBlocks();
    const std::vector<int>& start = K.rowStart();
    const std::vector<int>& cols = K.columns();
    const Eigen::Index nFree = static_cast<Eigen::Index>(3 * m_freeNodes.size());
    // Every entry of every block between two free nodes: f(block entry, row, column in A).
    auto forFreeEntries = [&](const auto& f) {
        for (size_t i = 0; i + 1 < start.size(); ++i) {
            const int fr = m_freeDof[i];
            if (fr < 0) continue;
            for (int b = start[i]; b < start[i + 1]; ++b) {
                const int fc = m_freeDof[static_cast<size_t>(cols[static_cast<size_t>(b)])];
                if (fc < 0) continue;
                for (int r = 0; r < 3; ++r)
                    for (int c = 0; c < 3; ++c) f(static_cast<size_t>(9 * b + 3 * r + c), fr + r, fc + c);
            }
        }
    };
    std::vector<Eigen::Triplet<double>> t;
    forFreeEntries([&](size_t, int row, int col) { t.emplace_back(row, col, 1.0); });
    m_system.resize(nFree, nFree);
    m_system.setFromTriplets(t.begin(), t.end());
    m_system.makeCompressed();
    m_systemIndex.assign(K.values().size(), -1);
    forFreeEntries([&](size_t entry, int row, int col) {
        m_systemIndex[entry] = static_cast<int>(&m_system.coeffRef(row, col) - m_system.valuePtr());
    });
    m_systemDiagonal.resize(static_cast<size_t>(nFree));
    for (Eigen::Index d = 0; d < nFree; ++d)
        m_systemDiagonal[static_cast<size_t>(d)] = static_cast<int>(&m_system.coeffRef(d, d) - m_system.valuePtr());
    m_patternValid = true;
    m_analysed = false;
}

// A = massFactor M + stiffnessFactor K over the free DOFs, K warped when the rod is.
void Rod::fillSystem(double massFactor, double stiffnessFactor) {
    if (!m_patternValid) buildSystemPattern();
    const bool warped = m_settings->warping() != Warping::None;
    const std::vector<double>& values = warped ? m_warpedValues : m_settings->stiffnessBlocks().values();
    double* a = m_system.valuePtr();
    std::fill(a, a + m_system.nonZeros(), 0.0);
    for (size_t k = 0; k < values.size(); ++k)
        if (m_systemIndex[k] >= 0) a[m_systemIndex[k]] += stiffnessFactor * values[k];
    const auto& masses = m_settings->masses();
    for (int i : m_freeNodes)
        for (int r = 0; r < 3; ++r)
            a[m_systemDiagonal[static_cast<size_t>(m_freeDof[static_cast<size_t>(i)] + r)]] += massFactor * masses[static_cast<size_t>(i)];
}

// Linearised backward Euler: with f(x+) = f(x) - K (x+ - x) (K warped by this step's rotations),
//   ((1 + dt alpha) M + (dt^2 + dt beta) K_ff) v+_f = M v_f + dt (f_f - K_fk (dx_k + beta v+_k)),
// f without Rayleigh damping. Unwarped, A is constant and factorised once; warped, it changes
// every step and is solved as setWarpedSolver says.
void Rod::stepImplicit(double dt) {
    const auto& masses = m_settings->masses();
    const Material& mat = m_settings->material();
    const double alpha = mat.rayleighAlpha(), beta = mat.rayleighBeta();
    const bool warped = m_settings->warping() != Warping::None;
    const BlockMatrix3& K = m_settings->stiffnessBlocks();
    const Eigen::Index nFree = static_cast<Eigen::Index>(3 * m_freeNodes.size());

    const std::vector<cga::Vec3> x0 = m_positions, v0 = m_velocities;
    m_evalAhead = 0;
    computeForces(x0, v0, m_forces, true, false);  // and this state's rotations
    kickCouplings(dt);
    if (warped) assembleWarpedStiffness();

    // The solve's frame: K's rest frame for the unwarped model (turned by the placement), the
    // world for the warped one (its K_R is in the world already).
    const bool turnFrame = !warped && m_placementTurns;
    const cga::Rotor toFrame = inverse(m_placementRotor);

    advanceDrives(m_time + dt, dt);
    refreshPositions();
    Eigen::VectorXd z = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(3 * m_screws.size())), Kz(z.size());
    bool anyDriven = false;
    for (size_t i = 0; i < m_screws.size(); ++i) {
        if (!m_fixed[i]) continue;
        cga::Vec3 d = (m_positions[i] - x0[i]) + beta * m_velocities[i];
        if (turnFrame) d = cga::apply(toFrame, d);
        z.segment<3>(static_cast<Eigen::Index>(3 * i)) << d.x, d.y, d.z;
        anyDriven = anyDriven || cga::dot(d, d) > 0;
    }
    if (anyDriven) {
        K.multiply(z.data(), Kz.data(), warped ? m_warpedValues.data() : nullptr);
    } else {
        Kz.setZero();
    }
    Eigen::VectorXd rhs(nFree);
    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        cga::Vec3 b = masses[k] * v0[k] + dt * m_forces[k];
        if (turnFrame) b = cga::apply(toFrame, b);
        const Eigen::Index r = m_freeDof[k], q = static_cast<Eigen::Index>(3 * k);
        rhs.segment<3>(r) << b.x - dt * Kz[q], b.y - dt * Kz[q + 1], b.z - dt * Kz[q + 2];
    }

    const double massFactor = 1.0 + dt * alpha, stiffnessFactor = dt * dt + dt * beta;
    Eigen::VectorXd vNext;
    if (!warped) {
        if (!m_solverValid || dt != m_solverDt) {
            fillSystem(massFactor, stiffnessFactor);
            m_solver.compute(m_system);
            if (m_solver.info() != Eigen::Success) throw std::domain_error("the implicit system could not be factorised");
            m_solverDt = dt;
            m_solverValid = true;
        }
        vNext = m_solver.solve(rhs);
    } else {
        fillSystem(massFactor, stiffnessFactor);
        auto refactorise = [&] {
            if (!m_analysed) {
                m_solver.analyzePattern(m_system);
                m_analysed = true;
            }
            m_solver.factorize(m_system);
            if (m_solver.info() != Eigen::Success) throw std::domain_error("the implicit system could not be factorised");
            return Eigen::VectorXd(m_solver.solve(rhs));
        };
        if (m_warpedSolver == WarpedSolver::Refactorize) {
            vNext = refactorise();
        } else {
            if (m_lastSolution.size() != nFree) {
                m_lastSolution.resize(nFree);
                for (int i : m_freeNodes)
                    m_lastSolution.segment<3>(m_freeDof[static_cast<size_t>(i)])
                        << v0[static_cast<size_t>(i)].x, v0[static_cast<size_t>(i)].y, v0[static_cast<size_t>(i)].z;
            }
            m_cg.setTolerance(1e-10);
            m_cg.setMaxIterations(std::max<Eigen::Index>(100, nFree));
            m_cg.compute(m_system);
            vNext = m_cg.solveWithGuess(rhs, m_lastSolution);
            // A step long against the rod's fastest modes makes the system ill-conditioned for
            // Jacobi-preconditioned CG: this step is then solved directly.
            if (m_cg.info() != Eigen::Success) vNext = refactorise();
        }
        m_lastSolution = vNext;
    }

    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        cga::Vec3 v{vNext[m_freeDof[k]], vNext[m_freeDof[k] + 1], vNext[m_freeDof[k] + 2]};
        if (turnFrame) v = cga::apply(m_placementRotor, v);
        const cga::Rotor Rinv = inverse(cga::rotorPart(m_screws[k]));
        cga::Vec3 omega = cga::angular(m_twists[k]);
        if (m_hasExternalWrenches) omega = omega + dt * turn(Rinv, m_externalTorques[k]);
        m_twists[k] = cga::twist(omega, turn(Rinv, v));
        m_screws[k] = m_screws[k] * cga::exp(0.5 * dt * m_twists[k]);  // eq. (11) with T(t + dt)
    }
    refreshPositions();
    m_evalAhead = dt;
    computeForces(m_positions, m_velocities, m_forces, false);  // energies of the new state
    m_evalAhead = 0;
}

StaticReport Rod::solveStatic(int maxIterations, double tolerance) {
    if (m_freeNodes.size() == m_screws.size())
        throw std::domain_error("Rod::solveStatic: no node is pinned or driven, a free rod has no equilibrium");
    // Nothing half-done: a failed solve leaves the rod as it was.
    const std::vector<cga::Motor> screws = m_screws;
    const std::vector<cga::Twist> twists = m_twists;
    try {
        return solveStaticFrom(maxIterations, tolerance);
    } catch (const std::exception& e) {
        m_screws = screws;
        m_twists = twists;
        refreshPositions();
        markConstraintsChanged();
        throw std::domain_error(std::string(e.what()) + " (Rod::solveStatic: the rod is left as it was)");
    }
}

StaticReport Rod::solveStaticFrom(int maxIterations, double tolerance) {
    StaticReport report;
    const bool warped = m_settings->warping() != Warping::None;
    const bool turnFrame = !warped && m_placementTurns;
    const cga::Rotor toFrame = inverse(m_placementRotor);
    for (int i : m_freeNodes) m_twists[static_cast<size_t>(i)] = cga::Twist{};
    refreshVelocities();
    // Residual: the forces on the free nodes; the line search uses their 2-norm, the test for
    // convergence the largest (kept in `largest`).
    double largest = 0;
    auto residual = [&] {
        computeForces(m_positions, m_velocities, m_forces, false, false);
        double sum = 0;
        largest = 0;
        for (int i : m_freeNodes) {
            const double f2 = cga::dot(m_forces[static_cast<size_t>(i)], m_forces[static_cast<size_t>(i)]);
            sum += f2;
            largest = std::max(largest, f2);
        }
        largest = std::sqrt(largest);
        return std::sqrt(sum);
    };
    double scale = 0;
    const auto& masses = m_settings->masses();
    for (int i : m_freeNodes)
        scale = std::max(scale, cga::norm(masses[static_cast<size_t>(i)] * m_gravity + m_externalForces[static_cast<size_t>(i)]));
    double r = residual();
    if (scale == 0) scale = std::max(largest, 1e-300);
    const Eigen::Index nFree = static_cast<Eigen::Index>(3 * m_freeNodes.size());
    // The iteration also ends at round-off: an update below 1e-10 of the rod's size.
    double size = 0;
    for (size_t i = 1; i < m_restPositions.size(); ++i) size = std::max(size, cga::norm(m_restPositions[i] - m_restPositions[0]));
    bool settled = false;
    // Newton-like steps x <- x + K_ff^-1 f(x) with the (warped) stiffness but without the
    // geometric stiffness, so they converge only linearly under large rotations: sped up by
    // Anderson acceleration over the last few iterates, and halved while they would raise the
    // largest residual force. A warped K_R is refactorised every third iteration: it changes
    // little from one to the next, and a factorisation costs far more than an iteration.
    constexpr int kDepth = 5;
    std::vector<Eigen::VectorXd> dX, dG;  // differences of iterates and of their updates
    Eigen::VectorXd xPrev, gPrev;
    auto freePositions = [&] {
        Eigen::VectorXd p(nFree);
        for (int i : m_freeNodes) {
            cga::Vec3 x = m_positions[static_cast<size_t>(i)];
            if (turnFrame) x = cga::apply(toFrame, x);
            p.segment<3>(m_freeDof[static_cast<size_t>(i)]) << x.x, x.y, x.z;
        }
        return p;
    };
    auto moveTo = [&](const std::vector<cga::Motor>& from, const Eigen::VectorXd& p) {
        m_screws = from;
        refreshPositions();
        for (int i : m_freeNodes) {
            cga::Vec3 x{p[m_freeDof[static_cast<size_t>(i)]], p[m_freeDof[static_cast<size_t>(i)] + 1],
                        p[m_freeDof[static_cast<size_t>(i)] + 2]};
            if (turnFrame) x = cga::apply(m_placementRotor, x);
            m_screws[static_cast<size_t>(i)] =
                cga::toMotor(cga::translator(x - m_positions[static_cast<size_t>(i)])) * m_screws[static_cast<size_t>(i)];
        }
        refreshPositions();
        residual();
        return largest;
    };
    bool factorised = false;
    for (report.iterations = 0; report.iterations < maxIterations && largest > tolerance * scale && !settled;
         ++report.iterations) {
        if (!factorised || (warped && report.iterations % 3 == 0)) {
            if (warped) assembleWarpedStiffness();
            fillSystem(0.0, 1.0);
            m_solver.compute(m_system);
            if (m_solver.info() != Eigen::Success) throw std::domain_error("Rod::solveStatic: the stiffness is singular");
            factorised = true;
        }
        Eigen::VectorXd f(nFree);
        for (int i : m_freeNodes) {
            cga::Vec3 b = m_forces[static_cast<size_t>(i)];
            if (turnFrame) b = cga::apply(toFrame, b);
            f.segment<3>(m_freeDof[static_cast<size_t>(i)]) << b.x, b.y, b.z;
        }
        const Eigen::VectorXd g = m_solver.solve(f);
        const Eigen::VectorXd x = freePositions();
        settled = g.cwiseAbs().maxCoeff() < 1e-10 * size;
        const std::vector<cga::Motor> before = m_screws;
        const double worst = largest;
        bool accepted = false;
        if (xPrev.size()) {
            dX.push_back(x - xPrev);
            dG.push_back(g - gPrev);
            if (static_cast<int>(dX.size()) > kDepth) {
                dX.erase(dX.begin());
                dG.erase(dG.begin());
            }
            // Anderson: x + g - (dX + dG) gamma, gamma = argmin |g - dG gamma|.
            Eigen::MatrixXd G(nFree, static_cast<Eigen::Index>(dG.size()));
            for (size_t k = 0; k < dG.size(); ++k) G.col(static_cast<Eigen::Index>(k)) = dG[k];
            const Eigen::VectorXd gamma = G.colPivHouseholderQr().solve(g);
            Eigen::VectorXd next = x + g;
            for (size_t k = 0; k < dG.size(); ++k) next -= gamma[static_cast<Eigen::Index>(k)] * (dX[k] + dG[k]);
            accepted = moveTo(before, next) < worst;
        }
        xPrev = x;
        gPrev = g;
        if (!accepted) {
            // The plain step, halved while the largest residual grows; if none lowers it, the
            // shortest is taken all the same (a rod turning far must pass through worse states).
            dX.clear();
            dG.clear();
            double step = 1.0;
            for (int tries = 0; tries < 8 && !accepted; ++tries, step *= 0.5) accepted = moveTo(before, x + step * g) < worst;
        }
        r = largest;
        if (!std::isfinite(r) || !std::isfinite(x.sum() + g.sum())) throw std::domain_error("Rod::solveStatic: the iteration diverged");
    }
    report.residual = largest;
    report.converged = largest <= tolerance * scale || settled;
    markConstraintsChanged();
    return report;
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
    loadPower += m_couplingPower;  // what moving bodies do on the rod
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
