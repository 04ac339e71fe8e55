// A Cosserat segment's strain and stress wrenches, and their derivatives (cosserat_internal.h).
// Segment s joins nodes a = s and b = s + 1; its strain twist is xi = 2 log(~M_a M_b) (the
// relative motor's logarithm: the motorLog kernel), constant along it, so e = xi / l - xi_rest / l
// is its strain and E = l/2 e^T C e its energy, C = diag(G J, E I_y, E I_z, E A, k G A, k G A).
// Under M_a -> M_a exp(1/2 d_a), M_b -> M_b exp(1/2 d_b) the relative motor moves by
// exp(1/2 (d_b - Ad(~M_rel) d_a)) on its right, so dxi = J_r^-1(xi) (d_b - Ad(~M_rel) d_a)
// (cosserat_se3.h). The wrench on b is then -J_r^-T sigma (sigma = C e, plus beta C de/dt) and
// on a the same wrench moved into a's frame by the relative motor (the motorOnWrench kernel),
// with the opposite sign: the segment's internal force is a wrench that its two nodes share.
#include <cmath>
#include <stdexcept>
#include <string>

#include "cosserat_internal.h"

namespace cgarods {

using detail::Mat6;
using detail::Vec6;

namespace {

Vec6 toVec6(const std::array<double, 6>& a) { return Eigen::Map<const Vec6>(a.data()); }

}  // namespace

CosseratRod::Internals::SegmentState CosseratRod::Internals::segmentState(const CosseratRod& rod, int s, const cga::Motor& Ma,
                                                                         const cga::Motor& Mb, const Vec6& Va, const Vec6& Vb) {
    const double l = rod.m_length;
    SegmentState st;
    st.rel = cga::reverse(Ma) * Mb;
    st.xi = detail::logTwist(st.rel);
    const Vec6 C = toVec6(rod.m_stiffness);
    const Vec6 e = st.xi / l - toVec6(rod.m_restStrain[static_cast<size_t>(s)]);
    st.sigma = C.cwiseProduct(e);
    if (const double beta = rod.m_settings.material.rayleighBeta(); beta > 0) {
        // de/dt = J_r^-1 (V_b - Ad(~M_rel) V_a) / l: a's twist seen in b's frame (motorOnTwist).
        const Vec6 rate =
            detail::rightJacobianInverseTimes(st.xi, Vb - detail::plucker(cga::apply(cga::reverse(st.rel), detail::twistOf(Va)))) / l;
        st.sigma += beta * C.cwiseProduct(rate);
    }
    st.g = detail::rightJacobianInverseTransposeTimes(st.xi, st.sigma);  // dE / d(d_b)
    st.energy = 0.5 * l * e.dot(C.cwiseProduct(e));
    return st;
}

void CosseratRod::Internals::addWrenches(const SegmentState& st, Vec6& Wa, Vec6& Wb) {
    Wb -= st.g;
    Wa += detail::plucker(cga::apply(st.rel, detail::wrenchOf(st.g)));  // motorOnWrench: A^T g
}

double CosseratRod::Internals::segmentWrenches(const CosseratRod& rod, int s, const cga::Motor& Ma, const cga::Motor& Mb,
                                               const Vec6& Va, const Vec6& Vb, Vec6& Wa, Vec6& Wb) {
    const SegmentState st = segmentState(rod, s, Ma, Mb, Va, Vb);
    addWrenches(st, Wa, Wb);
    return st.energy;
}

// The wrenches' derivative. With eta = d_b - A d_a (A = Ad(~M_rel)), dxi = J eta (J = J_r^-1),
// dsigma = C dxi / l and g = J^T sigma: dg = G eta, G = H J + J^T (C / l) J, H the derivative of
// J^T sigma in xi (cosserat_se3.h); W_b = -g; W_a = A^T g, whose A turns with the relative
// motor, dA = -ad_eta A, so d(A^T) g = -A^T Gamma(g) eta. The strain rate's dependence on the
// motors (beta's term at fixed velocities) is left out: its share is beta times the rate's
// against the strain's.
CosseratRod::Internals::Mat12 CosseratRod::Internals::segmentStiffness(const CosseratRod& rod, const SegmentState& st) {
    const Vec6 C = toVec6(rod.m_stiffness);
    const Mat6 J = detail::rightJacobianInverse(st.xi);
    const Mat6 G =
        detail::inverseJacobianTransposeDerivative(st.xi, st.sigma) * J + J.transpose() * (C / rod.m_length).asDiagonal() * J;
    const Mat6 A = detail::adjoint(cga::reverse(st.rel));
    const Mat6 AtGG = A.transpose() * (G - detail::bracketOfWrench(st.g));
    Mat12 K;
    K.topLeftCorner<6, 6>() = AtGG * A;
    K.topRightCorner<6, 6>() = -AtGG;
    K.bottomLeftCorner<6, 6>() = -G * A;
    K.bottomRightCorner<6, 6>() = G;
    return K;
}

CosseratRod::Internals::Mat12 CosseratRod::Internals::segmentStiffness(const CosseratRod& rod, int s, const cga::Motor& Ma,
                                                                       const cga::Motor& Mb, const Vec6& Va, const Vec6& Vb) {
    return segmentStiffness(rod, segmentState(rod, s, Ma, Mb, Va, Vb));
}

CosseratRod::Internals::Mat12 CosseratRod::Internals::segmentDamping(const CosseratRod& rod, int s, const cga::Motor& Ma,
                                                                     const cga::Motor& Mb) {
    Mat12 D = Mat12::Zero();
    const double beta = rod.m_settings.material.rayleighBeta();
    if (!(beta > 0)) return D;
    (void)s;
    const double l = rod.m_length;
    const cga::Motor rel = cga::reverse(Ma) * Mb;
    const Mat6 Jinv = detail::rightJacobianInverse(detail::logTwist(rel));
    // de/dt = B [V_a; V_b] with B = J_r^-1 [-Ad(~M_rel), 1] / l; the wrenches are -B^T l beta C
    // de/dt (the same J_r^-T and co-adjoint as the elastic stress: Ad(~M)^T is motorOnWrench).
    Eigen::Matrix<double, 6, 12> B;
    B << -Jinv * detail::adjoint(cga::reverse(rel)), Jinv;
    B /= l;
    const Vec6 C = toVec6(rod.m_stiffness);
    D = (l * beta) * B.transpose() * C.asDiagonal() * B;
    return D;
}

void CosseratRod::Internals::holdFor(CosseratRod& rod, double dt) {
    const size_t n = rod.m_motors.size();
    rod.m_heldMotor = rod.m_motors;
    rod.m_heldTwist.assign(n, cga::Twist{});
    for (const Drive& d : rod.m_drives) {
        const size_t i = static_cast<size_t>(d.node);
        const cga::Motor move = d.motion(rod.m_time + dt - d.start);
        if (!cga::isFinite(move))
            throw std::runtime_error("CosseratRod::step: the drive of node " + std::to_string(d.node) + " gave a non-finite motor");
        rod.m_heldMotor[i] = cga::normalised(move * d.from);
        rod.m_heldTwist[i] = detail::twistOf(detail::logTwist(cga::reverse(rod.m_motors[i]) * rod.m_heldMotor[i]) / dt);
    }
}

void CosseratRod::Internals::holdTwist(const CosseratRod& rod, int node, Vec6& V) {
    const int mask = rod.m_held[static_cast<size_t>(node)];
    if (!mask) return;
    const Vec6 held = detail::plucker(rod.m_heldTwist[static_cast<size_t>(node)]);
    for (int c = 0; c < 6; ++c)
        if (mask & (1 << c)) V[c] = held[c];
}

Vec6 CosseratRod::Internals::massDiagonal(const CosseratRod& rod, int node) {
    const size_t i = static_cast<size_t>(node);
    Vec6 d;
    d << rod.m_inertia[i][0], rod.m_inertia[i][1], rod.m_inertia[i][2], rod.m_mass[i], rod.m_mass[i], rod.m_mass[i];
    return d;
}

Mat6 CosseratRod::Internals::mass(const CosseratRod& rod, int node) { return massDiagonal(rod, node).asDiagonal(); }

Vec6 CosseratRod::Internals::gyroscopic(const CosseratRod& rod, int node, const Vec6& V) {
    const size_t i = static_cast<size_t>(node);
    const Eigen::Vector3d w = V.head<3>(), v = V.tail<3>();
    const Eigen::Vector3d Iw(rod.m_inertia[i][0] * w.x(), rod.m_inertia[i][1] * w.y(), rod.m_inertia[i][2] * w.z());
    Vec6 g;
    g << w.cross(Iw), rod.m_mass[i] * w.cross(v);
    return g;
}

Mat6 CosseratRod::Internals::gyroscopicDerivative(const CosseratRod& rod, int node, const Vec6& V) {
    const size_t i = static_cast<size_t>(node);
    const Eigen::Vector3d w = V.head<3>(), v = V.tail<3>();
    const Eigen::Vector3d I(rod.m_inertia[i][0], rod.m_inertia[i][1], rod.m_inertia[i][2]);
    const double m = rod.m_mass[i];
    Mat6 G = Mat6::Zero();
    // d(w x I w) = [w]x I dw - [I w]x dw; d(m w x v) = -m [v]x dw + m [w]x dv.
    G.topLeftCorner<3, 3>() = detail::hat(w) * I.asDiagonal() - detail::hat(I.cwiseProduct(w));
    G.bottomLeftCorner<3, 3>() = -m * detail::hat(v);
    G.bottomRightCorner<3, 3>() = m * detail::hat(w);
    return G;
}

Vec6 CosseratRod::Internals::loadWrench(const CosseratRod& rod, int node, const cga::Motor& M) {
    const size_t i = static_cast<size_t>(node);
    const cga::Rotor R = cga::rotorPart(M);
    const cga::Rotor Rinv{R.s, -R.e12, -R.e13, -R.e23};
    const double scale = rod.m_loadScale;  // a static solve's load step
    const cga::Vec3 f = cga::apply(Rinv, scale * (rod.m_mass[i] * rod.m_gravity + rod.m_loadForces[i]));
    const cga::Vec3& torque = rod.m_loadTorques[i];
    const bool turning = torque.x != 0 || torque.y != 0 || torque.z != 0;  // most nodes carry none
    const cga::Vec3 t = turning ? cga::apply(Rinv, scale * torque) : cga::Vec3{0, 0, 0};
    return (Vec6() << t.x, t.y, t.z, f.x, f.y, f.z).finished();
}

double CosseratRod::Internals::loadPotential(const CosseratRod& rod, const std::vector<cga::Motor>& M) {
    double p = 0;
    for (size_t i = 0; i < M.size(); ++i)
        p -= rod.m_loadScale * cga::dot(rod.m_mass[i] * rod.m_gravity + rod.m_loadForces[i], cga::location(M[i]));
    return p;
}

Mat6 CosseratRod::Internals::loadStiffness(const CosseratRod& rod, int node, const cga::Motor& M) {
    // A world vector seen in a frame turned by exp(1/2 d): R^T a -> R^T a + [R^T a]x d_w.
    const Vec6 W = loadWrench(rod, node, M);
    Mat6 K = Mat6::Zero();
    K.topLeftCorner<3, 3>() = -detail::hat(W.head<3>());
    K.bottomLeftCorner<3, 3>() = -detail::hat(W.tail<3>());
    return K;
}

double CosseratRod::Internals::wrenches(const CosseratRod& rod, const std::vector<cga::Motor>& M, const std::vector<Vec6>& V,
                                        std::vector<Vec6>& W, bool loads, std::vector<SegmentState>* states) {
    const int n = rod.nodeCount();
    W.assign(static_cast<size_t>(n), Vec6::Zero());
    if (states) states->resize(static_cast<size_t>(std::max(0, n - 1)));
    double energy = 0;
    for (int s = 0; s + 1 < n; ++s) {
        const size_t a = static_cast<size_t>(s), b = a + 1;
        const SegmentState st = segmentState(rod, s, M[a], M[b], V[a], V[b]);
        addWrenches(st, W[a], W[b]);
        energy += st.energy;
        if (states) (*states)[a] = st;
    }
    if (loads)
        for (int i = 0; i < n; ++i) W[static_cast<size_t>(i)] += loadWrench(rod, i, M[static_cast<size_t>(i)]);
    return energy;
}

}  // namespace cgarods
