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

}  // namespace
}  // namespace cga::test
