// The Cosserat rod's statics against analytic references (issue 16): Timoshenko's small tip
// deflection, the elastica k = 1, 2, 5, 10 within 1% on 20 segments, torsion theta = T L / (G J)
// within 0.5%, and the static solve's honest report.
#include <gtest/gtest.h>

#include <cmath>

#include "cga/elements.h"
#include "cgarods/rod/cosserat.h"
#include "cgarods_reference/beam.h"
#include "cosserat_test_rods.h"
#include "cgarods_reference/elastica.h"

namespace cgarods::test {
namespace {

// The reference beam (1 x 0.1 x 0.1 m, E 1e7, nu 0.3) under a tip load that sags the tip by 1%
// of L (Timoshenko: bending and shear): the Cosserat rod's shear stiffness k G A is
// Timoshenko's, so its small deflection is his.
TEST(CosseratStatics, SmallTipDeflectionIsTimoshenkos) {
    const reference::Beam b;
    const double P = 0.01 * b.length / reference::timoshenkoTipDeflection(b, 1.0);
    CosseratRod rod = cosseratCantilever(b, 20);
    rod.setNodeLoad(rod.nodeCount() - 1, {0, 0, -P}, {0, 0, 0});
    const CosseratStaticResult r = rod.solveStatic();
    ASSERT_TRUE(r.converged) << "residual " << r.residual;
    const double w = -rod.positions().back().z;
    const double want = reference::timoshenkoTipDeflection(b, P);
    EXPECT_NEAR(w, want, 0.01 * want) << "Cosserat " << w << " m, Timoshenko " << want << " m";
    // And not Euler-Bernoulli's: the shear part (2.6% of it here) is in.
    const double eb = reference::eulerBernoulliTipDeflection(b, P);
    EXPECT_GT(std::abs(w - eb), 0.5 * std::abs(want - eb));
}

// The elastica (Bisshopp and Drucker's inextensible cantilever under a dead tip load,
// k = P L^2 / (E I)) on a slender rod (L / h = 100, where stretch and shear move the tip by
// less than 1e-4 L), 20 segments: the tip within 1% of the reference displacement.
TEST(CosseratStatics, ElasticaWithinOnePercentOnTwentySegments) {
    reference::Beam b;
    b.width = 0.02;
    b.height = 0.01;
    for (double k : {1.0, 2.0, 5.0, 10.0}) {
        CosseratRod rod = cosseratCantilever(b, 20);
        const double P = k * b.E * b.inertia() / (b.length * b.length);
        rod.setNodeLoad(rod.nodeCount() - 1, {0, 0, -P}, {0, 0, 0});
        const CosseratStaticResult r = rod.solveStatic();
        ASSERT_TRUE(r.converged) << "k = " << k << ": residual " << r.residual << " after " << r.iterations;
        const cga::Vec3 tip = rod.positions().back();
        const reference::ElasticaTip e = reference::elasticaTip(k);
        const double error = std::hypot(b.length - tip.x - e.horizontal * b.length, -tip.z - e.vertical * b.length) /
                             (b.length * std::hypot(e.horizontal, e.vertical));
        EXPECT_LT(error, 0.01) << "k = " << k << ": tip (" << tip.x << ", " << tip.z << "), reference u/L "
                               << e.horizontal << ", w/L " << e.vertical << "; " << r.iterations << " iterations, "
                               << r.loadSteps << " load steps";
        RecordProperty("elastica_k" + std::to_string(static_cast<int>(k)) + "_error", std::to_string(error * 100) + "%");
    }
}

// A torque T about the axis at the free end of a clamped circular rod turns it by
// theta = T L / (G J), the section's frame with it (the clamp holds the root's angle).
TEST(CosseratStatics, TorsionIsTLOverGJ) {
    const CosseratSettings s = circularRod(1.0, 10, 0.02, 2e11, 7800);
    CosseratRod rod(s);
    rod.clamp(0);
    const double G = s.material.shearModulus(), J = s.section.torsionConstant();
    const double theta = 0.8;  // rad, well past the linear range of a small-angle rotation
    const double T = theta * G * J / s.length;
    rod.setNodeLoad(rod.nodeCount() - 1, {0, 0, 0}, {T, 0, 0});
    const CosseratStaticResult r = rod.solveStatic();
    ASSERT_TRUE(r.converged) << "residual " << r.residual;
    const cga::Rotor R = cga::rotorPart(rod.motors().back());
    const double angle = 2 * std::atan2(-R.e23, R.s);  // about +x (cga::rotor's sign convention)
    EXPECT_NEAR(angle, theta, 0.005 * theta);
    EXPECT_LT(cga::norm(rod.positions().back() - cga::Vec3{1, 0, 0}), 1e-9);  // no bending
    EXPECT_NEAR(J, M_PI * std::pow(0.02, 4) / 32, 1e-20);
}

// A rectangle's torsion constant is Roark's, against the series solution's value for a 2:1
// rectangle (beta = 0.2287 of a b^3: Timoshenko and Goodier, "Theory of Elasticity", Table 8).
TEST(CosseratStatics, RectangleTorsionConstantIsWithinHalfAPercentOfTheSeries) {
    const CosseratSection s = CosseratSection::rectangle(0.02, 0.01);
    EXPECT_NEAR(s.torsionConstant(), 0.2287 * 0.02 * std::pow(0.01, 3), 0.005 * 0.2287 * 0.02 * std::pow(0.01, 3));
}

// Without a clamp there is no equilibrium: the solve says so and leaves the rod as it was.
TEST(CosseratStatics, AFreeRodIsNotConverged) {
    CosseratSettings s;
    CosseratRod rod(s);
    rod.setNodeLoad(rod.nodeCount() - 1, {0, 0, -1}, {0, 0, 0});
    const auto before = rod.positions();
    const CosseratStaticResult r = rod.solveStatic();
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.iterations, 0);
    EXPECT_EQ(rod.positions().back().z, before.back().z);
}

}  // namespace
}  // namespace cgarods::test

namespace cgarods::test {
namespace {

// A propped cantilever (clamped at x = 0, pinned at x = L) under a load P at mid-span: the
// mid-span deflection 7 P L^3 / (768 E I) and the pinned end's slope P L^2 / (32 E I)
// (Euler-Bernoulli; the slender rod's shear adds 1e-4 of it), 20 segments: the pin holds the
// location and lets the section turn. The pin holds x as well (beam theory's prop is a roller),
// so the rod stretches as it sags, which stiffens it by about (w / h)^2: a sag of 1e-4 L on a
// 1 cm rod keeps that below 1e-4 (at 1e-3 L it was 1.3%).
TEST(CosseratStatics, ProppedCantileverHasTheBeamTheorysDeflectionAndSlope) {
    reference::Beam b;
    b.width = 0.02;
    b.height = 0.01;
    CosseratRod rod = cosseratCantilever(b, 20);
    rod.pin(20);
    const double EI = b.E * b.inertia();
    const double P = 1e-4 * 768 * EI / (7 * std::pow(b.length, 3));  // a mid-span sag of 1e-4 L
    rod.setNodeLoad(10, {0, 0, -P}, {0, 0, 0});
    const CosseratStaticResult r = rod.solveStatic();
    ASSERT_TRUE(r.converged) << "residual " << r.residual;
    const double w = -rod.positions()[10].z, want = 7 * P * std::pow(b.length, 3) / (768 * EI);
    EXPECT_NEAR(w, want, 0.01 * want);
    EXPECT_LT(cga::norm(rod.positions()[20] - cga::Vec3{b.length, 0, 0}), 1e-12);  // held
    // The end's section turned about y by the slope (a positive turn about y takes x to -z).
    const cga::Rotor R = cga::rotorPart(rod.motors()[20]);
    const double slope = 2 * std::atan2(R.e13, R.s), wantSlope = P * b.length * b.length / (32 * EI);
    EXPECT_NEAR(std::abs(slope), wantSlope, 0.01 * wantSlope);
}

// A load spread on a node set gives each node its share, replacing what they had; a repeated
// node or an empty set is refused.
TEST(CosseratStatics, ASetLoadIsSharedByItsNodes) {
    reference::Beam b;
    CosseratRod rod = cosseratCantilever(b, 4);
    rod.setNodeLoad(3, {5, 0, 0}, {0, 0, 0});
    rod.setLoad({3, 4}, {0, 0, -2}, {0, 1, 0});
    const CosseratStaticResult r = rod.solveStatic();
    ASSERT_TRUE(r.converged);
    // The clamp carries the whole load: as a cantilever with 1 N at x = 3L/4 and at x = L.
    CosseratRod two = cosseratCantilever(b, 4);
    two.setNodeLoad(3, {0, 0, -1}, {0, 0.5, 0});
    two.setNodeLoad(4, {0, 0, -1}, {0, 0.5, 0});
    ASSERT_TRUE(two.solveStatic().converged);
    EXPECT_NEAR(rod.positions().back().z, two.positions().back().z, 1e-12);
    EXPECT_THROW(rod.setLoad({1, 1}, {0, 0, 1}, {}), std::invalid_argument);
    EXPECT_THROW(rod.setLoad({}, {0, 0, 1}, {}), std::invalid_argument);
    EXPECT_THROW(rod.setLoad({9}, {0, 0, 1}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace cgarods::test

namespace cgarods::test {
namespace {

// Convergence in segments: the tip deflection under a small tip load (the reference beam)
// converges at second order (a segment's constant strain is the midpoint rule of the bending
// moment's integral): with u_n = u + C / n^2, (u_4 - u_16) / (u_8 - u_16) = 5; differences
// between the rods, not against Timoshenko's value, which the load's 1% sag (its geometric
// nonlinearity) moves by a little that no refinement removes.
TEST(CosseratStatics, SecondOrderInSegments) {
    const reference::Beam b;
    const double P = 0.01 * b.length / reference::timoshenkoTipDeflection(b, 1.0);
    double u[3] = {0, 0, 0};
    const int segments[3] = {4, 8, 16};
    for (int k = 0; k < 3; ++k) {
        CosseratRod rod = cosseratCantilever(b, segments[k]);
        rod.setNodeLoad(rod.nodeCount() - 1, {0, 0, -P}, {0, 0, 0});
        ASSERT_TRUE(rod.solveStatic().converged);
        u[k] = -rod.positions().back().z;
    }
    const double ratio = (u[0] - u[2]) / (u[1] - u[2]);
    EXPECT_NEAR(ratio, 5, 0.5) << "deflections " << u[0] << ", " << u[1] << ", " << u[2] << " m (order "
                               << std::log2(ratio - 1) << ")";
}

// A rod made between two points: along b - a, its length |b - a|, its first node at a and its
// last at b, the section's y axis horizontal where the axis is not vertical.
TEST(CosseratStatics, ARodBetweenTwoPoints) {
    CosseratSettings s = circularRod(1.0, 8, 0.01, 1e7, 1000);
    const cga::Vec3 a{0.2, -0.3, 1.0}, b{1.0, 0.5, 0.4};
    const CosseratRod rod = CosseratRod::between(a, b, s);
    EXPECT_NEAR(rod.settings().length, cga::norm(b - a), 1e-15);
    EXPECT_LT(cga::norm(rod.positions().front() - a), 1e-12);
    EXPECT_LT(cga::norm(rod.positions().back() - b), 1e-12);
    const cga::Vec3 y = cga::apply(cga::rotorPart(rod.motors().front()), cga::Vec3{0, 1, 0});
    EXPECT_NEAR(y.z, 0, 1e-12);
    for (int seg = 0; seg < rod.segmentCount(); ++seg)
        for (double e : rod.strain(seg)) ASSERT_NEAR(e, 0, 1e-12);  // at rest as made
    EXPECT_THROW(CosseratRod::between(a, a, s), std::invalid_argument);
    const CosseratRod up = CosseratRod::between({0, 0, 0}, {0, 0, 2}, s);  // vertical: any y
    EXPECT_LT(cga::norm(up.positions().back() - cga::Vec3{0, 0, 2}), 1e-12);
}

}  // namespace
}  // namespace cgarods::test
