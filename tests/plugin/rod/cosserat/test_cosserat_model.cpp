// The Cosserat rod's model (cosserat.h): the SE(3) derivatives it is built on against central
// differences, its wrenches against its energy's gradient, and rigid motions without force.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../../../../plugin/rod/src/cosserat_internal.h"
#include "cgarods/rod/cosserat.h"

namespace cgarods::test {
namespace {

using detail::Mat6;
using detail::Vec6;

Vec6 randomVec6(std::mt19937& rng, double angular, double linear) {
    std::uniform_real_distribution<double> u(-1, 1);
    Vec6 v;
    for (int k = 0; k < 6; ++k) v[k] = u(rng) * (k < 3 ? angular : linear);
    return v;
}

cga::Motor expTwist(const Vec6& xi) { return cga::exp(detail::twistOf(0.5 * xi)); }

// log(exp(1/2 xi) exp(1/2 h d)) = 1/2 (xi + h J_r^-1 d) + O(h^2): J_r^-1 against central
// differences of the motor log, at rotations from 1e-3 rad (the series) to 2.8 rad, and
// J_r J_r^-1 = 1.
TEST(CosseratSe3, RightJacobianInverseIsTheLogsDerivative) {
    std::mt19937 rng(1);
    const double scales[] = {1e-3, 0.05, 0.3, 1.0, 1.6};
    for (double angular : scales)
        for (int trial = 0; trial < 20; ++trial) {
            const Vec6 xi = randomVec6(rng, angular, 0.5), d = randomVec6(rng, 1, 1);
            const cga::Motor M = expTwist(xi);
            const double h = 1e-6;
            const Vec6 fd = (detail::logTwist(M * expTwist(h * d)) - detail::logTwist(M * expTwist(-h * d))) / (2 * h);
            const Vec6 want = detail::rightJacobianInverse(xi) * d;
            ASSERT_LT((fd - want).norm(), 1e-7 * (1 + want.norm())) << "angle scale " << angular << " trial " << trial;
            const Mat6 I = detail::rightJacobian(xi) * detail::rightJacobianInverse(xi);
            ASSERT_LT((I - Mat6::Identity()).norm(), 1e-12) << "angle scale " << angular;
            // The matrix-free products the residual uses are the matrix's.
            const Vec6 y = randomVec6(rng, 1, 1);
            ASSERT_LT((detail::rightJacobianInverseTimes(xi, d) - want).norm(), 1e-13 * (1 + want.norm()));
            const Vec6 wantT = detail::rightJacobianInverse(xi).transpose() * y;
            ASSERT_LT((detail::rightJacobianInverseTransposeTimes(xi, y) - wantT).norm(), 1e-13 * (1 + wantT.norm()));
        }
}

// exp(1/2 (xi + h d)) = exp(1/2 xi) exp(1/2 h J_r d) to first order.
TEST(CosseratSe3, RightJacobianIsTheExpsDerivative) {
    std::mt19937 rng(2);
    for (int trial = 0; trial < 50; ++trial) {
        const Vec6 xi = randomVec6(rng, trial % 2 ? 1.5 : 0.02, 0.5), d = randomVec6(rng, 1, 1);
        const double h = 1e-6;
        const cga::Motor M = expTwist(xi);
        const Vec6 fd = (detail::logTwist(cga::reverse(M) * expTwist(xi + h * d)) -
                         detail::logTwist(cga::reverse(M) * expTwist(xi - h * d))) / (2 * h);
        ASSERT_LT((fd - detail::rightJacobian(xi) * d).norm(), 1e-7 * (1 + d.norm())) << "trial " << trial;
    }
}

// The adjoint matrix is the motorOnTwist kernel's action, and the co-adjoint (motorOnWrench) its
// inverse's transpose: the power W . T is the same in both frames.
TEST(CosseratSe3, AdjointMatrixIsTheKernel) {
    std::mt19937 rng(3);
    for (int trial = 0; trial < 50; ++trial) {
        const cga::Motor M = expTwist(randomVec6(rng, 2, 3));
        const Vec6 T = randomVec6(rng, 1, 1), W = randomVec6(rng, 1, 1);
        ASSERT_LT((detail::adjoint(M) * T - detail::plucker(cga::apply(M, detail::twistOf(T)))).norm(), 1e-12);
        const Vec6 moved = detail::plucker(cga::apply(M, detail::wrenchOf(W)));
        ASSERT_LT((moved - detail::adjoint(cga::reverse(M)).transpose() * W).norm(), 1e-12);
        const Vec6 Tmoved = detail::plucker(cga::apply(M, detail::twistOf(T)));
        ASSERT_NEAR(moved.dot(Tmoved), W.dot(T), 1e-12);
    }
}

CosseratSettings beamSettings(int segments) {
    CosseratSettings s;
    s.length = 1.0;
    s.segments = segments;
    s.section = CosseratSection::rectangle(0.04, 0.02);
    s.material.setYoungsModulus(1e7).setPoissonRatio(0.3).setDensity(1000);
    return s;
}

// A rod bent, twisted and stretched at random (each motor moved by a random twist).
CosseratRod deformedRod(std::mt19937& rng, int segments) {
    CosseratRod rod(beamSettings(segments), cga::rigidMotion(cga::rotor({0.3, -1, 0.5}, 0.7), {0.2, -0.1, 0.4}));
    for (int i = 0; i < rod.nodeCount(); ++i)
        rod.setNode(i, rod.motors()[static_cast<size_t>(i)] * expTwist(randomVec6(rng, 0.3, 0.01)), cga::Twist{});
    return rod;
}

// The wrenches are minus the energy's gradient: for motors moved by exp(1/2 h d_i), the energy
// changes by -h sum_i W_i . d_i.
TEST(CosseratModel, WrenchesAreTheEnergysGradient) {
    std::mt19937 rng(4);
    using In = CosseratRod::Internals;
    for (int trial = 0; trial < 10; ++trial) {
        CosseratRod rod = deformedRod(rng, 6);
        const std::vector<cga::Motor> M = rod.motors();
        std::vector<Vec6> V(M.size(), Vec6::Zero()), W, d(M.size());
        In::wrenches(rod, M, V, W, false);
        double predicted = 0;
        for (size_t i = 0; i < M.size(); ++i) {
            d[i] = randomVec6(rng, 1, 0.05);
            predicted -= W[i].dot(d[i]);
        }
        const auto energyAt = [&](double h) {
            std::vector<cga::Motor> moved = M;
            for (size_t i = 0; i < M.size(); ++i) moved[i] = M[i] * expTwist(h * d[i]);
            std::vector<Vec6> unused;
            return In::wrenches(rod, moved, V, unused, false);
        };
        const double h = 1e-6;
        const double fd = (energyAt(h) - energyAt(-h)) / (2 * h);
        ASSERT_NEAR(fd, predicted, 1e-6 * std::abs(predicted)) << "trial " << trial;
    }
}

// The stiffness blocks (analytic) against central differences of the wrenches along random
// directions (steps of 1e-5), away from rest; at rest they are symmetric and a rigid motion of
// the segment (both nodes moved by the same twist) lies in their null space.
TEST(CosseratModel, StiffnessIsTheWrenchesDerivative) {
    std::mt19937 rng(5);
    using In = CosseratRod::Internals;
    for (int rodTrial = 0; rodTrial < 5; ++rodTrial) {
        CosseratRod rod = deformedRod(rng, 1);
        const std::vector<cga::Motor>& M = rod.motors();
        const Vec6 zero = Vec6::Zero();
        const In::Mat12 K = In::segmentStiffness(rod, 0, M[0], M[1], zero, zero);
        for (int trial = 0; trial < 10; ++trial) {
            const Vec6 da = randomVec6(rng, 1, 0.05), db = randomVec6(rng, 1, 0.05);
            const auto wrenchesAt = [&](double h) {
                Vec6 Wa = Vec6::Zero(), Wb = Vec6::Zero();
                In::segmentWrenches(rod, 0, M[0] * expTwist(h * da), M[1] * expTwist(h * db), zero, zero, Wa, Wb);
                return (Eigen::Matrix<double, 12, 1>() << Wa, Wb).finished();
            };
            const double h = 1e-5;
            const Eigen::Matrix<double, 12, 1> fd = -(wrenchesAt(h) - wrenchesAt(-h)) / (2 * h);
            const Eigen::Matrix<double, 12, 1> Kd = K * (Eigen::Matrix<double, 12, 1>() << da, db).finished();
            ASSERT_LT((fd - Kd).norm(), 1e-6 * Kd.norm()) << "rod " << rodTrial << " trial " << trial;
        }
    }
    CosseratRod rest(beamSettings(1));
    const Vec6 zero = Vec6::Zero();
    const In::Mat12 K0 = In::segmentStiffness(rest, 0, rest.motors()[0], rest.motors()[1], zero, zero);
    EXPECT_LT((K0 - K0.transpose()).norm(), 1e-12 * K0.norm());
    const Vec6 t = randomVec6(rng, 1, 1);
    Eigen::Matrix<double, 12, 1> rigid;
    rigid << detail::adjoint(cga::reverse(rest.motors()[0])) * t, detail::adjoint(cga::reverse(rest.motors()[1])) * t;
    EXPECT_LT((K0 * rigid).norm(), 1e-12 * K0.norm() * rigid.norm());
}

// The series behind the stiffness's geometric part: sum_n B_n ad^n / n! is J_r^-1 (to 1e-8
// at 0.6 rad), and its derivative contracted with a stress matches differences of J_r^-1.
TEST(CosseratSe3, InverseJacobianSeriesAndItsDerivative) {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 20; ++trial) {
        const Vec6 xi = randomVec6(rng, 0.35, 0.1), sigma = randomVec6(rng, 1, 1), d = randomVec6(rng, 1, 1);
        const Mat6 A = detail::ad(xi);
        const Mat6 series = Mat6::Identity() + A / 2 + A * A / 12 - A * A * A * A / 720 + A * A * A * A * A * A / 30240;
        ASSERT_LT((series - detail::rightJacobianInverse(xi)).norm(), 1e-8) << "trial " << trial;
        const double h = 1e-6;
        const Vec6 fd = (detail::rightJacobianInverse(xi + h * d).transpose() * sigma -
                         detail::rightJacobianInverse(xi - h * d).transpose() * sigma) / (2 * h);
        // Within the 1e-6 its truncation allows (the differences' own error is ~1e-10).
        ASSERT_LT((fd - detail::inverseJacobianTransposeDerivative(xi, sigma) * d).norm(), 1e-6 * (1 + fd.norm()))
            << "trial " << trial;
    }
}

// Rigid motions make no strain and no force: a straight rod placed anywhere, or moved as one.
TEST(CosseratModel, RigidMotionsProduceNoForce) {
    std::mt19937 rng(6);
    using In = CosseratRod::Internals;
    for (int trial = 0; trial < 10; ++trial) {
        CosseratRod rod(beamSettings(8), expTwist(randomVec6(rng, 3, 2)));
        const cga::Motor G = expTwist(randomVec6(rng, 3, 2));
        std::vector<cga::Motor> M = rod.motors();
        for (cga::Motor& m : M) m = G * m;
        std::vector<Vec6> V(M.size(), Vec6::Zero()), W;
        const double E = In::wrenches(rod, M, V, W, false);
        EXPECT_LT(E, 1e-18);
        for (const Vec6& w : W) ASSERT_LT(w.norm(), 1e-8) << "trial " << trial;
    }
}

TEST(CosseratModel, RefusesBadSettings) {
    CosseratSettings s = beamSettings(4);
    s.segments = 0;
    EXPECT_THROW(CosseratRod{s}, std::invalid_argument);
    s = beamSettings(4);
    s.length = -1;
    EXPECT_THROW(CosseratRod{s}, std::invalid_argument);
    for (double tolerance : {0.0, -1e-6, 0.1, static_cast<double>(NAN)}) {
        s = beamSettings(4);
        s.newtonTolerance = tolerance;
        EXPECT_THROW(CosseratRod{s}, std::invalid_argument) << tolerance;
    }
    EXPECT_THROW(CosseratSection::circle(0), std::invalid_argument);
    EXPECT_THROW(CosseratSection::rectangle(0.1, NAN), std::invalid_argument);
    CosseratRod rod(beamSettings(4));
    EXPECT_THROW(rod.clamp(5), std::invalid_argument);
    EXPECT_THROW(rod.setNodeLoad(0, {NAN, 0, 0}, {}), std::invalid_argument);
    EXPECT_THROW(rod.step(0, CosseratIntegrator::Verlet), std::invalid_argument);
}

}  // namespace
}  // namespace cgarods::test
