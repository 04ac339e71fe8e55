// The coupled bodies' supports in the Newton step (BodySupport, rod.h). A body resting on
// supports that all stick is out of the solve (Rod::NewtonStep::findBodies holds it at rest on
// them). Any other body with supports has each as a one-sided spring between its point and what
// holds it up, k_s = 1e3 m_b / dt^2 (over a step it gives 0.1% of what the body would move
// freely): along the normal, and along the surface too where friction held the point at the
// rigid solver's last solve. It enters the body's residual r_b, its block of A and the step's
// energy phi, like a rod contact's spring. The rigid solver holds the body on its supports only
// after the rods' steps; without them the step let the body fall by g dt^2 and yield to the
// rod's push, and the rod followed it in (an implicit rod dropped on `rod_on_boxes`' stack at
// Bullet's 1/60 s: 19.6 mm into the middle box, 1.95 mm with them; 1e4 m_b / dt^2 held as well
// and left 24 of 240 steps unconverged at 1/240 s, against 16).
#include "implicit_newton_step.h"

namespace cgarods {

namespace {
constexpr double kSupportStiffness = 1e3;  // k_s dt^2 over the body's mass
}  // namespace

const CouplingBody& Rod::NewtonStep::bodyAt(size_t slot) const {
    return (*rod.m_couplingBodies)[static_cast<size_t>(bodies[slot])];
}

double Rod::NewtonStep::supportStiffness(size_t slot) const { return kSupportStiffness * bodyMass[slot](0, 0) / (dt * dt); }

// J_s W, J_s = [I, -[arm]x]: the support's point velocity from the body's, less the support's own.
cga::Vec3 Rod::NewtonStep::supportSpeed(size_t slot, const BodySupport& p, const Vec6& W) const {
    const cga::Vec3 arm = p.point - bodyAt(slot).centre;
    return cga::Vec3{W[0], W[1], W[2]} + cga::cross({W[3], W[4], W[5]}, arm) - p.velocity;
}

// The spring's stretch at the step's end: minus the body's point's motion against the support
// since the batch start (earlier steps of the batch) and over the step, along the normal only
// where it does not stick. Zero where the point has come off the support (not pressed along n).
cga::Vec3 Rod::NewtonStep::supportStretch(size_t slot, const BodySupport& p, const Vec6& W) const {
    const CouplingBody& b = bodyAt(slot);
    const double since = rod.m_time - rod.m_couplingStart;
    const cga::Vec3 moved = b.displacement + cga::cross(b.rotation, p.point - b.centre) - since * p.velocity;
    const cga::Vec3 stretch = -1.0 * (moved + dt * supportSpeed(slot, p, W));
    const double pressed = cga::dot(p.normal, stretch);
    if (!(pressed > 0)) return {0, 0, 0};
    return p.sticks ? stretch : pressed * p.normal;
}

// r_b -= dt J_s^T f_s, f_s = k_s stretch on the body; phi += k_s |stretch|^2 / 2.
void Rod::NewtonStep::addSupportForces(const std::vector<Vec6>& W) {
    eachSupport([&](size_t s, const CouplingBody& b, const BodySupport& p, double k) {
        const cga::Vec3 stretch = supportStretch(s, p, W[s]);
        const cga::Vec3 f = k * stretch;
        rb[s].head<3>() -= dt * toEigen(f);
        rb[s].tail<3>() -= dt * toEigen(cga::cross(p.point - b.centre, f));
        phi += 0.5 * k * cga::dot(stretch, stretch);
    });
}

// A_bb += k_s dt^2 J_s^T P J_s for each support pressed at the iterate, P = n n^T, or I where it
// sticks.
void Rod::NewtonStep::addSupportBlocks() {
    eachSupport([&](size_t s, const CouplingBody& b, const BodySupport& p, double k) {
        const cga::Vec3 stretch = supportStretch(s, p, V[s]);
        if (!(cga::dot(stretch, stretch) > 0)) return;
        Eigen::Matrix<double, 3, 6> J;
        J << Mat3::Identity(), -crossMatrix(p.point - b.centre);
        const Eigen::Vector3d n = toEigen(p.normal);
        const Mat3 P = p.sticks ? Mat3::Identity() : Mat3(n * n.transpose());
        Abb.block<6, 6>(static_cast<Eigen::Index>(6 * s), static_cast<Eigen::Index>(6 * s)) += (k * dt * dt) * J.transpose() * P * J;
    });
}

// Which supports press at the iterate (touchState: the held matrix serves only the same set).
void Rod::NewtonStep::supportState(std::vector<int>& out) const {
    eachSupport([&](size_t s, const CouplingBody&, const BodySupport& p, double) {
        const cga::Vec3 stretch = supportStretch(s, p, V[s]);
        out.push_back(cga::dot(stretch, stretch) > 0 ? 1 : 0);
    });
}

// The supports' power on the bodies at the iterate, f_s . J_s V (<= 0: they take the kinetic
// energy of the body's motion into them, which the rod did not get).
double Rod::NewtonStep::supportPower() const {
    double power = 0;
    eachSupport([&](size_t s, const CouplingBody&, const BodySupport& p, double k) {
        power += k * cga::dot(supportStretch(s, p, V[s]), supportSpeed(s, p, V[s]));
    });
    return power;
}

}  // namespace cgarods
