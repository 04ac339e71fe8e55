// Constructing, converting, transforming and measuring the typed elements of cga/types.h.
//
// The hot operations (motor applied to a point, motor composition, screw location, distances,
// twists, wrenches, the motor exponential) call the Gaalop-generated kernels of cga/kernels/;
// the rest go through the reference multivector (multivector.h).
//
// Errors: functions that build an element from user values (rotor, plane, sphere, ...) throw
// std::invalid_argument naming the bad argument (zero axis, zero-length normal, non-finite
// number). exp and log throw std::domain_error on non-finite input. No function returns a NaN
// that it made itself; the kernels themselves do not check (they are the inner loop).
#pragma once

#include <array>
#include <cmath>

#include "cga/kernels.h"
#include "cga/multivector.h"
#include "cga/types.h"

namespace cga {

// --- Vec3 arithmetic -----------------------------------------------------------------------

inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
inline Vec3 operator*(double s, const Vec3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline Vec3 operator*(const Vec3& a, double s) { return s * a; }
inline double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
/// True if all three coordinates are finite.
inline bool isFinite(const Vec3& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

// --- Conversions to and from the full multivector -------------------------------------------

Multivector toMultivector(const Point& a);
Multivector toMultivector(const Sphere& a);
Multivector toMultivector(const SphereOpns& a);
Multivector toMultivector(const Plane& a);
Multivector toMultivector(const PlaneOpns& a);
Multivector toMultivector(const Line& a);
Multivector toMultivector(const LineOpns& a);
Multivector toMultivector(const Circle& a);
Multivector toMultivector(const CircleOpns& a);
Multivector toMultivector(const PointPair& a);
Multivector toMultivector(const PointPairOpns& a);
Multivector toMultivector(const Rotor& a);
Multivector toMultivector(const Translator& a);
Multivector toMultivector(const Motor& a);
Multivector toMultivector(const Twist& a);
Multivector toMultivector(const Wrench& a);

/// The blades of m that T holds; the other blades are dropped.
template <class T>
T fromMultivector(const Multivector& m);
#define CGA_DECLARE_FROM(Type) \
    template <>            \
    Type fromMultivector<Type>(const Multivector& m);
CGA_DECLARE_FROM(Point)
CGA_DECLARE_FROM(Sphere)
CGA_DECLARE_FROM(SphereOpns)
CGA_DECLARE_FROM(Plane)
CGA_DECLARE_FROM(PlaneOpns)
CGA_DECLARE_FROM(Line)
CGA_DECLARE_FROM(LineOpns)
CGA_DECLARE_FROM(Circle)
CGA_DECLARE_FROM(CircleOpns)
CGA_DECLARE_FROM(PointPair)
CGA_DECLARE_FROM(PointPairOpns)
CGA_DECLARE_FROM(Rotor)
CGA_DECLARE_FROM(Translator)
CGA_DECLARE_FROM(Motor)
CGA_DECLARE_FROM(Twist)
CGA_DECLARE_FROM(Wrench)
#undef CGA_DECLARE_FROM

// --- Construction ----------------------------------------------------------------------------

/// The conformal point of x (Table 1). Throws on non-finite x.
Point point(const Vec3& x);
/// The Euclidean point of P, x = (e1, e2, e3) / e0. Throws if P is at infinity (e0 = 0).
Vec3 euclidean(const Point& P);
/// Sphere of centre c and radius r >= 0 (Table 1). Throws on r < 0 or non-finite values.
Sphere sphere(const Vec3& c, double r);
/// Centre of a sphere (e0 != 0).
Vec3 center(const Sphere& S);
/// Squared radius of a sphere (e0 != 0); negative for an imaginary sphere.
double radiusSquared(const Sphere& S);
/// Plane {x : x . n = d} with the normal n normalised. Throws on a zero-length normal.
Plane plane(const Vec3& n, double d);
/// IPNS line pi1 ^ pi2, the intersection of two planes (Table 1).
Line line(const Plane& a, const Plane& b);
/// IPNS circle s1 ^ s2, the intersection of two spheres (Table 1).
Circle circle(const Sphere& a, const Sphere& b);
/// IPNS point pair s1 ^ s2 ^ s3 (Table 1).
PointPair pointPair(const Sphere& a, const Sphere& b, const Sphere& c);
/// OPNS sphere through four points, x1 ^ x2 ^ x3 ^ x4.
SphereOpns sphereThrough(const Point& a, const Point& b, const Point& c, const Point& d);
/// OPNS plane through three points, x1 ^ x2 ^ x3 ^ einf.
PlaneOpns planeThrough(const Point& a, const Point& b, const Point& c);
/// OPNS line through two points, x1 ^ x2 ^ einf (Gaalop kernel).
LineOpns lineThrough(const Point& a, const Point& b);
/// OPNS circle through three points, x1 ^ x2 ^ x3.
CircleOpns circleThrough(const Point& a, const Point& b, const Point& c);
/// OPNS point pair of two points, x1 ^ x2.
PointPairOpns pointPairOf(const Point& a, const Point& b);

// IPNS <-> OPNS: opns = *ipns = ipns I^-1 and ipns = opns I (see dual()).
SphereOpns toOpns(const Sphere& a);
Sphere toIpns(const SphereOpns& a);
PlaneOpns toOpns(const Plane& a);
Plane toIpns(const PlaneOpns& a);
LineOpns toOpns(const Line& a);
Line toIpns(const LineOpns& a);
CircleOpns toOpns(const Circle& a);
Circle toIpns(const CircleOpns& a);
PointPairOpns toOpns(const PointPair& a);
PointPair toIpns(const PointPairOpns& a);

/// Rotor turning by `angle` (rad) about `axis` (right-handed; need not be unit length). Throws
/// on a zero or non-finite axis or a non-finite angle.
Rotor rotor(const Vec3& axis, double angle);
/// Translator by t (eq. 2). Throws on non-finite t.
Translator translator(const Vec3& t);
/// The motor of a rotor or a translator.
Motor toMotor(const Rotor& R);
Motor toMotor(const Translator& T);
/// Motor M = R T of eq. (4): translates by t, then turns about the origin.
Motor motor(const Rotor& R, const Translator& T);
/// Motor that turns by R about the origin, then translates by t: the screw whose location
/// S e0 ~S is t and whose frame is turned by R.
Motor rigidMotion(const Rotor& R, const Vec3& t);
/// Screw motion about the line through `pointOnAxis` along `axis`: turn by `angle` (rad) and
/// slide `slide` (m) along the axis (section 5.1: any axis in space). Throws on a zero axis.
Motor screwMotion(const Vec3& pointOnAxis, const Vec3& axis, double angle, double slide);

/// Composition A B: apply B first, then A (Gaalop kernel).
inline Motor operator*(const Motor& a, const Motor& b) { return kernels::composeMotors(a, b); }
/// Reverse ~M; for a unit motor, its inverse.
inline Motor reverse(const Motor& M) { return {M.s, -M.e12, -M.e13, -M.e23, -M.e1inf, -M.e2inf, -M.e3inf, M.e123inf}; }
/// M ~M: 1 for a unit motor (its scalar part; the rest is zero for any rotor times translator).
inline double normSquared(const Motor& M) { return M.s * M.s + M.e12 * M.e12 + M.e13 * M.e13 + M.e23 * M.e23; }
/// M scaled to a unit motor (Euclidean part normalised, einf part made orthogonal to it).
/// Throws if M has no rotational part (M ~M = 0) or is non-finite.
Motor normalised(const Motor& M);
/// True if all coefficients are finite.
inline bool isFinite(const Motor& M) {
    return std::isfinite(M.s) && std::isfinite(M.e12) && std::isfinite(M.e13) && std::isfinite(M.e23) &&
           std::isfinite(M.e1inf) && std::isfinite(M.e2inf) && std::isfinite(M.e3inf) && std::isfinite(M.e123inf);
}
/// The rotor part R of a unit motor M = T R (rigidMotion's convention).
inline Rotor rotorPart(const Motor& M) { return {M.s, M.e12, M.e13, M.e23}; }
/// The translation t of a unit motor M = T(t) R, i.e. its location.
Vec3 translationPart(const Motor& M);

// --- Applying motors -------------------------------------------------------------------------

/// M x ~M for a unit motor and a Euclidean point (Gaalop kernel).
inline Vec3 apply(const Motor& M, const Vec3& x) { return kernels::applyMotorToPoint(M, x); }
/// M X ~M for any typed element X (eq. 1).
template <class T>
T apply(const Motor& M, const T& X) {
    return fromMultivector<T>(gp(gp(toMultivector(M), toMultivector(X)), reverse(toMultivector(M))));
}
/// M T ~M for a unit motor and a twist: the adjoint Ad_M, which moves a body twist of a frame
/// into the frame M is taken from (Gaalop kernel). With ~M, the other way.
inline Twist apply(const Motor& M, const Twist& T) { return kernels::motorOnTwist(M, T); }
/// M W ~M for a unit motor and a wrench: the wrench moved as a rigid body moves it (the
/// co-adjoint; Gaalop kernel).
inline Wrench apply(const Motor& M, const Wrench& W) { return kernels::motorOnWrench(M, W); }
/// The location of a screw, S e0 ~S (eq. 19), for a unit motor (Gaalop kernel).
inline Vec3 location(const Motor& S) { return kernels::screwLocation(S); }

// --- Twists and wrenches ---------------------------------------------------------------------

/// Twist bivector -(i w + v einf) from angular velocity w (rad/s) and linear velocity v (m/s) of
/// the origin (the Plücker twist of eq. 6).
inline Twist twist(const Vec3& w, const Vec3& v) { return kernels::twistFromVectors(w, v); }
/// Twist of a screw (eq. 5, 6): unit axis direction s through point b, pitch h (m/rad),
/// angular speed omega (rad/s). Throws on a zero axis.
Twist twistOfScrew(const Vec3& s, const Vec3& b, double h, double omega);
/// Angular velocity w of a twist.
inline Vec3 angular(const Twist& T) { return {-T.e23, T.e13, -T.e12}; }
/// Linear velocity v of a twist.
inline Vec3 linear(const Twist& T) { return {-T.e1inf, -T.e2inf, -T.e3inf}; }
/// The 6x1 Plücker form (w; v) of eq. (6), and back.
std::array<double, 6> toPlucker(const Twist& T);
Twist twistFromPlucker(const std::array<double, 6>& p);

/// Wrench bivector i tau + e0 f from torque tau (N m) and force f (N) (eq. 8, 9).
inline Wrench wrench(const Vec3& tau, const Vec3& f) { return kernels::wrenchFromVectors(tau, f); }
/// Torque of a wrench.
inline Vec3 torque(const Wrench& W) { return {W.e23, -W.e13, W.e12}; }
/// Force of a wrench.
inline Vec3 force(const Wrench& W) { return {-W.e10, -W.e20, -W.e30}; }
/// The 6x1 form (tau; f) of eq. (8), and back.
std::array<double, 6> toPlucker(const Wrench& W);
Wrench wrenchFromPlucker(const std::array<double, 6>& p);
/// The power W . T = tau . w + f . v (W/s: J/s).
double power(const Wrench& W, const Twist& T);

inline Twist operator*(double s, const Twist& T) {
    return {s * T.e12, s * T.e13, s * T.e23, s * T.e1inf, s * T.e2inf, s * T.e3inf};
}
inline Twist operator+(const Twist& a, const Twist& b) {
    return {a.e12 + b.e12, a.e13 + b.e13, a.e23 + b.e23, a.e1inf + b.e1inf, a.e2inf + b.e2inf, a.e3inf + b.e3inf};
}

/// exp(B) of a twist-shaped bivector in closed form: exact at zero rotation, no division by a
/// small angle (series below 1e-3 rad). exp(0.5 * dt * T) is the screw increment of eq. (11).
/// Throws std::domain_error on non-finite B.
Motor exp(const Twist& B);
/// The logarithm: the bivector B with exp(B) = M up to sign, choosing the shorter rotation
/// (|angle| <= pi), by the motorLog kernel. M must be unit (it is scaled by its norm first).
/// Throws std::domain_error on a non-finite or zero motor.
Twist log(const Motor& M);

// --- Distances -------------------------------------------------------------------------------

/// Signed distance of x from a normalised plane (positive on the normal's side), pi . P (eq. 19).
inline double signedDistance(const Plane& pl, const Vec3& x) {
    return kernels::planePointDistance(pl, kernels::pointFromCoordinates(x));
}
/// Signed distance of x from a sphere's surface (positive outside), from P . S.
double signedDistance(const Vec3& x, const Sphere& S);
/// Signed distance between two spheres' surfaces (negative when they overlap), from S1 . S2.
double signedDistance(const Sphere& a, const Sphere& b);

// --- Frames ----------------------------------------------------------------------------------

/// The rotor R minimising sum_k w_k |R a_k ~R - b_k|^2 (weights may be null: all 1), by Horn's
/// quaternion eigenvector method. Needed by stiffness warping (rotation of an element's rest
/// frame onto its deformed frame). Degenerate input (n = 0, all vectors zero) gives the identity;
/// collinear input gives a rotor that maps the line correctly (the turn about it is arbitrary).
/// Throws on non-finite input.
Rotor bestRotor(const Vec3* from, const Vec3* to, const double* weights, int n);
/// The rotor R maximising trace(m(R)^T A) for a 3 x 3 matrix A (row-major): for det A > 0 the
/// rotation of A's polar decomposition A = R S, e.g. of a deformation gradient; for an inverted
/// A (det A < 0) the nearest proper rotation. Warm-started from `start`: Newton's method on
/// rotations (quadratic: one or two iterations when A changes little between calls), with the
/// step of Mueller et al. 2016 ("A robust method to extract the rotational part of
/// deformations") where Newton's is not a step uphill, until the step is below `tolerance` (rad)
/// or after `maxIterations`. Horn's exact method (bestRotor) answers instead for an inverted or
/// flat A (det A <= 0), when the iteration ends on the saddle of a half turn
/// (trace(m(R)^T A) <= 0), and when maxIterations did not converge. Never NaN:
/// A = 0 returns `start`; non-finite A throws.
Rotor polarRotor(const std::array<double, 9>& A, const Rotor& start = Rotor{}, int maxIterations = 20,
                 double tolerance = 1e-13);
/// The rotation matrix (row-major) of a unit rotor: R x ~R = m x.
std::array<double, 9> toMatrix(const Rotor& R);
/// R x ~R.
Vec3 apply(const Rotor& R, const Vec3& x);

}  // namespace cga
