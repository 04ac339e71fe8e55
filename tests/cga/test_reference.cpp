// The reference algebra against the definition of the conformal model (paper, section 3).
#include "test_util.h"

namespace cga::test {
namespace {

const Multivector e1 = Multivector::blade(1), e2 = Multivector::blade(2), e3 = Multivector::blade(3);
const Multivector einf = Multivector::blade(4), e0 = Multivector::blade(5);

TEST(Reference, BladeOrderIsGaalops) {
    EXPECT_EQ(bladeIndex("1"), 0);
    EXPECT_EQ(bladeIndex("einf"), 4);
    EXPECT_EQ(bladeIndex("e0"), 5);
    EXPECT_EQ(bladeIndex("e1^e0"), 9);
    EXPECT_EQ(bladeIndex("einf^e0"), 15);
    EXPECT_EQ(bladeIndex("e1^e2^e3"), 16);
    EXPECT_EQ(bladeIndex("e3^einf^e0"), 25);
    EXPECT_EQ(bladeIndex("e1^e2^e3^einf"), 26);
    EXPECT_EQ(bladeIndex("e1^e2^e3^einf^e0"), 31);
    EXPECT_EQ(bladeIndex("e2^e1"), -1);
    int perGrade[6] = {};
    for (int g : kBladeGrades) ++perGrade[g];
    EXPECT_EQ(perGrade[0], 1);
    EXPECT_EQ(perGrade[1], 5);
    EXPECT_EQ(perGrade[2], 10);
    EXPECT_EQ(perGrade[3], 10);
    EXPECT_EQ(perGrade[4], 5);
    EXPECT_EQ(perGrade[5], 1);
}

TEST(Reference, Metric) {
    EXPECT_EQ(gp(e1, e1)[0], 1.0);
    EXPECT_EQ(gp(e3, e3)[0], 1.0);
    EXPECT_EQ(gp(e0, e0).maxAbs(), 0.0);
    EXPECT_EQ(gp(einf, einf).maxAbs(), 0.0);
    EXPECT_EQ(ip(e0, einf)[0], -1.0);
    EXPECT_EQ(ip(einf, e0)[0], -1.0);
    // e0 einf = -1 + e0 ^ einf = -1 - einf ^ e0
    const Multivector p = gp(e0, einf);
    EXPECT_EQ(p[0], -1.0);
    EXPECT_EQ(p[15], -1.0);
    // I^2 = -1 and dual/undual are inverse.
    const Multivector I = Multivector::blade(31);
    EXPECT_EQ(gp(I, I)[0], -1.0);
    EXPECT_EQ((gp(I, I) - Multivector::scalar(-1)).maxAbs(), 0.0);
}

TEST(Reference, ProductIdentities) {
    Random rnd(1);
    for (int trial = 0; trial < 200; ++trial) {
        Multivector a, b, c;
        for (int k = 0; k < kBladeCount; ++k) {
            a[k] = rnd.uniform();
            b[k] = rnd.uniform();
            c[k] = rnd.uniform();
        }
        // Associativity, reversion of a product, dual round trip.
        EXPECT_LT(relDiff(gp(gp(a, b), c), gp(a, gp(b, c))), 1e-13);
        EXPECT_LT(relDiff(reverse(gp(a, b)), gp(reverse(b), reverse(a))), 1e-13);
        EXPECT_LT(relDiff(undual(dual(a)), a), 1e-14);
        EXPECT_LT(relDiff(op(op(a, b), c), op(a, op(b, c))), 1e-13);
        // For vectors: ab = a.b + a^b.
        const Multivector u = a.grade(1), v = b.grade(1);
        EXPECT_LT(relDiff(gp(u, v), ip(u, v) + op(u, v)), 1e-14);
        // Vector times a blade: x B = x _| B + x ^ B for the bivector part.
        const Multivector B = c.grade(2);
        EXPECT_LT(relDiff(gp(u, B), lcont(u, B) + op(u, B)), 1e-14);
        EXPECT_LT(relDiff(ip(u, B), lcont(u, B)), 1e-14);
    }
}

TEST(Reference, PointDistanceIsInnerProduct) {
    // P . Q = -|x - y|^2 / 2 for conformal points.
    Random rnd(2);
    for (int trial = 0; trial < 100; ++trial) {
        const Vec3 x = rnd.vec3(3), y = rnd.vec3(3);
        const double d = dist(x, y);
        EXPECT_NEAR(ip(mv(point(x)), mv(point(y)))[0], -0.5 * d * d, 1e-12);
    }
}

TEST(Reference, ExpSeriesOfEuclideanBivector) {
    // exp(-e12 phi/2) = cos(phi/2) - e12 sin(phi/2)
    const double phi = 1.3;
    const Multivector r = expSeries(-0.5 * phi * Multivector::blade(6));
    EXPECT_NEAR(r[0], std::cos(phi / 2), 1e-14);
    EXPECT_NEAR(r[6], -std::sin(phi / 2), 1e-14);
}

}  // namespace
}  // namespace cga::test
