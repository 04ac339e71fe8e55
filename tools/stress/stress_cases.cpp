// The stress suite's cases, their runner and the tables (see stress_cases.h for the figures).
#include "stress_cases.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "cgarods/bullet/rod_world.h"
#include "cgarods_bullet_scene/scene.h"
#include "cgarods_reference/nodes.h"

namespace cgarods::stress {
namespace {

std::string format(const char* fmt, ...) {
    char buffer[512];
    va_list args;
    va_start(args, fmt);
    std::vsnprintf(buffer, sizeof buffer, fmt, args);
    va_end(args);
    return buffer;
}

bool finite(const cga::Vec3& v) { return cga::isFinite(v); }
bool finite(const btVector3& v) {
    return std::isfinite(double(v.x())) && std::isfinite(double(v.y())) && std::isfinite(double(v.z()));
}
bool finite(const cga::Twist& T) {
    return std::isfinite(T.e12) && std::isfinite(T.e13) && std::isfinite(T.e23) && std::isfinite(T.e1inf) &&
           std::isfinite(T.e2inf) && std::isfinite(T.e3inf);
}
bool finite(const cga::Rotor& R) {
    return std::isfinite(R.s) && std::isfinite(R.e12) && std::isfinite(R.e13) && std::isfinite(R.e23);
}
bool finite(const RodDiagnostics& d) {
    return std::isfinite(d.time) && std::isfinite(d.kineticEnergy) && std::isfinite(d.elasticEnergy) &&
           std::isfinite(d.potentialEnergy) && std::isfinite(d.energyBudget) && std::isfinite(d.maxDisplacement) &&
           std::isfinite(d.maxPenetration);
}

// Elements whose corner tetrahedron has a negative signed volume in the present state.
int invertedElements(const Rod& rod) {
    int n = 0;
    for (const TetNodes& e : rod.settings().mesh().elements) {
        const cga::Vec3& x0 = rod.position(e[0]);
        const double det = cga::dot(rod.position(e[1]) - x0, cga::cross(rod.position(e[2]) - x0, rod.position(e[3]) - x0));
        if (det < 0) ++n;
    }
    return n;
}

// ---- Monitor: the figures and the invariant ---------------------------------------------------

// Watches one rod through a run: call observe() after every step (or world substep), finish()
// at the end. Rigid bodies of a Bullet case are checked alongside (watchBody).
class Monitor {
public:
    explicit Monitor(const Rod& rod) {
        // The edges whose strain is measured: corner edges of linear elements, the half edges
        // (corner to midside) of quadratic ones, each once.
        const TetMesh& mesh = rod.settings().mesh();
        static const int pairs[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};  // mesh.h's midside order
        std::set<std::pair<int, int>> edges;
        auto add = [&](int a, int b) { edges.insert({std::min(a, b), std::max(a, b)}); };
        for (const TetNodes& e : mesh.elements)
            for (int k = 0; k < 6; ++k) {
                const int a = e[static_cast<size_t>(pairs[k][0])], b = e[static_cast<size_t>(pairs[k][1])];
                if (mesh.order == ElementOrder::Linear) {
                    add(a, b);
                } else {
                    add(a, e[static_cast<size_t>(4 + k)]);
                    add(e[static_cast<size_t>(4 + k)], b);
                }
            }
        for (const auto& [a, b] : edges) {
            m_edges.push_back({a, b});
            m_restLengths.push_back(cga::norm(rod.restPosition(a) - rod.restPosition(b)));
        }
        cga::Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const cga::Vec3& x = rod.restPosition(i);
            lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
            hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
        }
        m_centre = 0.5 * (lo + hi);
        m_size = cga::norm(hi - lo);
        m_invertedAtStart = invertedElements(rod);
        m_floor = 1e-6 * rod.settings().totalMass();
        observe(rod, 0);
    }

    /// A rigid body to check; launchSpeed and gravity bound how fast it may go (m/s, m/s^2).
    void watchBody(const btRigidBody* body, double launchSpeed, double gravity) {
        m_bodies.push_back({body, launchSpeed, gravity});
    }

    /// After step `step` (1-based; 0 the initial state) at simulated time t (Bullet cases).
    void observe(const Rod& rod, int step, double t = 0) {
        const RodDiagnostics& d = rod.diagnostics();
        for (int i = 0; i < rod.nodeCount() && m_nonFinite.empty(); ++i)
            if (!finite(rod.position(i)))
                m_nonFinite = format("step %d: node %d has a non-finite position", step, i);
        if (m_nonFinite.empty() && !finite(d)) m_nonFinite = format("step %d: non-finite diagnostics", step);
        for (const Body& b : m_bodies) {
            if (m_nonFinite.empty() &&
                (!finite(b.body->getCenterOfMassPosition()) || !finite(b.body->getLinearVelocity()) ||
                 !finite(b.body->getAngularVelocity())))
                m_nonFinite = format("step %d: a rigid body has a non-finite state", step);
            const double speed = double(b.body->getLinearVelocity().length());
            const double bound = 2.0 * (b.launchSpeed + std::abs(b.gravity) * t) + 1.0;
            if (speed > bound && m_flung.empty())
                m_flung = format("step %d: a rigid body at %.3g m/s (bound %.3g m/s)", step, speed, bound);
        }
        for (size_t k = 0; k < m_edges.size(); ++k) {
            const double l = cga::norm(rod.position(m_edges[k].first) - rod.position(m_edges[k].second));
            if (std::isfinite(l)) m_maxStrain = std::max(m_maxStrain, std::abs(l / m_restLengths[k] - 1.0));
        }
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const double r = cga::norm(rod.position(i) - m_centre) / m_size;
            if (std::isfinite(r)) m_growth = std::max(m_growth, r);
        }
        if (std::isfinite(d.kineticEnergy + d.elasticEnergy))
            m_peakActive = std::max(m_peakActive, d.kineticEnergy + d.elasticEnergy);
        const double excess = d.totalEnergy() - d.energyBudget;
        if (std::isfinite(excess)) m_excess = {std::min(m_excess.first, excess), std::max(m_excess.second, excess)};
        if (rod.failed() && m_detectionStep < 0) {
            m_detectionStep = step;
            m_message = rod.error();
        }
        m_steps = step;
    }

    /// A failure the rod reported elsewhere (RodSystem::errors()) at this step.
    void reportError(int step, const std::string& message) {
        if (m_detectionStep >= 0) return;
        m_detectionStep = step;
        m_message = message;
    }

    /// The figures and the invariant into `r`.
    /// growthIsModel: the case's model may grow without bound while conserving energy (the
    /// linear model's rigid spin); its growth then counts as an instability only if energy did
    /// not stay within 0.1% of the budget.
    void finish(const Rod& rod, CaseResult& r, bool growthIsModel = false) const {
        r.outcome = m_detectionStep >= 0 || rod.failed() ? Outcome::Detected : Outcome::Stable;
        r.message = m_message.empty() ? rod.error() : m_message;
        r.detectionStep = m_detectionStep;
        r.stepsRun = m_steps;
        r.energyDrift = drift(rod.diagnostics());
        r.maxAbsDrift = std::max(std::abs(m_excess.first), std::abs(m_excess.second)) / scale(rod.diagnostics());
        r.maxStrain = m_maxStrain;
        r.growth = m_growth;
        r.invertedAtStart = m_invertedAtStart;
        r.invertedAtEnd = invertedElements(rod);

        // Never a NaN or Inf: the whole final state, and what was seen on the way.
        if (!m_nonFinite.empty()) r.violations.push_back(m_nonFinite);
        std::string bad;
        for (int i = 0; i < rod.nodeCount() && bad.empty(); ++i) {
            if (!finite(rod.position(i)) || !finite(rod.velocity(i)) || !cga::isFinite(rod.screw(i)) ||
                !finite(rod.twist(i)))
                bad = format("end: node %d has a non-finite state", i);
            else if (!finite(rod.forces()[static_cast<size_t>(i)]))
                bad = format("end: node %d has a non-finite force", i);
        }
        for (const cga::Rotor& R : rod.rotations())
            if (bad.empty() && !finite(R)) bad = "end: a non-finite warping rotation";
        if (bad.empty() && !finite(rod.diagnostics())) bad = "end: non-finite diagnostics";
        for (const Body& b : m_bodies) {
            const btTransform& T = b.body->getCenterOfMassTransform();
            const btQuaternion q = T.getRotation();
            if (bad.empty() && (!finite(T.getOrigin()) || !std::isfinite(double(q.w())) ||
                                !finite(btVector3(q.x(), q.y(), q.z())) || !finite(b.body->getLinearVelocity()) ||
                                !finite(b.body->getAngularVelocity())))
                bad = "end: a rigid body has a non-finite state";
        }
        if (!bad.empty()) r.violations.push_back(bad);

        // No undetected instability.
        if (r.outcome == Outcome::Stable && !(growthIsModel && r.maxAbsDrift < 1e-3)) {
            if (m_growth > 100.0)
                r.violations.push_back(format("undetected instability: grew to %.3g rod sizes", m_growth));
            if (m_maxStrain > 10.0)
                r.violations.push_back(format("undetected instability: strain %.3g", m_maxStrain));
            if (!m_flung.empty()) r.violations.push_back("undetected instability: " + m_flung);
        }
    }

private:
    struct Body {
        const btRigidBody* body;
        double launchSpeed, gravity;
    };

    // E_scale: |budget|, the peak energy in motion, or the rod's own floor of motion worth
    // simulating (Rod::checkState's, 1e-6 J/kg), whichever is largest.
    double scale(const RodDiagnostics& d) const {
        return std::max({std::abs(d.energyBudget), m_peakActive, m_floor});
    }
    double drift(const RodDiagnostics& d) const { return (d.totalEnergy() - d.energyBudget) / scale(d); }

    std::vector<std::pair<int, int>> m_edges;
    std::vector<double> m_restLengths;
    std::vector<Body> m_bodies;
    cga::Vec3 m_centre{0, 0, 0};
    double m_size = 1;
    double m_maxStrain = 0, m_growth = 0, m_peakActive = 0, m_floor = 0;
    std::pair<double, double> m_excess{0, 0};  // least and largest E_total - E_budget seen, J
    int m_detectionStep = -1, m_steps = 0, m_invertedAtStart = 0;
    std::string m_message, m_nonFinite, m_flung;
};

// ---- Rods and scenes --------------------------------------------------------------------------

// A straight rod along +x from the origin (generateRod) with its material. dampingRatio: Rayleigh
// beta = 2 zeta / omega_max, the damping ratio zeta at the rod's highest frequency (which needs
// the undamped settings first); alpha in 1/s.
struct RodSpec {
    double length = 1.0, width = 0.1, height = 0.06;
    int along = 5, across = 1;
    ElementOrder order = ElementOrder::Quadratic;
    double E = 1e7, nu = 0.3, rho = 1000;
    double dampingRatio = 0, alpha = 0;
};

std::shared_ptr<RodSettings> makeSettings(const RodSpec& spec, Integrator integrator, Warping warping = Warping::None) {
    RodMeshSettings m;
    m.length = spec.length;
    m.width = spec.width;
    m.height = spec.height;
    m.cellsAlong = spec.along;
    m.cellsAcross = spec.across;
    m.order = spec.order;
    const TetMesh mesh = generateRod(m);
    Material material;
    material.setYoungsModulus(spec.E).setPoissonRatio(spec.nu).setDensity(spec.rho).setRayleighDamping(spec.alpha, 0);
    auto settings = std::make_shared<RodSettings>(mesh, material, integrator, warping);
    if (spec.dampingRatio <= 0) return settings;
    material.setRayleighDamping(spec.alpha, 2.0 * spec.dampingRatio / settings->maxAngularFrequency());
    return std::make_shared<RodSettings>(mesh, material, integrator, warping);
}

using reference::atRoot;
using reference::atTip;
using reference::restNodesWhere;

cga::Motor translation(const cga::Vec3& t) { return cga::toMotor(cga::translator(t)); }

// Steps a standalone rod `steps` times at dt, observed after each step; stops at detection.
void runStandalone(Rod& rod, Monitor& monitor, double dt, int steps, CaseResult& r) {
    r.timeStep = dt;
    for (int k = 1; k <= steps; ++k) {
        const StepReport report = rod.step(dt);
        r.exceededCriticalStep = r.exceededCriticalStep || report.exceededCriticalStep;
        ++r.rodSteps;
        monitor.observe(rod, k);
        if (!report.ok) break;
    }
}

// Steps a Bullet scene's `substeps` fixed substeps of dt (stepSimulation(dt, 1, dt)), its rod
// observed after each.
void runBullet(bullet_scene::Scene& scene, const Rod& rod, int substeps, double dt, Monitor& monitor, CaseResult& r) {
    r.timeStep = dt;
    for (int s = 1; s <= substeps; ++s) {
        scene.world.stepSimulation(btScalar(dt), 1, btScalar(dt));
        const RodSystem& system = scene.world.rodSystem();
        r.rodSteps += system.lastRodSteps();
        r.maxRodStepsPerSubstep = std::max(r.maxRodStepsPerSubstep, system.lastRodSteps());
        if (rod.settings().integrator() == Integrator::Implicit) {
            if (!rod.lastStepConverged()) ++r.unconvergedSteps;
            r.maxStepPieces = std::max(r.maxStepPieces, rod.lastStepPieces());
        }
        if (!system.errors().empty()) monitor.reportError(s, system.errors().front());
        monitor.observe(rod, s, s * dt);
    }
}

// ---- Families ---------------------------------------------------------------------------------

// dt: the clamped cantilever 1 x 0.1 x 0.06 m (E 1e7 Pa, 5 quadratic cells), jolted at its tip
// (the tip face's nodes moved by 0.4 mm, which excites every mode, the highest included).
// Explicit schemes share one stability limit, dt < 2 / omega_max, reduced by damping; the rod
// predicts it by power iteration (Rod::criticalTimeStep).
RodSpec timeStepRod(double dampingRatio) {
    RodSpec spec;
    spec.dampingRatio = dampingRatio;
    return spec;
}

void jolt(Rod& rod, double length) {
    for (int i : restNodesWhere(rod, atTip(length))) rod.applyMotor(translation({1e-4, -2e-4, 3e-4}), {i});
}

void runTimeStep(const TimeStepCase& p, CaseResult& r) {
    const RodSpec spec = timeStepRod(p.dampingRatio);
    Rod rod(makeSettings(spec, p.integrator));
    rod.pin(restNodesWhere(rod, atRoot()));
    jolt(rod, spec.length);
    r.criticalStep = rod.criticalTimeStep();
    Monitor monitor(rod);
    runStandalone(rod, monitor, p.factor * r.criticalStep, p.steps, r);
    monitor.finish(rod, r);
    r.notes = format("dt_crit %.3g s", r.criticalStep);
    if (r.exceededCriticalStep) r.notes += ", reported past dt_crit";
}

// E: a 0.4 x 0.03 x 0.03 m rod (8 linear cells, damping ratio 0.05 at omega_max) laid 0.2 mm
// above a static box under gravity, a 4 cm, 0.1 kg box dropped on its middle from 2 mm; 1/240 s
// substeps. The rod's stable step shrinks as 1/sqrt(E), so its steps per substep grow; past
// the cap it steps past its limit and must stop itself.
void runStiffness(const StiffnessCase& p, CaseResult& r) {
    RodSpec spec;
    spec.length = 0.4;
    spec.width = spec.height = 0.03;
    spec.along = 8;
    spec.order = ElementOrder::Linear;
    spec.E = p.youngsModulus;
    spec.dampingRatio = 0.05;
    bullet_scene::Scene scene;
    scene.world.rodSystem().setMaxRodSteps(p.maxRodSteps);
    auto settings = makeSettings(spec, p.integrator, p.warping);
    scene.body(scene.shape<btBoxShape>(btVector3(1, 1, btScalar(0.05))), 0, btVector3(0, 0, btScalar(-0.05)));
    // The rod's section is centred on its axis; its contact skin (the rod body's contact radius)
    // rests on the box.
    const double radius = RodBody(settings).contactRadius();
    const double axisZ = 0.5 * spec.height + radius + 2e-4;
    RodBody* rodBody =
        scene.rod(settings, btTransform(btQuaternion::getIdentity(), btVector3(btScalar(-0.5 * spec.length), 0, btScalar(axisZ))));
    const double half = 0.02;
    const double resting = axisZ + 0.5 * spec.height + radius + half;  // the box's centre on the skin
    btRigidBody* box = scene.body(scene.shape<btBoxShape>(btVector3(btScalar(half), btScalar(half), btScalar(half))),
                                  p.boxMass, btVector3(0, 0, btScalar(resting + 2e-3)));
    box->setLinearVelocity(btVector3(0, 0, btScalar(-p.dropSpeed)));
    box->setActivationState(DISABLE_DEACTIVATION);
    Rod& rod = rodBody->rod();
    r.criticalStep = rod.criticalTimeStep();
    Monitor monitor(rod);
    monitor.watchBody(box, p.dropSpeed, 9.81);
    const double dt = p.substep;
    const int needed = static_cast<int>(std::ceil(dt / (0.9 * rod.maxStableTimeStep(true))));
    runBullet(scene, rod, static_cast<int>(std::lround(p.seconds / dt)), dt, monitor, r);
    monitor.finish(rod, r);
    r.exceededCriticalStep = p.integrator != Integrator::Implicit && needed > p.maxRodSteps;
    r.notes = format("dt_crit %.3g s; rod steps/substep: %d needed with contact, %d taken (cap %d); box at z %.3g m",
                     r.criticalStep, needed, r.maxRodStepsPerSubstep, p.maxRodSteps,
                     double(box->getCenterOfMassPosition().z()));
    r.boxSink = resting - double(box->getCenterOfMassPosition().z());
    if (p.integrator == Integrator::Implicit)
        r.notes += format(" (%.2f mm below resting on the skin); %d of %d steps unconverged; %d piece(s) a step at most",
                          1e3 * r.boxSink, r.unconvergedSteps, r.stepsRun, r.maxStepPieces);
}

// nu: the dt family's cantilever (undamped), released straight under gravity.
void runPoisson(const PoissonCase& p, CaseResult& r) {
    RodSpec spec;
    spec.nu = p.poissonRatio;
    Rod rod(makeSettings(spec, p.integrator));
    rod.pin(restNodesWhere(rod, atRoot()));
    rod.setGravity({0, 0, -9.81});
    r.criticalStep = rod.criticalTimeStep();
    double reference = r.criticalStep;
    if (p.integrator == Integrator::Implicit) {
        RodSpec nu0 = spec;
        nu0.nu = 0;
        reference = Rod(makeSettings(nu0, Integrator::VerletIC)).criticalTimeStep();
    }
    Monitor monitor(rod);
    runStandalone(rod, monitor, p.factor * reference, p.steps, r);
    monitor.finish(rod, r);
    double tip = 0;
    const auto tipNodes = restNodesWhere(rod, atTip(spec.length));
    for (int i : tipNodes) tip += rod.position(i).z / static_cast<double>(tipNodes.size());
    r.notes = format("dt_crit %.3g s (omega_max %.4g rad/s); tip z %.3g mm", r.criticalStep,
                     rod.settings().maxAngularFrequency(), 1e3 * tip);
}

// impact: a 0.6 x 0.03 x 0.03 m rod (E 1e7 Pa, 12 linear cells, damping ratio 0.05 at omega_max)
// pinned at both ends, a 0.2 kg ball of radius 3 cm thrown down at its middle from 1 cm above.
// rod_world.h: contact needs a substep below about thickness / speed.
void runImpact(const ImpactCase& p, CaseResult& r) {
    RodSpec spec;
    spec.length = 0.6;
    spec.width = spec.height = 0.03;
    spec.along = 12;
    spec.order = ElementOrder::Linear;
    spec.dampingRatio = 0.05;
    bullet_scene::Scene scene;
    RodBody* rodBody = scene.rod(makeSettings(spec, p.integrator, p.warping),
                                 btTransform(btQuaternion::getIdentity(), btVector3(btScalar(-0.5 * spec.length), 0, 0)));
    Rod& rod = rodBody->rod();
    rod.pin(restNodesWhere(rod, [&](const cga::Vec3& x) { return std::abs(x.x) > 0.5 * spec.length - reference::kFaceTolerance; }));
    const double ballRadius = 0.03;
    const double z0 = 0.5 * spec.height + rodBody->contactRadius() + ballRadius + 0.01;
    btRigidBody* ball = scene.body(scene.shape<btSphereShape>(btScalar(ballRadius)), 0.2, btVector3(0, 0, btScalar(z0)));
    ball->setLinearVelocity(btVector3(0, 0, btScalar(-p.speed)));
    ball->setActivationState(DISABLE_DEACTIVATION);
    r.criticalStep = rod.criticalTimeStep();
    Monitor monitor(rod);
    monitor.watchBody(ball, p.speed, 9.81);
    const double dt = p.substepByThickness ? std::min(1.0 / 240, 0.5 * spec.height / p.speed) : 1.0 / 60;
    runBullet(scene, rod, static_cast<int>(std::lround(p.seconds / dt)), dt, monitor, r);
    monitor.finish(rod, r);
    double rodZ = 0;
    for (const cga::Vec3& x : rod.positions()) rodZ += x.z / rod.nodeCount();
    const double ballZ = double(ball->getCenterOfMassPosition().z());
    r.ballState = ballZ > rodZ ? 1 : -1;
    r.notes = format("substep %.3g s (thickness/speed %.3g s), %d rod steps/substep; ball %s (z %.3g m, v_z %.3g m/s)",
                     dt, spec.height / p.speed, r.maxRodStepsPerSubstep, r.ballState > 0 ? "held (stopped or bounced back)" : "tunnelled",
                     ballZ, double(ball->getLinearVelocity().z()));
    if (p.integrator == Integrator::Implicit)
        r.notes += format("; %d of %d steps unconverged; %d piece(s) a step at most", r.unconvergedSteps, r.stepsRun, r.maxStepPieces);
}

// spin: a free 0.3 x 0.03 x 0.03 m rod (E 1e7 Pa, 6 linear cells, undamped, no gravity) given
// the rigid spin v = omega z x (x - c) about its centre; VerletIC at 0.9 dt_crit. Its first
// axial frequency (pi c / L, about 1000 rad/s) is far above the spins, so a real rod only
// stretches (rho omega^2 L^2 / 8 E, 4.5% at 200 rad/s). The linear model (Warping::None) sees
// the turn as strain: spurious forces.
void runSpin(const SpinCase& p, CaseResult& r) {
    RodSpec spec;
    spec.length = 0.3;
    spec.width = spec.height = 0.03;
    spec.along = 6;
    spec.order = ElementOrder::Linear;
    Rod rod(makeSettings(spec, Integrator::VerletIC, p.warping));
    const cga::Vec3 centre{0.5 * spec.length, 0, 0};
    for (int i = 0; i < rod.nodeCount(); ++i)
        rod.setVelocity(i, cga::cross(cga::Vec3{0, 0, p.omega}, rod.position(i) - centre));
    r.criticalStep = rod.criticalTimeStep();
    Monitor monitor(rod);
    const double dt = 0.9 * r.criticalStep;
    const double kinetic0 = rod.diagnostics().kineticEnergy;
    runStandalone(rod, monitor, dt, static_cast<int>(std::ceil(p.seconds / dt)), r);
    // The linear model's rigid spin: rotations are zero-energy modes of K, so the nodes drift
    // along their tangents, u = t omega x r, a growth that conserves energy exactly.
    const bool linear = p.warping == Warping::None;
    monitor.finish(rod, r, linear);
    const double kinetic = rod.diagnostics().kineticEnergy;
    r.notes = format("turned %.3g rad; kinetic energy %.3g of its start; grew to %.3g rod sizes%s", p.omega * r.stepsRun * dt,
                     kinetic0 > 0 ? kinetic / kinetic0 : 1.0, r.growth,
                     linear && p.omega > 0 ? " (linear model: rotation is a zero-energy mode, nodes drift along tangents)" : "");
}

// long: a 0.2 x 0.02 x 0.02 m cantilever (E 1e7 Pa, 2 linear cells, undamped) released
// straight under gravity, VerletIC.
void runLongRun(const LongRunCase& p, CaseResult& r) {
    RodSpec spec;
    spec.length = 0.2;
    spec.width = spec.height = 0.02;
    spec.along = 2;
    spec.order = ElementOrder::Linear;
    Rod rod(makeSettings(spec, Integrator::VerletIC));
    rod.pin(restNodesWhere(rod, atRoot()));
    rod.setGravity({0, 0, -9.81});
    r.criticalStep = rod.criticalTimeStep();
    Monitor monitor(rod);
    runStandalone(rod, monitor, p.factor * r.criticalStep, p.steps, r);
    monitor.finish(rod, r);
    r.notes = format("%d nodes; simulated %.3g s", rod.nodeCount(), rod.diagnostics().time);
}

// inverted: a 0.3 x 0.03 x 0.03 m cantilever (E 1e6 Pa, 6 linear cells, damping ratio 0.05 at
// omega_max and alpha 2/s), its tip corner node (x = L, y and z lowest) moved 1.2 cells back
// along the axis, through the opposite faces of its elements. VerletIC at 0.9 dt_crit, or the
// implicit integrator at 10 dt_crit.
void runInverted(const InvertedCase& p, CaseResult& r) {
    RodSpec spec;
    spec.length = 0.3;
    spec.width = spec.height = 0.03;
    spec.along = 6;
    spec.order = ElementOrder::Linear;
    spec.E = 1e6;
    spec.dampingRatio = 0.05;
    spec.alpha = 2.0;
    Rod rod(makeSettings(spec, p.integrator, p.warping));
    rod.pin(restNodesWhere(rod, atRoot()));
    const double eps = reference::kFaceTolerance;
    const std::vector<int> corners = restNodesWhere(
        rod, reference::inBox({spec.length - eps, -INFINITY, -INFINITY}, {INFINITY, -0.5 * spec.width + eps, -0.5 * spec.height + eps}));
    if (corners.empty()) throw std::logic_error("inverted: no tip corner node");
    const int corner = corners.back();
    rod.applyMotor(translation({-1.2 * spec.length / spec.along, 0, 0}), {corner});
    r.criticalStep = rod.criticalTimeStep();
    Monitor monitor(rod);
    const double dt = (p.integrator == Integrator::Implicit ? 10.0 : 0.9) * r.criticalStep;
    runStandalone(rod, monitor, dt, p.steps, r);
    monitor.finish(rod, r);
    r.notes = format("inverted elements %d at the start, %d at the end", r.invertedAtStart, r.invertedAtEnd);
}

// ---- The table ---------------------------------------------------------------------------------

std::string factorName(double f) { return format("x%.2f", f); }

}  // namespace

const char* toString(Outcome outcome) { return outcome == Outcome::Stable ? "stable" : "detected"; }

const char* toString(Expect expect) {
    switch (expect) {
        case Expect::Stable: return "stable";
        case Expect::Detected: return "detected";
        case Expect::Either: return "either";
        case Expect::RecoverOrDetect: return "recover or detect";
    }
    return "?";
}

const char* toString(Integrator integrator) {
    switch (integrator) {
        case Integrator::ExplicitIC: return "ExplicitIC";
        case Integrator::VerletIC: return "VerletIC";
        case Integrator::Implicit: return "Implicit";
    }
    return "?";
}

const char* toString(Warping warping) {
    switch (warping) {
        case Warping::None: return "None";
        case Warping::PerVertex: return "PerVertex";
        case Warping::PerElement: return "PerElement";
    }
    return "?";
}

std::string familyOf(const StressCase& c) {
    return c.name.substr(0, c.name.find('/'));
}

std::string describe(const CaseParameters& parameters) {
    struct Describe {
        std::string operator()(const TimeStepCase& p) const {
            return format("%s, %.3g dt_crit, zeta %.3g, %d steps", toString(p.integrator), p.factor, p.dampingRatio, p.steps);
        }
        std::string operator()(const StiffnessCase& p) const {
            std::string d = format("E %.3g Pa, %s, cap %d rod steps, %.3g s", p.youngsModulus, toString(p.integrator),
                                   p.maxRodSteps, p.seconds);
            if (p.warping != Warping::None) d += format(", %s", toString(p.warping));
            if (p.substep != 1.0 / 240) d += format(", substep 1/%.0f s", 1.0 / p.substep);
            if (p.boxMass != 0.1 || p.dropSpeed != 0) d += format(", box %.3g kg at %.3g m/s", p.boxMass, p.dropSpeed);
            return d;
        }
        std::string operator()(const PoissonCase& p) const {
            return format("nu %.3g, %s, %.3g dt_crit%s, %d steps", p.poissonRatio, toString(p.integrator), p.factor,
                          p.integrator == Integrator::Implicit ? " (of nu 0)" : "", p.steps);
        }
        std::string operator()(const ImpactCase& p) const {
            std::string d = format("%.3g m/s, substep %s, %.3g s", p.speed, p.substepByThickness ? "< thickness/speed" : "1/60 s",
                                   p.seconds);
            if (p.integrator != Integrator::VerletIC) d += format(", %s, %s", toString(p.integrator), toString(p.warping));
            return d;
        }
        std::string operator()(const SpinCase& p) const {
            return format("%.3g rad/s, %s, %.3g s", p.omega, toString(p.warping), p.seconds);
        }
        std::string operator()(const LongRunCase& p) const {
            return format("VerletIC, %.3g dt_crit, %d steps", p.factor, p.steps);
        }
        std::string operator()(const InvertedCase& p) const {
            return format("%s, %s, %d steps", toString(p.warping), toString(p.integrator), p.steps);
        }
    };
    return std::visit(Describe{}, parameters);
}

bool CaseResult::expectationMet() const {
    switch (expect) {
        case Expect::Stable: return outcome == Outcome::Stable;
        case Expect::Detected: return outcome == Outcome::Detected;
        case Expect::Either: return true;
        case Expect::RecoverOrDetect: return outcome == Outcome::Detected || invertedAtEnd == 0;
    }
    return false;
}

// The cases. Expected outcomes: below the linear stability limit (dt_crit, with power
// iteration's 1% slack) an explicit rod is stable, from 1.1 dt_crit on it must be detected; at
// 1.0 either. Corotational spins stay stable; the linear model's spin is measured (either), and
// so is per-vertex warping's from 100 rad/s (its forces have no potential: a fast spin gains
// energy, which must then be detected).
std::vector<StressCase> stressSuite(SuiteLength length) {
    const bool full = length == SuiteLength::Full;
    std::vector<StressCase> cases;
    auto add = [&](std::string name, CaseParameters p, Expect e) { cases.push_back({std::move(name), std::move(p), e}); };

    // dt
    const int dtSteps = full ? 5000 : 400;
    for (Integrator integrator : {Integrator::ExplicitIC, Integrator::VerletIC})
        for (double zeta : {0.0, 0.05})
            for (double f : {0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5}) {
                const Expect e = f < 0.99 ? Expect::Stable : f > 1.05 ? Expect::Detected : Expect::Either;
                add(format("dt/%s/%s/%s", toString(integrator), zeta > 0 ? "damped" : "undamped", factorName(f).c_str()),
                    TimeStepCase{integrator, f, zeta, dtSteps}, e);
            }
    for (double f : {1.5, 10.0, 100.0})
        add("dt/Implicit/undamped/" + factorName(f), TimeStepCase{Integrator::Implicit, f, 0.0, dtSteps}, Expect::Stable);

    // E
    const double eSeconds = full ? 0.25 : 0.1;
    for (double E : {1e4, 1e6, 1e8, 1e10, 2e11})
        add(format("E/VerletIC/%.0e", E), StiffnessCase{E, Integrator::VerletIC, 20000, eSeconds}, Expect::Stable);
    // Past the budget the rods take one implicit step a substep (RodSystem::setMaxRodSteps).
    add("E/VerletIC/2e+11/cap1000", StiffnessCase{2e11, Integrator::VerletIC, 1000, eSeconds}, Expect::Stable);
    add("E/Implicit/2e+11", StiffnessCase{2e11, Integrator::Implicit, 20000, eSeconds}, Expect::Stable);

    // nu
    const int nuSteps = full ? 4000 : 600;
    for (double nu : {0.0, 0.25, 0.4, 0.45, 0.49}) {
        add(format("nu/VerletIC/%.2f", nu), PoissonCase{nu, Integrator::VerletIC, 0.9, nuSteps}, Expect::Stable);
        add(format("nu/Implicit/%.2f", nu), PoissonCase{nu, Integrator::Implicit, 10.0, nuSteps / 4}, Expect::Stable);
    }

    // impact
    const double impactSeconds = full ? 0.3 : 0.08;
    for (bool byThickness : {true, false})
        for (double v : {1.0, 5.0, 10.0, 20.0, 50.0})
            add(format("impact/%s/%gm_s", byThickness ? "fine" : "coarse", v), ImpactCase{v, byThickness, impactSeconds},
                Expect::Either);

    // game: implicit, corotational, Bullet's default 1/60 s substep (no cap: one step a substep)
    const double gameSeconds = full ? 1.0 : 0.25;
    auto gameBox = [&](double E, double mass, double speed) {
        StiffnessCase s{E, Integrator::Implicit, 20000, gameSeconds};
        s.warping = Warping::PerElement;
        s.substep = 1.0 / 60;
        s.boxMass = mass;
        s.dropSpeed = speed;
        return s;
    };
    // Measured, not yet held (issue 15): the 20 m/s ball stops the rod (the energy check), the
    // 5 m/s one is knocked sideways off it by an unconverged step. Their rows say so (either).
    for (double E : {1e4, 1e6, 1e8, 1e10, 2e11}) add(format("game/E/%.0e", E), gameBox(E, 0.1, 0), Expect::Stable);
    for (double mass : {0.01, 1.0, 10.0}) add(format("game/box/%gkg", mass), gameBox(2e11, mass, 0), Expect::Stable);
    for (double speed : {1.0, 3.0}) add(format("game/drop/%gm_s", speed), gameBox(2e11, 0.1, speed), Expect::Stable);
    for (double v : {1.0, 5.0, 10.0, 20.0}) {
        ImpactCase c{v, false, impactSeconds, Integrator::Implicit, Warping::PerElement};
        add(format("game/impact/%gm_s", v), c, v == 1.0 || v == 10.0 ? Expect::Stable : Expect::Either);
    }

    // spin
    const double spinSeconds = full ? 1.0 : 0.3;
    for (Warping w : {Warping::None, Warping::PerVertex, Warping::PerElement})
        for (double omega : {0.0, 10.0, 50.0, 100.0, 200.0})
            add(format("spin/%s/%g", toString(w), omega), SpinCase{omega, w, spinSeconds},
                (w == Warping::None && omega > 0) || (w == Warping::PerVertex && omega >= 100) ? Expect::Either : Expect::Stable);

    // long
    add(full ? "long/1e6" : "long/1e4", LongRunCase{full ? 1000000 : 10000, 0.9}, Expect::Stable);

    // inverted
    const int invertedSteps = full ? 4000 : 800;
    for (Integrator integrator : {Integrator::VerletIC, Integrator::Implicit})
        for (Warping w : {Warping::None, Warping::PerVertex, Warping::PerElement})
            add(format("inverted/%s/%s", toString(w), toString(integrator)),
                InvertedCase{w, integrator, integrator == Integrator::Implicit ? invertedSteps / 4 : invertedSteps},
                Expect::RecoverOrDetect);
    return cases;
}

CaseResult runCase(const StressCase& c) {
    CaseResult r;
    r.name = c.name;
    r.family = familyOf(c);
    r.parameters = describe(c.parameters);
    r.expect = c.expect;
    const auto start = std::chrono::steady_clock::now();
    try {
        std::visit(
            [&](const auto& p) {
                using P = std::decay_t<decltype(p)>;
                if constexpr (std::is_same_v<P, TimeStepCase>) runTimeStep(p, r);
                if constexpr (std::is_same_v<P, StiffnessCase>) runStiffness(p, r);
                if constexpr (std::is_same_v<P, PoissonCase>) runPoisson(p, r);
                if constexpr (std::is_same_v<P, ImpactCase>) runImpact(p, r);
                if constexpr (std::is_same_v<P, SpinCase>) runSpin(p, r);
                if constexpr (std::is_same_v<P, LongRunCase>) runLongRun(p, r);
                if constexpr (std::is_same_v<P, InvertedCase>) runInverted(p, r);
            },
            c.parameters);
    } catch (const std::exception& e) {
        r.violations.push_back(std::string("exception: ") + e.what());
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

CriticalFactor measureCriticalFactor(Integrator integrator, double dampingRatio, int steps, double tolerance, double lo,
                                     double hi) {
    CriticalFactor c;
    c.integrator = integrator;
    c.dampingRatio = dampingRatio;
    c.steps = steps;
    auto stable = [&](double factor) {
        const CaseResult r = runCase({"", TimeStepCase{integrator, factor, dampingRatio, steps}, Expect::Either});
        if (!r.violations.empty()) throw std::runtime_error("measureCriticalFactor: " + r.violations.front());
        c.predictedStep = r.criticalStep;
        return r.outcome == Outcome::Stable;
    };
    if (!stable(lo)) hi = lo, lo = 0;  // unstable already at lo: the figure says so (0)
    else if (stable(hi)) lo = hi;      // stable up to hi: report hi
    while (hi - lo > tolerance) {
        const double mid = 0.5 * (lo + hi);
        (stable(mid) ? lo : hi) = mid;
    }
    c.measured = lo;
    c.unstable = hi;
    return c;
}

std::string markdownTable(const std::vector<CaseResult>& results) {
    std::ostringstream out;
    out << "| case | parameters | expected | outcome | energy drift | max abs drift | max strain | detection step | steps "
           "| result | notes |\n";
    out << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const CaseResult& r : results) {
        std::string notes = r.notes;
        if (r.outcome == Outcome::Detected) notes += "; " + r.message;
        for (const std::string& v : r.violations) notes += "; VIOLATION: " + v;
        out << "| " << r.name << " | " << r.parameters << " | " << toString(r.expect) << " | " << toString(r.outcome)
            << " | " << format("%+.3g", r.energyDrift) << " | " << format("%.3g", r.maxAbsDrift) << " | "
            << format("%.3g", r.maxStrain) << " | " << (r.detectionStep >= 0 ? std::to_string(r.detectionStep) : "—")
            << " | " << r.stepsRun << " | " << (r.passed() ? "ok" : "FAIL") << " | " << notes << " |\n";
    }
    return out.str();
}

std::string csvTable(const std::vector<CaseResult>& results) {
    auto quoted = [](const std::string& s) {
        std::string q = "\"";
        for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
        return q + "\"";
    };
    std::ostringstream out;
    out << "case,family,parameters,expected,outcome,energy_drift,max_abs_drift,max_strain,growth,detection_step,steps,"
           "rod_steps,critical_step,time_step,passed,message,notes,violations,seconds\n";
    for (const CaseResult& r : results) {
        std::string violations;
        for (const std::string& v : r.violations) violations += (violations.empty() ? "" : "; ") + v;
        out << quoted(r.name) << ',' << r.family << ',' << quoted(r.parameters) << ',' << toString(r.expect) << ','
            << toString(r.outcome) << ',' << format("%.6g", r.energyDrift) << ',' << format("%.6g", r.maxAbsDrift) << ','
            << format("%.6g", r.maxStrain) << ',' << format("%.6g", r.growth) << ',' << r.detectionStep << ','
            << r.stepsRun << ',' << r.rodSteps << ',' << format("%.6g", r.criticalStep) << ','
            << format("%.6g", r.timeStep) << ',' << (r.passed() ? 1 : 0) << ',' << quoted(r.message) << ','
            << quoted(r.notes) << ',' << quoted(violations) << ',' << format("%.3f", r.seconds) << '\n';
    }
    return out.str();
}

}  // namespace cgarods::stress
