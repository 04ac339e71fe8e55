// Stepping a rod: the step's checks, its integrator, the recovery from a failed step (taken again
// in pieces, or undone), and the largest stable steps of the integrators.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "rod_internal.h"

namespace cgarods {

StepReport Rod::step(double dt) { return step(dt, m_settings->integrator()); }

// What a step changes, kept to take a failed step again or to leave it undone: the nodes'
// screws and twists, the time, the diagnostics and the energy budget's powers, the plane contacts'
// and the couplings' friction state, BDF2's history, and the coupled bodies the couplings act on
// (a step that fails must not leave its impulses on them: the steel bar of the stress suite's
// game/drop/3m_s threw its 0.1 kg box 0.4 m up as it was stopped).
struct Rod::StepState {
    std::vector<cga::Motor> screws;
    std::vector<cga::Twist> twists;
    double time = 0;
    RodDiagnostics diagnostics;
    double drivePower = 0, loadPower = 0, fixedKinetic = 0;
    std::vector<std::vector<cga::Vec3>> anchors;
    std::vector<std::vector<char>> anchored, planeTouch;
    std::vector<std::vector<FrictionSlide>> planeSlide;
    std::vector<NodeCoupling> couplings;
    std::vector<std::pair<int, CouplingBody>> bodies;
    std::vector<cga::Vec3> bdfPositions, bdfVelocities;
    double bdfDt = 0;
    bool bdfValid = false, lastStepBdf2 = false;
};

void Rod::saveStepState(StepState& s) const {
    s.screws = m_screws;
    s.twists = m_twists;
    s.time = m_time;
    s.diagnostics = m_diagnostics;
    s.drivePower = m_drivePower, s.loadPower = m_loadPower, s.fixedKinetic = m_fixedKinetic;
    s.anchors = m_anchors, s.anchored = m_anchored, s.planeTouch = m_planeTouch, s.planeSlide = m_planeSlide;
    s.couplings.clear();
    s.bodies.clear();
    if (m_couplings) {
        s.couplings = *m_couplings;
        std::vector<char> seen(m_couplingBodies->size(), 0);
        for (const NodeCoupling& c : *m_couplings)
            if (c.body >= 0 && !seen[static_cast<size_t>(c.body)]) {
                seen[static_cast<size_t>(c.body)] = 1;
                s.bodies.emplace_back(c.body, (*m_couplingBodies)[static_cast<size_t>(c.body)]);
            }
    }
    s.bdfPositions = m_bdfPositions, s.bdfVelocities = m_bdfVelocities;
    s.bdfDt = m_bdfDt, s.bdfValid = m_bdfValid, s.lastStepBdf2 = m_lastStepBdf2;
}

void Rod::restoreStepState(const StepState& s) {
    m_screws = s.screws;
    m_twists = s.twists;
    m_time = s.time;
    m_diagnostics = s.diagnostics;
    m_drivePower = s.drivePower, m_loadPower = s.loadPower, m_fixedKinetic = s.fixedKinetic;
    m_anchors = s.anchors, m_anchored = s.anchored, m_planeTouch = s.planeTouch, m_planeSlide = s.planeSlide;
    if (m_couplings) *m_couplings = s.couplings;
    for (const auto& [index, body] : s.bodies) (*m_couplingBodies)[static_cast<size_t>(index)] = body;
    m_bdfPositions = s.bdfPositions, m_bdfVelocities = s.bdfVelocities;
    m_bdfDt = s.bdfDt, m_bdfValid = s.bdfValid, m_lastStepBdf2 = s.lastStepBdf2;
    refreshPositions();
    m_accelerationsValid = false;
}

// One attempt at a step of dt: the integrator, the diagnostics, the checks. Returns why the state
// it reached is refused, or empty.
std::string Rod::attemptStep(double dt, Integrator integrator) {
    std::string why;
    try {
        if (integrator == Integrator::Implicit && needsNewton())
            stepNewton(dt);
        else if (integrator == Integrator::Implicit)
            stepImplicit(dt);
        else
            stepExplicit(dt, integrator == Integrator::VerletIC);
        // An explicit rod's next step after an implicit one starts from this state's forces.
        if (integrator == Integrator::Implicit) m_accelerationsValid = false;
        updateDiagnostics(dt);
        m_time += dt;
        m_diagnostics.time = m_time;
        checkState(why);
    } catch (const std::domain_error& e) {
        why = e.what();
    }
    return why;
}

// A failed implicit step is taken again from where it began in 2, 4, ... pieces
// (ImplicitSettings::maxHalvings): a body's impact at 1/60 s that the Newton iteration cannot
// follow in one step (the steel bar under a box thrown at 3 m/s: held at 1/120 s) is a coarser
// solve, not a stopped rod. The coupled bodies move on between the pieces as the world moves
// them between rod steps, and are put back where they were, with their new velocities and
// impulses, for the world's own move over the whole step.
std::string Rod::retryInPieces(double dt, const StepState& start, std::string why) {
    for (int halvings = 1; !why.empty() && halvings <= m_implicit.maxHalvings; ++halvings) {
        restoreStepState(start);
        const int pieces = 1 << halvings;
        why.clear();
        for (int k = 0; k < pieces && why.empty(); ++k) {
            if (k > 0)
                for (const auto& [index, body] : start.bodies)
                    advanceCouplingBody((*m_couplingBodies)[static_cast<size_t>(index)], dt / pieces);
            why = attemptStep(dt / pieces, Integrator::Implicit);
        }
        m_lastStepPieces = pieces;
    }
    for (const auto& [index, body] : start.bodies) {
        CouplingBody& b = (*m_couplingBodies)[static_cast<size_t>(index)];
        b.displacement = body.displacement;
        b.rotation = body.rotation;
    }
    return why;
}

StepReport Rod::step(double dt, Integrator integrator) {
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
    if (m_forcesHoldEndedBatch) settleForces(false);  // a batch ended: its couplings leave the forces
    m_stepIntegrator = integrator;
    if (integrator != Integrator::Implicit || !needsNewton()) m_bdfValid = false;  // BDF2's history breaks
    if (integrator != Integrator::Implicit && dt > criticalTimeStep()) {
        report.exceededCriticalStep = true;
        std::ostringstream msg;
        msg << "dt = " << dt << " s exceeds the explicit critical time step " << criticalTimeStep() << " s";
        report.message = msg.str();
    }

    StepState start;
    saveStepState(start);
    m_lastStepPieces = 1;
    std::string why = attemptStep(dt, integrator);
    if (!why.empty() && integrator == Integrator::Implicit) why = retryInPieces(dt, start, why);
    if (!why.empty()) {
        // Keep the last finite state (nothing non-finite reaches the outputs), and leave the
        // bodies and couplings as the step found them; the time and the diagnostics are the
        // refused state's (they describe it).
        const double failedAt = m_time;
        const RodDiagnostics refused = m_diagnostics;
        restoreStepState(start);
        m_time = failedAt;
        m_diagnostics = refused;
        std::ostringstream msg;
        msg << "rod stopped at t = " << m_time << " s: " << why;
        m_error = msg.str();
        report.ok = false;
        report.message = m_error;
    }
    return report;
}

double Rod::criticalTimeStep() const {
    return stableStep(true, !m_planes.empty() || (m_couplings && !m_couplings->empty()));
}

double Rod::maxStableTimeStep(bool withContact, double bodyRate2, double bodyDampingRate) const {
    const bool contact = withContact || !m_planes.empty() || (m_couplings && !m_couplings->empty());
    // The implicit step has contacts, couplings and the coupled bodies inside its solve.
    if (m_settings->integrator() == Integrator::Implicit) return INFINITY;
    return stableStep(true, contact, bodyRate2, bodyDampingRate);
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

}  // namespace cgarods
