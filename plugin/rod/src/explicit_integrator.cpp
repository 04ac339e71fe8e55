// The explicit integrators: Iterated Commutators (eqs. 10-12) and their Verlet variant
// (eqs. 16-18), with the body-frame accelerations of the nodes (eqs. 12, 13).
#include "rod_internal.h"

namespace cgarods {

using detail::inverse;
using detail::turn;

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

// Forces and body accelerations of the present state, for the next explicit step's first kick.
void Rod::presentAccelerations(bool extractRotations) {
    m_evalAhead = 0;
    computeForces(m_positions, m_velocities, m_forces, false, true, extractRotations);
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

}  // namespace cgarods
