// Every Gaalop-generated kernel against the reference algebra, on 1000 random inputs each.
#include "test_util.h"

namespace cga::test {
namespace {

constexpr int kTrials = 1000;
constexpr double kTol = 1e-12;

const Multivector kEinf = Multivector::blade(4), kE0 = Multivector::blade(5);
const Multivector kI3 = Multivector::blade(16);  // e1^e2^e3

Multivector sandwich(const Multivector& M, const Multivector& X) { return gp(gp(M, X), reverse(M)); }

Multivector euclideanPart(const Multivector& m) {
    Multivector r;
    for (int k = 1; k <= 3; ++k) r[k] = m[k];
    return r;
}

TEST(Kernels, PointFromCoordinates) {
    Random rnd(10);
    for (int i = 0; i < kTrials; ++i) {
        const Vec3 x = rnd.vec3(5);
        const Multivector X = mv(x);
        const Multivector ref = X + 0.5 * gp(X, X)[0] * kEinf + kE0;  // Table 1
        ASSERT_LT(relDiff(mv(kernels::pointFromCoordinates(x)), ref), kTol);
    }
}

TEST(Kernels, ApplyMotorToPoint) {
    // The kernel is for unit motors (it uses R ~R = 1): random rotations and translations.
    Random rnd(11);
    for (int i = 0; i < kTrials; ++i) {
        const Motor M = rnd.motor(i % 2 ? 2.0 : 20.0);
        const Vec3 x = rnd.vec3(3);
        const Multivector ref = euclideanPart(sandwich(mv(M), mv(point(x))));
        ASSERT_LT(relDiff(mv(kernels::applyMotorToPoint(M, x)), ref), kTol);
    }
}

TEST(Kernels, ComposeMotors) {
    Random rnd(12);
    for (int i = 0; i < kTrials; ++i) {
        const Motor A = rnd.any<Motor>(2), B = rnd.any<Motor>(2);
        // Compared as full multivectors: the product must have no blade outside the motor's.
        ASSERT_LT(relDiff(mv(kernels::composeMotors(A, B)), gp(mv(A), mv(B))), kTol);
    }
}

TEST(Kernels, ScrewLocation) {
    Random rnd(13);
    for (int i = 0; i < kTrials; ++i) {
        const Motor S = (i % 2) ? rnd.motor() : rnd.any<Motor>();  // exact for any motor
        const Multivector ref = euclideanPart(sandwich(mv(S), kE0));  // eq. (19)
        ASSERT_LT(relDiff(mv(kernels::screwLocation(S)), ref), kTol);
    }
}

TEST(Kernels, PlanePointDistance) {
    Random rnd(14);
    for (int i = 0; i < kTrials; ++i) {
        const Plane pl = rnd.any<Plane>(3);
        const Point P = rnd.any<Point>(3);
        ASSERT_LT(relDiff(mv(kernels::planePointDistance(pl, P)), ip(mv(pl), mv(P))), kTol);
    }
}

TEST(Kernels, SphereSphereInner) {
    Random rnd(15);
    for (int i = 0; i < kTrials; ++i) {
        const Sphere a = rnd.any<Sphere>(3), b = rnd.any<Sphere>(3);
        ASSERT_LT(relDiff(mv(kernels::sphereSphereInner(a, b)), ip(mv(a), mv(b))), kTol);
    }
}

TEST(Kernels, PointSphereInner) {
    Random rnd(16);
    for (int i = 0; i < kTrials; ++i) {
        const Point P = rnd.any<Point>(3);
        const Sphere S = rnd.any<Sphere>(3);
        ASSERT_LT(relDiff(mv(kernels::pointSphereInner(P, S)), ip(mv(P), mv(S))), kTol);
    }
}

TEST(Kernels, LineThroughPoints) {
    Random rnd(17);
    for (int i = 0; i < kTrials; ++i) {
        const Point A = rnd.any<Point>(3), B = rnd.any<Point>(3);
        ASSERT_LT(relDiff(mv(kernels::lineThroughPoints(A, B)), op(op(mv(A), mv(B)), kEinf)), kTol);
    }
}

TEST(Kernels, TwistFromVectors) {
    Random rnd(18);
    for (int i = 0; i < kTrials; ++i) {
        const Vec3 w = rnd.vec3(10), v = rnd.vec3(10);
        const Multivector ref = -(gp(kI3, mv(w)) + op(mv(v), kEinf));  // eq. (7), v ^ einf
        ASSERT_LT(relDiff(mv(kernels::twistFromVectors(w, v)), ref), kTol);
    }
}

TEST(Kernels, WrenchFromVectors) {
    Random rnd(19);
    for (int i = 0; i < kTrials; ++i) {
        const Vec3 tau = rnd.vec3(10), f = rnd.vec3(10);
        const Multivector ref = gp(kI3, mv(tau)) + gp(kE0, mv(f));  // eq. (9)
        ASSERT_LT(relDiff(mv(kernels::wrenchFromVectors(tau, f)), ref), kTol);
    }
}

TEST(Kernels, MotorExpAgainstSeries) {
    Random rnd(20);
    for (int i = 0; i < kTrials; ++i) {
        // Rotation parts up to |B_E| = 1.7 (turns up to ~200 degrees), translations up to 3 m.
        Twist B = rnd.any<Twist>(1.0);
        B.e1inf *= 3;
        B.e2inf *= 3;
        B.e3inf *= 3;
        if (i % 4 == 0) B.e12 = B.e13 = B.e23 = 0;  // pure translation
        if (i % 4 == 1) B = 1e-3 * B;               // near zero rotation: the series branch
        ASSERT_LT(relDiff(mv(exp(B)), expSeries(mv(B))), kTol) << "trial " << i;
    }
}

TEST(Kernels, MotorOnTwist) {
    Random rnd(21);
    for (int i = 0; i < kTrials; ++i) {
        const Motor M = rnd.motor(i % 2 ? 2.0 : 20.0);
        const Twist T = rnd.any<Twist>(3);
        // Compared as full multivectors: M T ~M of a unit motor is again a bivector of the
        // twist's blades (no e_k e0 or einf e0 part).
        ASSERT_LT(relDiff(mv(kernels::motorOnTwist(M, T)), sandwich(mv(M), mv(T))), kTol) << "trial " << i;
        // and Ad_M of Plucker form: w' = R w, v' = R v + t x R w, for M = T(t) R.
        const Rotor R = rotorPart(M);
        const Vec3 t = translationPart(M), w = apply(R, angular(T));
        const Twist plucker = twist(w, apply(R, linear(T)) + cross(t, w));
        ASSERT_LT(relDiff(mv(kernels::motorOnTwist(M, T)), mv(plucker)), 1e-11) << "trial " << i;
    }
}

TEST(Kernels, MotorOnWrench) {
    Random rnd(22);
    for (int i = 0; i < kTrials; ++i) {
        const Motor M = rnd.motor(i % 2 ? 2.0 : 20.0);
        const Wrench W = rnd.any<Wrench>(3);
        // M W ~M has einf parts besides the wrench's blades (the translated e0 is a point, not
        // e0): the kernel keeps the wrench's, which are the co-adjoint of Plucker form,
        // tau' = R tau + t x R f, f' = R f, for M = T(t) R.
        const Wrench U = kernels::motorOnWrench(M, W);
        ASSERT_LT(relDiff(mv(U), mv(fromMultivector<Wrench>(sandwich(mv(M), mv(W))))), kTol) << "trial " << i;
        const Rotor R = rotorPart(M);
        const Vec3 t = translationPart(M), f = apply(R, force(W));
        const Wrench plucker = wrench(apply(R, torque(W)) + cross(t, f), f);
        ASSERT_LT(relDiff(mv(U), mv(plucker)), 1e-11) << "trial " << i;
    }
}

TEST(Kernels, MotorLogInvertsExp) {
    // exp(log M) = M for unit motors up to a half turn and beyond (log takes the shorter
    // rotation, so M and -M both come back as M's s >= 0 form), and near zero rotation.
    Random rnd(23);
    for (int i = 0; i < kTrials; ++i) {
        Twist B = rnd.any<Twist>(i % 4 == 1 ? 1e-4 : 1.5);
        B.e1inf *= 3;
        B.e2inf *= 3;
        B.e3inf *= 3;
        const Motor M = exp(B);
        const Motor back = exp(log(M));
        const double sign = M.s < 0 ? -1.0 : 1.0;
        ASSERT_LT(relDiff(mv(back), sign * mv(M)), 1e-11) << "trial " << i;
    }
}

}  // namespace
}  // namespace cga::test
