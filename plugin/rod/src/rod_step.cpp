// Stepping a rod: the step's checks, its integrator, the recovery from a failed step, and the
// largest stable steps of the integrators.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "rod_internal.h"

namespace cgarods {

StepReport Rod::step(double dt) { return step(dt, m_settings->integrator()); }

namespace {

// The coupled bodies a rod's couplings act on, as they are before its step: a step that fails
// must not leave its impulses on them (the state it refused made them: the steel bar of the
// stress suite's game/drop/3m_s threw its 0.1 kg box 0.4 m up as it was stopped).
std::vector<std::pair<int, CouplingBody>> bodiesBefore(const std::vector<NodeCoupling>* couplings,
                                                       const std::vector<CouplingBody>* bodies) {
    std::vector<std::pair<int, CouplingBody>> saved;
    if (!couplings || !bodies) return saved;
    std::vector<char> seen(bodies->size(), 0);
    for (const NodeCoupling& c : *couplings)
        if (c.body >= 0 && !seen[static_cast<size_t>(c.body)]) {
            seen[static_cast<size_t>(c.body)] = 1;
            saved.emplace_back(c.body, (*bodies)[static_cast<size_t>(c.body)]);
        }
    return saved;
}

}  // namespace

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

    m_savedScrews = m_screws;
    m_savedTwists = m_twists;
    const std::vector<std::pair<int, CouplingBody>> savedBodies = bodiesBefore(m_couplings, m_couplingBodies);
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
    if (!why.empty()) {
        // Keep the last finite state; nothing non-finite reaches the outputs.
        m_screws = m_savedScrews;
        m_twists = m_savedTwists;
        for (const auto& [index, body] : savedBodies) (*m_couplingBodies)[static_cast<size_t>(index)] = body;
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
