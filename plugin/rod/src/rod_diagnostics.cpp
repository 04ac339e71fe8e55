// Diagnostics and failure detection: the energies and the energy budget of each step, and the
// checks that stop a rod whose state is not finite or whose energy exceeds what was put in.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "rod_internal.h"

namespace cgarods {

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
    // Energy budget: what the loads and drives put in, and the kinetic energy the drives gave
    // their own nodes. The explicit steps' work is the trapezoid rule over the step (the mean of
    // the powers at its start and end); the implicit step's, the rule backward Euler itself
    // takes, the end's power times dt: its start power is that of contacts not yet answered (a
    // body arriving with the velocity gravity gave it this substep against a steel bar's contact
    // damper: 2e4 W, which made a resting box's budget grow by 1,500 J a second).
    const bool endPoint = m_stepIntegrator == Integrator::Implicit;
    m_diagnostics.energyBudget += endPoint ? dt * (drivePower + loadPower)
                                           : dt * (0.5 * (drivePower + m_drivePower) + 0.5 * (loadPower + m_loadPower));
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
