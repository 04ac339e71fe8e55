// Typed value elements of the 5D conformal geometric algebra (paper, section 3).
//
// Basis and metric: e1, e2, e3 (Euclidean, e_i^2 = 1), e0 (origin) and einf (infinity), with
// e0^2 = einf^2 = 0 and e0 . einf = -1. This is Gaalop's "cga" algebra.
//
// Every element is a plain aggregate of doubles whose fields are named after the blades they
// hold (klein's style): `Motor::e1inf` is the coefficient of e1^einf. The full multivector, in
// Gaalop's blade order, is `cga::Multivector` (multivector.h); `toMultivector`/`fromMultivector`
// in elements.h convert.
//
// Sign conventions, fixed once for the whole project:
//  - Point     P = x + 1/2 x^2 einf + e0 (Table 1, IPNS). A point is normalised when e0 = 1.
//  - Sphere    S = C - 1/2 r^2 einf (IPNS). P . S = 1/2 (r^2 - |x - c|^2): positive inside.
//  - Plane     pi = n + d einf (IPNS), the plane {x : x . n = d}. P . pi = x . n - d.
//  - Rotor     R = cos(phi/2) - sin(phi/2) (i n), i = e1^e2^e3: turns by +phi about the unit axis
//              n, right-handed (about +z, +x turns towards +y). Same as eq. (3) with l = -i n.
//  - Translator T = 1 - 1/2 t einf (eq. 2): translates by +t.
//  - Motor     any product of rotors and translators; X' = M X ~M (eq. 1). A motor is unit when
//              M ~M = 1.
//  - Twist     T = -(i w + v einf) (the bivector of eq. 7): w angular velocity (rad/s), v linear
//              velocity (m/s). exp(1/2 T dt) turns by |w| dt about w and translates by v dt. The
//              paper writes einf v; we write v einf = v ^ einf = -einf v, which is the order that
//              makes exp(1/2 T dt) translate by +v dt with the translator of eq. (2).
//  - Wrench    W = i tau + e0 f (eq. 9): tau torque (N m), f force (N). Then the scalar W . T
//              is the power tau . w + f . v.
#pragma once

namespace cga {

/// A Euclidean 3-vector (coordinates in m, or any 3D quantity).
struct Vec3 {
    double x = 0, y = 0, z = 0;
};

/// Conformal point (IPNS vector), P = x + 1/2 x^2 einf + e0.
struct Point {
    double e1 = 0, e2 = 0, e3 = 0, einf = 0, e0 = 0;
};

/// Sphere (IPNS vector), S = C - 1/2 r^2 einf; r^2 < 0 is an imaginary sphere.
struct Sphere {
    double e1 = 0, e2 = 0, e3 = 0, einf = 0, e0 = 0;
};

/// Sphere, OPNS quadvector S* = x1 ^ x2 ^ x3 ^ x4 (Table 1).
struct SphereOpns {
    double e123inf = 0, e1230 = 0, e12inf0 = 0, e13inf0 = 0, e23inf0 = 0;
};

/// Plane, OPNS quadvector pi* = x1 ^ x2 ^ x3 ^ einf (Table 1).
struct PlaneOpns {
    double e123inf = 0, e12inf0 = 0, e13inf0 = 0, e23inf0 = 0;
};

/// Plane (IPNS vector), pi = n + d einf; normalised (Hesse form) when |n| = 1.
struct Plane {
    double e1 = 0, e2 = 0, e3 = 0, einf = 0;
};

/// Line, IPNS bivector L = pi1 ^ pi2.
struct Line {
    double e12 = 0, e13 = 0, e1inf = 0, e23 = 0, e2inf = 0, e3inf = 0;
};

/// Line, OPNS trivector L* = x1 ^ x2 ^ einf.
struct LineOpns {
    double e12inf = 0, e13inf = 0, e1inf0 = 0, e23inf = 0, e2inf0 = 0, e3inf0 = 0;
};

/// Circle, IPNS bivector Z = s1 ^ s2 (all ten bivector blades, Gaalop order).
struct Circle {
    double e12 = 0, e13 = 0, e1inf = 0, e10 = 0, e23 = 0, e2inf = 0, e20 = 0, e3inf = 0, e30 = 0,
           einf0 = 0;
};

/// Circle, OPNS trivector Z* = x1 ^ x2 ^ x3 (all ten trivector blades, Gaalop order).
struct CircleOpns {
    double e123 = 0, e12inf = 0, e120 = 0, e13inf = 0, e130 = 0, e1inf0 = 0, e23inf = 0, e230 = 0,
           e2inf0 = 0, e3inf0 = 0;
};

/// Point pair, IPNS trivector Pp = s1 ^ s2 ^ s3.
struct PointPair {
    double e123 = 0, e12inf = 0, e120 = 0, e13inf = 0, e130 = 0, e1inf0 = 0, e23inf = 0, e230 = 0,
           e2inf0 = 0, e3inf0 = 0;
};

/// Point pair, OPNS bivector Pp* = x1 ^ x2.
struct PointPairOpns {
    double e12 = 0, e13 = 0, e1inf = 0, e10 = 0, e23 = 0, e2inf = 0, e20 = 0, e3inf = 0, e30 = 0,
           einf0 = 0;
};

/// Rotor R = cos(phi/2) - sin(phi/2) i n (eq. 3). Identity by default.
struct Rotor {
    double s = 1, e12 = 0, e13 = 0, e23 = 0;
};

/// Translator T = 1 - 1/2 t einf (eq. 2). Identity by default.
struct Translator {
    double s = 1, e1inf = 0, e2inf = 0, e3inf = 0;
};

/// Motor (screw) M = R T (eq. 4): the even blades a rigid motion uses. Identity by default.
struct Motor {
    double s = 1, e12 = 0, e13 = 0, e23 = 0, e1inf = 0, e2inf = 0, e3inf = 0, e123inf = 0;
};

/// Twist bivector T = -(i w + v einf) (eq. 7; see the sign note at the top of this file).
struct Twist {
    double e12 = 0, e13 = 0, e23 = 0, e1inf = 0, e2inf = 0, e3inf = 0;
};

/// Wrench bivector W = i tau + e0 f (eq. 9).
struct Wrench {
    double e12 = 0, e13 = 0, e23 = 0, e10 = 0, e20 = 0, e30 = 0;
};

}  // namespace cga
