// The Cosserat rod's construction, state, energies and momenta, and the paper's explicit steps
// (eqs. 10-18) with eq. (13)'s generalized mass (cosserat.h).
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "cosserat_internal.h"

namespace cgarods {

using detail::Mat6;
using detail::Vec6;

namespace {

void positive(double v, const char* what) {
    if (std::isfinite(v) && v > 0) return;
    std::ostringstream msg;
    msg << what << " must be finite and > 0, got " << v;
    throw std::invalid_argument(msg.str());
}

void finite(const cga::Vec3& v, const char* what) {
    if (!cga::isFinite(v)) throw std::invalid_argument(std::string(what) + " must be finite");
}

}  // namespace

CosseratSection CosseratSection::circle(double diameter) {
    positive(diameter, "CosseratSection::circle: diameter");
    return {true, diameter, diameter};
}

CosseratSection CosseratSection::rectangle(double width, double height) {
    positive(width, "CosseratSection::rectangle: width");
    positive(height, "CosseratSection::rectangle: height");
    return {false, width, height};
}

double CosseratSection::area() const { return m_circle ? M_PI * m_width * m_width / 4 : m_width * m_height; }
double CosseratSection::inertiaY() const {
    return m_circle ? M_PI * std::pow(m_width, 4) / 64 : m_width * std::pow(m_height, 3) / 12;
}
double CosseratSection::inertiaZ() const {
    return m_circle ? M_PI * std::pow(m_width, 4) / 64 : m_height * std::pow(m_width, 3) / 12;
}
double CosseratSection::torsionConstant() const {
    if (m_circle) return M_PI * std::pow(m_width, 4) / 32;
    const double a = std::max(m_width, m_height), b = std::min(m_width, m_height);
    return a * b * b * b * (1.0 / 3 - 0.21 * (b / a) * (1 - std::pow(b / a, 4) / 12));
}
double CosseratSection::shearCoefficient(double nu) const {
    return m_circle ? 6 * (1 + nu) / (7 + 6 * nu) : 10 * (1 + nu) / (12 + 11 * nu);
}

CosseratRod::CosseratRod(const CosseratSettings& settings, const cga::Motor& placement) : m_settings(settings) {
    positive(settings.length, "CosseratSettings.length");
    if (settings.segments < 1)
        throw std::invalid_argument("CosseratSettings.segments must be >= 1, got " + std::to_string(settings.segments));
    if (!(settings.newtonTolerance > 0 && settings.newtonTolerance <= 1e-2))
        throw std::invalid_argument("CosseratSettings.newtonTolerance must be in (0, 0.01], got " +
                                    std::to_string(settings.newtonTolerance));
    if (!cga::isFinite(placement)) throw std::invalid_argument("CosseratRod: placement must be finite");
    const int n = settings.segments + 1;
    m_length = settings.length / settings.segments;
    const CosseratSection& sec = settings.section;
    const Material& mat = settings.material;
    const double E = mat.youngsModulus(), G = mat.shearModulus(), A = sec.area();
    const double ks = sec.shearCoefficient(mat.poissonRatio());
    m_stiffness = {G * sec.torsionConstant(), E * sec.inertiaY(), E * sec.inertiaZ(), E * A, ks * G * A, ks * G * A};
    const cga::Motor start = cga::normalised(placement);
    for (int i = 0; i < n; ++i) {
        // Node i at x = i l along the placement's +x, each frame the placement's.
        m_motors.push_back(start * cga::toMotor(cga::translator({i * m_length, 0, 0})));
        // Lumped: a segment's mass and rotational inertia rho A l, rho l diag(I_y + I_z, I_y,
        // I_z), half to each of its nodes.
        const double share = (i == 0 || i == n - 1) ? 0.5 : 1.0;
        const double rl = mat.density() * share * m_length;
        m_mass.push_back(rl * A);
        m_inertia.push_back({rl * (sec.inertiaY() + sec.inertiaZ()), rl * sec.inertiaY(), rl * sec.inertiaZ()});
    }
    m_twists.assign(static_cast<size_t>(n), cga::Twist{});
    m_held.assign(static_cast<size_t>(n), 0);
    m_loadForces.assign(static_cast<size_t>(n), cga::Vec3{});
    m_loadTorques.assign(static_cast<size_t>(n), cga::Vec3{});
    for (int s = 0; s < n - 1; ++s) {
        const Vec6 xi = detail::logTwist(cga::reverse(m_motors[static_cast<size_t>(s)]) * m_motors[static_cast<size_t>(s + 1)]);
        std::array<double, 6> rest{};
        for (int k = 0; k < 6; ++k) rest[static_cast<size_t>(k)] = xi[k] / m_length;
        m_restStrain.push_back(rest);
    }
}

CosseratRod CosseratRod::between(const cga::Vec3& a, const cga::Vec3& b, CosseratSettings settings) {
    finite(a, "CosseratRod::between: a");
    finite(b, "CosseratRod::between: b");
    const cga::Vec3 d = b - a;
    const double length = cga::norm(d);
    if (!(length > 0)) throw std::invalid_argument("CosseratRod::between: a and b are the same point");
    settings.length = length;
    // The body frame's x along d, y horizontal: the turn of x onto d by the heading (about z)
    // and then the pitch (about the turned y).
    const cga::Vec3 x = (1.0 / length) * d;
    const double heading = std::atan2(x.y, x.x), pitch = std::atan2(-x.z, std::hypot(x.x, x.y));
    const cga::Motor yaw = cga::toMotor(cga::rotor({0, 0, 1}, heading));
    const cga::Motor tilt = cga::toMotor(cga::rotor({0, 1, 0}, pitch));
    return CosseratRod(settings, cga::toMotor(cga::translator(a)) * yaw * tilt);
}

std::vector<cga::Vec3> CosseratRod::positions() const {
    std::vector<cga::Vec3> x;
    for (const cga::Motor& M : m_motors) x.push_back(cga::location(M));
    return x;
}

namespace {
void checkNode(int node, int count, const char* fn) {
    if (node >= 0 && node < count) return;
    std::ostringstream msg;
    msg << "CosseratRod::" << fn << ": node " << node << " out of range [0, " << count - 1 << "]";
    throw std::invalid_argument(msg.str());
}
}  // namespace

void CosseratRod::setNode(int node, const cga::Motor& M, const cga::Twist& V) {
    checkNode(node, nodeCount(), "setNode");
    if (!cga::isFinite(M)) throw std::invalid_argument("CosseratRod::setNode: motor must be finite");
    const Vec6 p = detail::plucker(V);
    if (!p.allFinite()) throw std::invalid_argument("CosseratRod::setNode: twist must be finite");
    m_motors[static_cast<size_t>(node)] = cga::normalised(M);
    m_twists[static_cast<size_t>(node)] = V;
    Internals::forgetNewtonMatrix(*this);
}

namespace {
void forgetDrive(std::vector<CosseratRod::Internals::DriveList::value_type>& drives, int node) {
    drives.erase(std::remove_if(drives.begin(), drives.end(), [&](const auto& d) { return d.node == node; }), drives.end());
}
}  // namespace

void CosseratRod::clamp(int node) {
    checkNode(node, nodeCount(), "clamp");
    forgetDrive(m_drives, node);
    m_held[static_cast<size_t>(node)] = kAllHeld;
    m_twists[static_cast<size_t>(node)] = cga::Twist{};
    Internals::forgetNewtonMatrix(*this);
}

void CosseratRod::pin(int node) {
    checkNode(node, nodeCount(), "pin");
    forgetDrive(m_drives, node);
    m_held[static_cast<size_t>(node)] = kPinned;
    Internals::forgetNewtonMatrix(*this);
    cga::Twist& T = m_twists[static_cast<size_t>(node)];
    T = cga::twist(cga::angular(T), {0, 0, 0});
}

void CosseratRod::drive(int node, std::function<cga::Motor(double)> motion) {
    checkNode(node, nodeCount(), "drive");
    if (!motion) throw std::invalid_argument("CosseratRod::drive: the motion is empty");
    forgetDrive(m_drives, node);
    m_held[static_cast<size_t>(node)] = kAllHeld;
    m_drives.push_back({node, std::move(motion), m_time, m_motors[static_cast<size_t>(node)]});
    Internals::forgetNewtonMatrix(*this);
}

void CosseratRod::setLoad(const std::vector<int>& nodes, const cga::Vec3& force, const cga::Vec3& torque) {
    if (nodes.empty()) throw std::invalid_argument("CosseratRod::setLoad: the node set is empty");
    finite(force, "CosseratRod::setLoad: force");
    finite(torque, "CosseratRod::setLoad: torque");
    std::vector<char> seen(m_motors.size(), 0);
    for (int node : nodes) {
        checkNode(node, nodeCount(), "setLoad");
        if (seen[static_cast<size_t>(node)]++)
            throw std::invalid_argument("CosseratRod::setLoad: node " + std::to_string(node) + " is in the set twice");
    }
    const double share = 1.0 / static_cast<double>(nodes.size());
    for (int node : nodes) setNodeLoad(node, share * force, share * torque);
}

void CosseratRod::setGravity(const cga::Vec3& g) {
    finite(g, "CosseratRod::setGravity: g");
    if (g.x != m_gravity.x || g.y != m_gravity.y || g.z != m_gravity.z) Internals::forgetNewtonMatrix(*this);
    m_gravity = g;
}

void CosseratRod::applyImpulse(int node, const cga::Vec3& impulse) {
    checkNode(node, nodeCount(), "applyImpulse");
    finite(impulse, "CosseratRod::applyImpulse: impulse");
    const size_t i = static_cast<size_t>(node);
    // The body-frame change of the linear velocity, R^T J / m, its held components left.
    const cga::Rotor R = cga::rotorPart(m_motors[i]);
    const cga::Vec3 dv = (1.0 / m_mass[i]) * cga::apply(cga::Rotor{R.s, -R.e12, -R.e13, -R.e23}, impulse);
    cga::Vec3 v = cga::linear(m_twists[i]);
    const double change[3] = {dv.x, dv.y, dv.z};
    double* component[3] = {&v.x, &v.y, &v.z};
    for (int c = 0; c < 3; ++c)
        if (!(held(node) & (1 << (3 + c)))) *component[c] += change[c];
    m_twists[i] = cga::twist(cga::angular(m_twists[i]), v);
}

void CosseratRod::setNodeLoad(int node, const cga::Vec3& force, const cga::Vec3& torque) {
    checkNode(node, nodeCount(), "setNodeLoad");
    finite(force, "CosseratRod::setNodeLoad: force");
    finite(torque, "CosseratRod::setNodeLoad: torque");
    m_loadForces[static_cast<size_t>(node)] = force;
    m_loadTorques[static_cast<size_t>(node)] = torque;
    Internals::forgetNewtonMatrix(*this);
}

double CosseratRod::elasticEnergy() const {
    std::vector<Vec6> V(m_twists.size(), Vec6::Zero()), W;
    return Internals::wrenches(*this, m_motors, V, W, false);
}

double CosseratRod::kineticEnergy() const {
    double e = 0;
    for (int i = 0; i < nodeCount(); ++i) {
        const Vec6 V = detail::plucker(m_twists[static_cast<size_t>(i)]);
        e += 0.5 * V.dot(Internals::mass(*this, i) * V);
    }
    return e;
}

cga::Vec3 CosseratRod::linearMomentum() const {
    cga::Vec3 p{0, 0, 0};
    for (size_t i = 0; i < m_motors.size(); ++i)
        p = p + m_mass[i] * cga::apply(cga::rotorPart(m_motors[i]), cga::linear(m_twists[i]));
    return p;
}

cga::Vec3 CosseratRod::angularMomentum() const {
    cga::Vec3 L{0, 0, 0};
    for (size_t i = 0; i < m_motors.size(); ++i) {
        const cga::Rotor R = cga::rotorPart(m_motors[i]);
        const cga::Vec3 w = cga::angular(m_twists[i]);
        const cga::Vec3 Iw{m_inertia[i][0] * w.x, m_inertia[i][1] * w.y, m_inertia[i][2] * w.z};
        const cga::Vec3 p = m_mass[i] * cga::apply(R, cga::linear(m_twists[i]));
        L = L + cga::apply(R, Iw) + cga::cross(cga::location(m_motors[i]), p);
    }
    return L;
}

std::array<double, 6> CosseratRod::strain(int segment) const {
    if (segment < 0 || segment >= segmentCount())
        throw std::invalid_argument("CosseratRod::strain: segment " + std::to_string(segment) + " out of range");
    const size_t s = static_cast<size_t>(segment);
    const Vec6 xi = detail::logTwist(cga::reverse(m_motors[s]) * m_motors[s + 1]);
    std::array<double, 6> e{};
    for (size_t k = 0; k < 6; ++k) e[k] = xi[static_cast<Eigen::Index>(k)] / m_length - m_restStrain[s][k];
    return e;
}

namespace {

// Body-frame accelerations, eq. (12) with eq. (13)'s M and the Newton-Euler terms of a turning
// frame: M dV/dt = W - (w x I w; m w x v), W less the mass damping alpha M V; at velocities U
// (the Newton-Euler and damping terms') with the wrenches W given.
void accelerations(const CosseratRod& rod, const std::vector<Vec6>& W, const std::vector<Vec6>& U,
                   std::vector<Vec6>& acc) {
    using In = CosseratRod::Internals;
    const double alpha = rod.settings().material.rayleighAlpha();
    acc.resize(U.size());
    for (int i = 0; i < rod.nodeCount(); ++i) {
        const size_t k = static_cast<size_t>(i);
        if (rod.isClamped(i)) {
            acc[k].setZero();
            continue;
        }
        const Mat6 m = In::mass(rod, i);
        acc[k] = m.diagonal().cwiseInverse().cwiseProduct(W[k] - In::gyroscopic(rod, i, U[k]) - alpha * (m * U[k]));
    }
}

[[noreturn]] void nonFinite(size_t node) {
    throw std::runtime_error("CosseratRod::step: the state became non-finite at node " + std::to_string(node) +
                             " (an explicit step above the rod's stable step?); the rod is left at the step's start");
}
}  // namespace

void CosseratRod::step(double dt, CosseratIntegrator integrator) { step(dt, integrator, nullptr); }

void CosseratRod::step(double dt, CosseratIntegrator integrator, CosseratCouplings& couplings) {
    step(dt, integrator, &couplings);
}

void CosseratRod::step(double dt, CosseratIntegrator integrator, CosseratCouplings* couplings) {
    positive(dt, "CosseratRod::step: dt");
    if (couplings && !couplings->empty()) {
        if (integrator != CosseratIntegrator::Implicit)
            throw std::invalid_argument("CosseratRod::step: contacts and holds need the implicit integrator");
        Internals::checkCouplings(*this, *couplings);
    }
    Internals::holdFor(*this, dt);
    std::vector<cga::Motor> M = m_motors;
    std::vector<cga::Twist> T = m_twists;
    if (integrator == CosseratIntegrator::Implicit) {
        const CosseratCouplings* active = couplings && !couplings->empty() ? couplings : nullptr;
        try {
            Internals::implicitStep(*this, dt, active, M, T);
        } catch (...) {
            Internals::forgetNewtonMatrix(*this);  // made at a failed step's iterates
            throw;
        }
        for (size_t i = 0; i < M.size(); ++i)
            if (!cga::isFinite(M[i]) || !detail::plucker(T[i]).allFinite()) nonFinite(i);
        if (active) Internals::couplingResults(*this, *couplings, dt, m_motors, M);
    } else {
        // The paper's steps on the free nodes: eqs. (10), (11) (the twist kicked first, as the
        // tetrahedral rod's: symplectic) and (16)-(18).
        const bool verlet = integrator == CosseratIntegrator::Verlet;
        std::vector<Vec6> V(T.size()), W, acc;
        for (size_t i = 0; i < T.size(); ++i) V[i] = detail::plucker(T[i]);
        Internals::wrenches(*this, M, V, W, true);
        accelerations(*this, W, V, acc);
        const double kick = verlet ? 0.5 * dt : dt;
        for (size_t i = 0; i < M.size(); ++i) {
            V[i] += kick * acc[i];
            Internals::holdTwist(*this, static_cast<int>(i), V[i]);
            if (!V[i].allFinite()) nonFinite(i);
            M[i] = m_held[i] == kAllHeld ? m_heldMotor[i] : cga::normalised(M[i] * cga::exp(detail::twistOf(0.5 * dt * V[i])));
        }
        if (verlet) {
            // eq. (18) with the velocity terms (Newton-Euler, damping) at the step's end, V(t + dt)
            // = V(t + dt/2) + dt/2 M^-1 (W - g(V(t + dt))), by three fixed-point sweeps (they
            // contract by dt |w| / 2): with them at V(t + dt/2) the step is first order, and a free
            // spinning rod's angular momentum drifted in proportion to dt.
            Internals::wrenches(*this, M, V, W, true);
            const std::vector<Vec6> half = V;
            for (int sweep = 0; sweep < 3; ++sweep) {
                accelerations(*this, W, V, acc);
                for (size_t i = 0; i < M.size(); ++i) {
                    V[i] = half[i] + (0.5 * dt) * acc[i];
                    Internals::holdTwist(*this, static_cast<int>(i), V[i]);
                }
            }
        }
        for (size_t i = 0; i < T.size(); ++i) T[i] = detail::twistOf(V[i]);
    }
    for (size_t i = 0; i < M.size(); ++i)
        if (!cga::isFinite(M[i]) || !detail::plucker(T[i]).allFinite()) nonFinite(i);
    m_motors = std::move(M);
    m_twists = std::move(T);
    m_time += dt;
}

}  // namespace cgarods
