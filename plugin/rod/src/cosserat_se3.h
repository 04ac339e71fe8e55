// The Cosserat rod's linear algebra on twists and wrenches in Plucker form (private: not
// installed): 6-vectors (w; v) for twists and (tau; f) for wrenches, as cga::toPlucker orders
// them, and the 6 x 6 matrices the rod's derivatives need. The CGA operations themselves (the
// motor log, the adjoint on a twist and a wrench) are the Gaalop kernels through cga::log and
// cga::apply; this file is the part with no CGA in it: SE(3)'s right Jacobian of the exponential
// and its inverse (the derivative of the motor log), the adjoint as a matrix, and the conversions.
#pragma once

#include <Eigen/Dense>

#include "cga/elements.h"

namespace cgarods::detail {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

inline Vec6 plucker(const cga::Twist& T) {
    const cga::Vec3 w = cga::angular(T), v = cga::linear(T);
    return (Vec6() << w.x, w.y, w.z, v.x, v.y, v.z).finished();
}
inline Vec6 plucker(const cga::Wrench& W) {
    const cga::Vec3 t = cga::torque(W), f = cga::force(W);
    return (Vec6() << t.x, t.y, t.z, f.x, f.y, f.z).finished();
}
inline cga::Twist twistOf(const Vec6& p) { return cga::twist({p[0], p[1], p[2]}, {p[3], p[4], p[5]}); }
inline cga::Wrench wrenchOf(const Vec6& p) { return cga::wrench({p[0], p[1], p[2]}, {p[3], p[4], p[5]}); }

/// The strain twist xi of a unit motor M, exp(1/2 xi) = M (twice the log: the body twist that
/// carries the identity to M in unit time), in Plucker form.
inline Vec6 logTwist(const cga::Motor& M) { return 2.0 * plucker(cga::log(M)); }

/// SE(3)'s right Jacobian J_r(xi): exp(1/2 (xi + d)) = exp(1/2 xi) exp(1/2 J_r(xi) d) to first
/// order, in (w; v) form: [[J(w), 0], [Q_r, J(w)]] with SO(3)'s J(w) and Q_r(v, w) = Q(-v, -w)
/// of T. D. Barfoot, "State Estimation for Robotics" (2017), eq. 7.86 (series below 0.1 rad).
Mat6 rightJacobian(const Vec6& xi);
/// Its inverse, the derivative of the log: log(M exp(1/2 d)) = 1/2 (xi + J_r^-1(xi) d) to
/// first order for M = exp(1/2 xi).
Mat6 rightJacobianInverse(const Vec6& xi);
/// J_r^-1(xi) x and J_r^-1(xi)^T y without the matrix (cross products only): what a residual
/// needs of the log's derivative, a fifth of the matrix's cost.
Vec6 rightJacobianInverseTimes(const Vec6& xi, const Vec6& x);
Vec6 rightJacobianInverseTransposeTimes(const Vec6& xi, const Vec6& y);
/// A 6 x 6 matrix's inverse by its 3 x 3 blocks [P Q; R S] (turn; move): P^-1 and the Schur
/// complement's inverse in closed form, a third of a pivoted LU's cost, for the blocks the rod
/// inverts (a mass plus a stiffness; a compliance), whose P and complement are far from
/// singular; pivoted LU where either's determinant is below 1e-12 of its scale's cube. False
/// when singular or non-finite.
bool invertByBlocks(const Mat6& D, Mat6& out);
/// Ad_M as a matrix: plucker(apply(M, T)) = adjoint(M) plucker(T), [[R, 0], [t^ R, R]] for
/// M = T(t) R. The co-adjoint on a wrench (apply(M, W)) is adjoint(~M)^T.
Mat6 adjoint(const cga::Motor& M);
/// [a]x, the cross-product matrix.
Eigen::Matrix3d hat(const Eigen::Vector3d& a);
/// ad_x, the twists' Lie bracket as a matrix, [[w^, 0], [v^, w^]] for x = (w; v): the
/// derivative of Ad(exp(1/2 t x)) at t = 0.
Mat6 ad(const Vec6& x);
/// Gamma(g) with ad_e^T g = Gamma(g) e for every twist e: [[tau^, f^], [f^, 0]], g = (tau; f).
Mat6 bracketOfWrench(const Vec6& g);
/// The derivative of J_r^-1(xi)^T sigma in xi (a 6 x 6 matrix H: d(J_r^-1^T) sigma = H dxi),
/// from J_r^-1 = sum_n B_n ad_xi^n / n! (the Bernoulli numbers: 1 + ad/2 + ad^2/12 - ad^4/720 +
/// ad^6/30240) term by term, d(ad^n) = sum_k ad^k ad_dxi ad^(n-1-k), with as many terms as keep
/// it within 1e-6 of the whole (two below 0.1 rad, four below 0.3, six above: 1e-8 at 0.6 rad).
Mat6 inverseJacobianTransposeDerivative(const Vec6& xi, const Vec6& sigma);

}  // namespace cgarods::detail
