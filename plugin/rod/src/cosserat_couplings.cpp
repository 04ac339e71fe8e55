// Contacts and holds inside the Cosserat rod's implicit step (cosserat_couplings.h): each is a
// force on the rod's end state with a potential, so the step stays the minimisation of its
// incremental potential that the line search relies on, and its exact derivative goes into
// Newton's block-tridiagonal matrix (a contact on segment s couples only nodes s and s + 1).
// A contact's force acts at a point of the segment's chord and is shared by its two nodes as
// pure forces (weights 1 - u and u): the same total force and moment about any point.
#include <cmath>
#include <stdexcept>
#include <string>

#include "cosserat_internal.h"

namespace cgarods {

using detail::Mat6;
using detail::Vec6;
using In = CosseratRod::Internals;
using Vec3d = Eigen::Vector3d;
using Mat3d = Eigen::Matrix3d;

namespace {

Vec3d eig(const cga::Vec3& v) { return {v.x, v.y, v.z}; }
Mat3d matrixOf(const std::array<double, 9>& m) { return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(m.data()); }
Mat3d rotation(const cga::Motor& M) { return matrixOf(cga::toMatrix(cga::rotorPart(M))); }

Vec3d contactPoint(const CosseratContact& c, const std::vector<cga::Motor>& M) {
    const size_t s = static_cast<size_t>(c.segment);
    return (1 - c.u) * eig(cga::location(M[s])) + c.u * eig(cga::location(M[s + 1]));
}

// A contact's force on the rod (world), its derivative -df/dx at the point, and its potential.
struct ContactForce {
    Vec3d f = Vec3d::Zero();
    Mat3d K = Mat3d::Zero();
    double potential = 0, normal = 0, endGap = 0;
};

// The friction bound's normal force: the contact's at the step's start, the rod not moving
// (delta = -n . v dt), so that the step's friction has a potential.
double frictionLoad(const CosseratContact& c, double dt) {
    const double kc = c.stiffness + c.damping / dt;
    const double delta = -cga::dot(c.normal, c.velocity) * dt;
    return std::max(0.0, (c.held - c.stiffness * c.gap - kc * delta) / (1 + kc * dt * dt * c.inverseMass));
}

ContactForce contactForce(const CosseratContact& c, double dt, const Vec3d& x0, const Vec3d& x) {
    ContactForce out;
    const Vec3d n = eig(c.normal);
    const Vec3d rel = x - x0 - dt * eig(c.velocity);  // the point's motion relative to the obstacle
    const double delta = n.dot(rel);
    // The spring (with backward Euler's damping c / dt) in series with the obstacle's compliance.
    const double kc = c.stiffness + c.damping / dt;
    const double series = 1 + kc * dt * dt * c.inverseMass;
    const double ke = kc / series;
    // The spring's force u, taken as max(0, u) rounded over |u| < eps = ke 1 um (quadratic
    // there: force and slope continuous, so Newton's matrix has no jump where a contact starts
    // or stops pressing; the cycling a dragged hose showed was the line search's, see
    // cosserat_solve.cpp). The rounding presses at most eps / 4 where the spring is just open.
    const double u = (c.held - c.stiffness * c.gap - kc * delta) / series, eps = ke * 1e-6;
    double F = 0, slope = 0;
    if (u >= eps) {
        F = u, slope = 1;
        out.potential = (u * u / 2 + eps * eps / 6) / ke;
    } else if (u > -eps) {
        F = (u + eps) * (u + eps) / (4 * eps), slope = (u + eps) / (2 * eps);
        out.potential = (u + eps) * (u + eps) * (u + eps) / (12 * eps * ke);
    }
    if (F > 0) {
        out.normal = F;
        out.f = F * n;
        out.K = (slope * ke) * n * n.transpose();
    }
    out.endGap = c.gap + delta + dt * dt * c.inverseMass * out.normal;
    // Coulomb's friction on the tangential motion, smoothed below stickSpeed (a spring of
    // bound / eps there); its potential is bound |t| - eps / 2 beyond. The obstacle's own
    // reply to the friction force is in series with that spring: full friction is reached when
    // the slide eps = stickSpeed dt + bound dt^2 w_t (the spring's and the obstacle's), so that a
    // light body dragged by the rod is not overshot.
    const double bound = c.friction * frictionLoad(c, dt);
    if (bound > 0) {
        const Mat3d P = Mat3d::Identity() - n * n.transpose();
        const Vec3d t = P * rel;
        const double eps = c.stickSpeed * dt + bound * dt * dt * c.tangentInverseMass, slide = t.norm();
        if (slide <= eps) {
            out.f -= (bound / eps) * t;
            out.K += (bound / eps) * P;
            out.potential += bound * slide * slide / (2 * eps);
        } else {
            const Vec3d dir = t / slide;
            out.f -= bound * dir;
            out.K += (bound / slide) * (P - dir * dir.transpose());
            out.potential += bound * (slide - eps / 2);
        }
    }
    return out;
}

// A hold's spring in series with the body's compliance: (1/k I + C)^-1.
Mat3d seriesStiffness(double k, const std::array<double, 9>& compliance) {
    Mat3d C = matrixOf(compliance);
    if (std::isfinite(k)) C += (1 / k) * Mat3d::Identity();
    return C.inverse();
}

// A hold's stiffness on (angle; location), 6 x 6: its springs in series with the body's whole
// compliance, the location's and the angle's coupled through the lever (a force at the point
// turns the body, a torque moves the point). Without `orientation`, the location's 3 x 3 only.
Mat6 holdStiffness(const CosseratHold& h) {
    Mat6 K = Mat6::Zero();
    if (!h.orientation) {
        K.bottomRightCorner<3, 3>() = seriesStiffness(h.stiffness, h.compliance);
        return K;
    }
    Mat6 C;
    const Mat3d coupling = matrixOf(h.couplingCompliance);
    C << matrixOf(h.angularCompliance), coupling.transpose(), coupling, matrixOf(h.compliance);
    if (std::isfinite(h.angularStiffness)) C.topLeftCorner<3, 3>() += (1 / h.angularStiffness) * Mat3d::Identity();
    if (std::isfinite(h.stiffness)) C.bottomRightCorner<3, 3>() += (1 / h.stiffness) * Mat3d::Identity();
    Mat6 inverse;
    if (!detail::invertByBlocks(C, inverse)) inverse.setConstant(NAN);  // singular: checkCouplings refuses it
    return inverse;
}

// The hold's angle: the rotation vector of R_node R_target^T (world).
Vec3d holdAngle(const CosseratHold& h, const cga::Motor& M) {
    cga::Motor rel = cga::toMotor(cga::rotorPart(M)) * cga::reverse(cga::toMotor(h.targetFrame));
    if (rel.s < 0) rel = {-rel.s, -rel.e12, -rel.e13, -rel.e23, -rel.e1inf, -rel.e2inf, -rel.e3inf, -rel.e123inf};  // the shorter way round
    return detail::logTwist(rel).head<3>();
}

struct HoldForce {
    Vec3d f = Vec3d::Zero(), tau = Vec3d::Zero();
    Mat6 K = Mat6::Zero();  // on (angle; location), world
    double potential = 0;
};

HoldForce holdForce(const CosseratHold& h, const Mat6& K, const cga::Motor& M) {
    HoldForce out;
    out.K = K;
    Vec6 x;
    x << (h.orientation ? holdAngle(h, M) : Vec3d::Zero()), eig(cga::location(M)) - eig(h.target);
    const Vec6 w = -out.K * x;
    out.tau = w.head<3>();
    out.f = w.tail<3>();
    out.potential = 0.5 * x.dot(out.K * x);
    return out;
}

[[noreturn]] void bad(const char* what, size_t k, const char* field, const std::string& why) {
    throw std::invalid_argument(std::string("CosseratRod::step: ") + what + "[" + std::to_string(k) + "]." + field + ": " + why);
}

bool finite(const cga::Vec3& v) { return cga::isFinite(v); }

}  // namespace

void In::checkCouplings(const CosseratRod& rod, const CosseratCouplings& couplings) {
    for (size_t k = 0; k < couplings.contacts.size(); ++k) {
        const CosseratContact& c = couplings.contacts[k];
        if (c.segment < 0 || c.segment >= rod.segmentCount()) bad("contacts", k, "segment", "not a segment of the rod");
        if (!(c.u >= 0 && c.u <= 1)) bad("contacts", k, "u", "must be in [0, 1]");
        if (!finite(c.normal) || std::abs(cga::norm(c.normal) - 1) > 1e-6) bad("contacts", k, "normal", "must be a unit vector");
        if (!std::isfinite(c.gap)) bad("contacts", k, "gap", "must be finite");
        if (!finite(c.velocity)) bad("contacts", k, "velocity", "must be finite");
        if (!(c.stiffness > 0) || !std::isfinite(c.stiffness)) bad("contacts", k, "stiffness", "must be finite and > 0");
        if (!(c.damping >= 0) || !std::isfinite(c.damping)) bad("contacts", k, "damping", "must be finite and >= 0");
        if (!(c.inverseMass >= 0) || !std::isfinite(c.inverseMass)) bad("contacts", k, "inverseMass", "must be finite and >= 0");
        if (!(c.tangentInverseMass >= 0) || !std::isfinite(c.tangentInverseMass))
            bad("contacts", k, "tangentInverseMass", "must be finite and >= 0");
        if (!(c.held >= 0) || !std::isfinite(c.held)) bad("contacts", k, "held", "must be finite and >= 0");
        if (!(c.friction >= 0) || !std::isfinite(c.friction)) bad("contacts", k, "friction", "must be finite and >= 0");
        if (!(c.stickSpeed > 0) || !std::isfinite(c.stickSpeed)) bad("contacts", k, "stickSpeed", "must be finite and > 0");
    }
    for (size_t k = 0; k < couplings.holds.size(); ++k) {
        const CosseratHold& h = couplings.holds[k];
        if (h.node < 0 || h.node >= rod.nodeCount()) bad("holds", k, "node", "not a node of the rod");
        if (!finite(h.target)) bad("holds", k, "target", "must be finite");
        if (!(h.stiffness > 0)) bad("holds", k, "stiffness", "must be > 0");
        if (!(h.angularStiffness > 0)) bad("holds", k, "angularStiffness", "must be > 0");
        for (double x : h.compliance)
            if (!std::isfinite(x)) bad("holds", k, "compliance", "must be finite");
        for (double x : h.angularCompliance)
            if (!std::isfinite(x)) bad("holds", k, "angularCompliance", "must be finite");
        for (double x : h.couplingCompliance)
            if (!std::isfinite(x)) bad("holds", k, "couplingCompliance", "must be finite");
        if (!std::isfinite(seriesStiffness(h.stiffness, h.compliance).sum()))
            bad("holds", k, "compliance", "singular with an infinite stiffness: nothing bounds the force");
        if (h.orientation) {
            const cga::Rotor& R = h.targetFrame;
            const double q = R.s * R.s + R.e12 * R.e12 + R.e13 * R.e13 + R.e23 * R.e23;
            if (!std::isfinite(q) || std::abs(q - 1) > 1e-6) bad("holds", k, "targetFrame", "must be a unit rotor");
            if (!std::isfinite(seriesStiffness(h.angularStiffness, h.angularCompliance).sum()) ||
                !std::isfinite(holdStiffness(h).sum()))
                bad("holds", k, "angularCompliance", "singular with an infinite stiffness: nothing bounds the torque");
        }
    }
}

double In::couplingRoundOff(const CosseratCouplings& couplings, const std::vector<Mat6>& holdK, const std::vector<cga::Motor>& M) {
    double out = 0;
    for (const CosseratContact& c : couplings.contacts)
        out = std::max(out, c.stiffness * (eig(cga::location(M[static_cast<size_t>(c.segment)])).norm() + 1));
    for (size_t k = 0; k < couplings.holds.size(); ++k)
        out = std::max(out, holdK[k].cwiseAbs().maxCoeff() * (eig(couplings.holds[k].target).norm() + 1));
    return 1e-14 * out;
}

std::vector<Mat6> In::holdStiffnesses(const CosseratCouplings& couplings) {
    std::vector<Mat6> out;
    out.reserve(couplings.holds.size());
    for (const CosseratHold& h : couplings.holds) out.push_back(holdStiffness(h));
    return out;
}

double In::couplingWrenches(const CosseratCouplings& couplings, const std::vector<Mat6>& holdK, double dt,
                            const std::vector<cga::Motor>& M0, const std::vector<cga::Motor>& M, std::vector<Vec6>& W) {
    double potential = 0;
    for (const CosseratContact& c : couplings.contacts) {
        const ContactForce cf = contactForce(c, dt, contactPoint(c, M0), contactPoint(c, M));
        potential += cf.potential;
        const size_t a = static_cast<size_t>(c.segment), b = a + 1;
        W[a].tail<3>() += rotation(M[a]).transpose() * ((1 - c.u) * cf.f);
        W[b].tail<3>() += rotation(M[b]).transpose() * (c.u * cf.f);
    }
    for (size_t k = 0; k < couplings.holds.size(); ++k) {
        const CosseratHold& h = couplings.holds[k];
        const size_t i = static_cast<size_t>(h.node);
        const HoldForce hf = holdForce(h, holdK[k], M[i]);
        potential += hf.potential;
        const Mat3d Rt = rotation(M[i]).transpose();
        W[i].head<3>() += Rt * hf.tau;
        W[i].tail<3>() += Rt * hf.f;
    }
    return potential;
}

void In::addCouplingStiffness(const CosseratCouplings& couplings, const std::vector<Mat6>& holdK, double dt,
                              const std::vector<cga::Motor>& M0, const std::vector<cga::Motor>& M,
                              const std::vector<Mat6>& move, CosseratChainSystem& A) {
    for (const CosseratContact& c : couplings.contacts) {
        const ContactForce cf = contactForce(c, dt, contactPoint(c, M0), contactPoint(c, M));
        const size_t s = static_cast<size_t>(c.segment);
        const Mat3d R[2] = {rotation(M[s]), rotation(M[s + 1])};
        const double w[2] = {1 - c.u, c.u};
        // The node p's body force w_p R_p^T f: its motion dx = sum_q w_q R_q dv_q through f,
        // and its own turn through R_p^T (a world force seen from a turning frame, as a load).
        Mat12 K = Mat12::Zero();
        for (int p = 0; p < 2; ++p) {
            for (int q = 0; q < 2; ++q) K.block<3, 3>(6 * p + 3, 6 * q + 3) = w[p] * w[q] * R[p].transpose() * cf.K * R[q];
            K.block<3, 3>(6 * p + 3, 6 * p) -= detail::hat(R[p].transpose() * (w[p] * cf.f));
        }
        A.addPair(s, K, move[s], move[s + 1]);
    }
    for (size_t k = 0; k < couplings.holds.size(); ++k) {
        const CosseratHold& h = couplings.holds[k];
        const size_t i = static_cast<size_t>(h.node);
        const HoldForce hf = holdForce(h, holdK[k], M[i]);
        const Mat3d R = rotation(M[i]), Rt = R.transpose();
        // d theta = R dw near the target (the angle's Jacobian taken as the identity: Newton's
        // matrix, not the residual, is approximate there) and dx = R dv; the world force and
        // torque seen from the turning frame add the -hat terms, as a load's.
        Mat6 K;
        for (int p = 0; p < 2; ++p)
            for (int q = 0; q < 2; ++q) K.block<3, 3>(3 * p, 3 * q) = Rt * hf.K.block<3, 3>(3 * p, 3 * q) * R;
        K.block<3, 3>(3, 0) -= detail::hat(Rt * hf.f);
        if (h.orientation) K.block<3, 3>(0, 0) -= detail::hat(Rt * hf.tau);
        A.D[i] += K * move[i];
    }
}

void In::couplingResults(const CosseratRod&, CosseratCouplings& couplings, double dt, const std::vector<cga::Motor>& M0,
                         const std::vector<cga::Motor>& M) {
    for (CosseratContact& c : couplings.contacts) {
        const ContactForce cf = contactForce(c, dt, contactPoint(c, M0), contactPoint(c, M));
        c.force = cf.normal;
        c.endGap = cf.endGap;
        const Vec3d J = dt * cf.f;
        c.impulse = {J.x(), J.y(), J.z()};
    }
    for (CosseratHold& h : couplings.holds) {
        const HoldForce hf = holdForce(h, holdStiffness(h), M[static_cast<size_t>(h.node)]);
        h.impulse = {dt * hf.f.x(), dt * hf.f.y(), dt * hf.f.z()};
        h.angularImpulse = {dt * hf.tau.x(), dt * hf.tau.y(), dt * hf.tau.z()};
    }
}

}  // namespace cgarods
