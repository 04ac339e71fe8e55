// The Cosserat rod's dynamics (issue 16): the first two bending frequencies of a cantilever
// within 1% (undamped, Verlet; the implicit step's period and amplitude decay per period at
// 1/60 s reported), a free spinning rod that keeps its energy and angular momentum, and a steel
// rod at Bullet's 1/60 s substep that the implicit step holds and brings to its static shape.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <string>

#include "../../../../plugin/rod/src/cosserat_internal.h"
#include "cga/elements.h"
#include "cgarods/rod/cosserat.h"
#include "cgarods_reference/beam.h"
#include "cosserat_test_rods.h"

namespace cgarods::test {
namespace {

using detail::Mat6;
using detail::Vec6;

std::string figure(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", v);
    return text;
}

// A 1 m cantilever of 4 x 2 cm section (L / h = 50 in z: shear and rotary inertia lower the
// second frequency by ~0.1%; twice as stiff in y, so that no y mode shares a z mode's
// frequency), E 1e7, 20 segments.
reference::Beam slenderBeam() {
    reference::Beam b;
    b.width = 0.04;
    b.height = 0.02;
    return b;
}

// The bending modes in z of the linearised rod about its rest state, by frequency, their shapes
// as twists.
struct Modes {
    std::vector<double> omega;        // rad/s, bending in z only
    std::vector<Eigen::VectorXd> shape;
};
// The linearised rod about its rest state over its free nodes (node 0 clamped): K, the
// stiffness blocks at rest, and M, eq. (13) per node.
void linearised(const CosseratRod& rod, Eigen::MatrixXd& K, Eigen::MatrixXd& M) {
    using In = CosseratRod::Internals;
    const int n = rod.nodeCount(), free = n - 1;
    K = Eigen::MatrixXd::Zero(6 * free, 6 * free);
    M = K;
    const Vec6 zero = Vec6::Zero();
    for (int s = 0; s + 1 < n; ++s) {
        const In::Mat12 Ks = In::segmentStiffness(rod, s, rod.motors()[static_cast<size_t>(s)],
                                                  rod.motors()[static_cast<size_t>(s + 1)], zero, zero);
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) {
                const int ra = s + a - 1, cb = s + b - 1;  // node 0 is clamped
                if (ra < 0 || cb < 0) continue;
                K.block<6, 6>(6 * ra, 6 * cb) += Ks.block<6, 6>(6 * a, 6 * b);
            }
    }
    for (int i = 1; i < n; ++i) M.block<6, 6>(6 * (i - 1), 6 * (i - 1)) = In::mass(rod, i);
    K = 0.5 * (K + K.transpose()).eval();  // symmetric at rest
}

Modes bendingModesInZ(const CosseratRod& rod) {
    const int free = rod.nodeCount() - 1;
    Eigen::MatrixXd K, M;
    linearised(rod, K, M);
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(K, M);
    Modes modes;
    for (Eigen::Index k = 0; k < eig.eigenvalues().size(); ++k) {
        const Eigen::VectorXd v = eig.eigenvectors().col(k);
        double z = 0, other = 0;  // a z-bending mode moves the nodes along z and turns them about y
        for (int i = 0; i < free; ++i) {
            z += v[6 * i + 5] * v[6 * i + 5] + v[6 * i + 1] * v[6 * i + 1];
            other += v[6 * i + 3] * v[6 * i + 3] + v[6 * i + 4] * v[6 * i + 4] + v[6 * i] * v[6 * i] + v[6 * i + 2] * v[6 * i + 2];
        }
        if (z < 100 * other) continue;
        modes.omega.push_back(std::sqrt(eig.eigenvalues()[k]));
        modes.shape.push_back(v);
    }
    return modes;
}

// The tip's z over time from the rod's present state; the period from its upward zero
// crossings, the amplitude ratio of the last period to the first.
struct Swing {
    double period = 0, decayPerPeriod = 0;
};
Swing swing(CosseratRod& rod, double dt, double duration, CosseratIntegrator integrator) {
    std::vector<double> crossings, peaks;
    double prev = rod.positions().back().z, peak = 0;
    for (double t = dt; t <= duration + 1e-12; t += dt) {
        rod.step(dt, integrator);
        const double z = rod.positions().back().z;
        peak = std::max(peak, std::abs(z));
        if (prev < 0 && z >= 0) {
            crossings.push_back(t - dt * z / (z - prev));
            peaks.push_back(peak);
            peak = 0;
        }
        prev = z;
    }
    Swing s;
    if (crossings.size() < 3) return s;
    s.period = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
    const double periods = static_cast<double>(peaks.size() - 2);
    s.decayPerPeriod = 1 - std::pow(peaks.back() / peaks[1], 1 / periods);
    return s;
}

// Released from one of its modes' shapes (the motors moved by a small multiple of the mode's
// twists): nearly a pure tone at that mode's frequency.
void setMode(CosseratRod& rod, const Eigen::VectorXd& shape, double tipAmplitude) {
    const int n = rod.nodeCount();
    const double scale = tipAmplitude / std::abs(shape[6 * (n - 2) + 5]);
    for (int i = 1; i < n; ++i) {
        const Vec6 d = scale * shape.segment<6>(6 * (i - 1));
        rod.setNode(i, rod.motors()[static_cast<size_t>(i)] * cga::exp(detail::twistOf(0.5 * d)), cga::Twist{});
    }
}

TEST(CosseratDynamics, FirstTwoBendingFrequenciesWithinOnePercent) {
    const reference::Beam b = slenderBeam();
    CosseratRod probe = cosseratCantilever(b, 20);
    const Modes modes = bendingModesInZ(probe);
    ASSERT_GE(modes.omega.size(), 2u);
    const double w1 = reference::timoshenkoFirstOmega(b);
    // Euler-Bernoulli's second (beta2 L = 4.69409, Blevins, Table 8-1).
    const double w2 = 4.69409 * 4.69409 / (b.length * b.length) * std::sqrt(b.E * b.inertia() / (b.rho * b.area()));
    EXPECT_NEAR(modes.omega[0], w1, 0.01 * w1) << "the linearised rod's first bending frequency";
    EXPECT_NEAR(modes.omega[1], w2, 0.01 * w2) << "the linearised rod's second bending frequency";
    // The same from Verlet runs released from each mode's shape (undamped), 1e-4 s steps.
    for (int m = 0; m < 2; ++m) {
        CosseratRod rod = cosseratCantilever(b, 20);
        setMode(rod, modes.shape[static_cast<size_t>(m)], 0.005);
        const double want = m == 0 ? w1 : w2;
        const Swing s = swing(rod, 1e-4, 3.2 * 2 * M_PI / want, CosseratIntegrator::Verlet);
        ASSERT_GT(s.period, 0) << "mode " << m + 1;
        const double omega = 2 * M_PI / s.period;
        EXPECT_NEAR(omega, want, 0.01 * want) << "Verlet, mode " << m + 1;
        // The finite amplitude mixes a little of the other modes in: the peaks beat by a few
        // tenths of a percent, where a damped step would lose more than that a period.
        EXPECT_LT(std::abs(s.decayPerPeriod), 5e-3) << "Verlet keeps the amplitude, mode " << m + 1;
        RecordProperty("verlet_mode" + std::to_string(m + 1) + "_error", figure(omega / want - 1));
    }
}

// Backward Euler at Bullet's 1/60 s: the first mode's period within 1%, its amplitude decay per
// period reported (numerical damping, about 2 pi omega dt / 2 for omega dt << 1).
TEST(CosseratDynamics, ImplicitAtOneSixtiethKeepsThePeriodAndReportsItsDecay) {
    const reference::Beam b = slenderBeam();
    CosseratRod probe = cosseratCantilever(b, 20);
    const Modes modes = bendingModesInZ(probe);
    CosseratRod rod = cosseratCantilever(b, 20);
    setMode(rod, modes.shape[0], 0.005);
    const double w1 = reference::timoshenkoFirstOmega(b);
    const Swing s = swing(rod, 1.0 / 60, 4.2 * 2 * M_PI / w1, CosseratIntegrator::Implicit);
    ASSERT_GT(s.period, 0);
    EXPECT_NEAR(2 * M_PI / s.period, w1, 0.01 * w1);
    const double omegaDt = w1 / 60;
    EXPECT_GT(s.decayPerPeriod, 0.5 * M_PI * omegaDt) << "backward Euler damps";
    EXPECT_LT(s.decayPerPeriod, 2.0 * M_PI * omegaDt);
    RecordProperty("implicit_decay_per_period", figure(s.decayPerPeriod));
}

// A free rod spun about z (and about its own axis) with no load: Verlet keeps its energy, its
// linear momentum (the internal wrenches come in pairs that the relative motor moves from node
// to node, so they cancel) and its angular momentum to its own order: the node-wise step's
// gyroscopic terms drift by O(dt^2) (3e-6 of L over 1 s at 5e-5 s steps), four times less at
// half the step.
TEST(CosseratDynamics, FreeSpinningRodKeepsEnergyAndAngularMomentum) {
    const CosseratSettings s = circularRod(0.5, 10, 0.02, 1e7, 1000);
    double drift[2] = {0, 0};
    for (int run = 0; run < 2; ++run) {
        const double dt = run == 0 ? 5e-5 : 2.5e-5;
        CosseratRod rod(s, cga::rigidMotion(cga::Rotor{}, {-0.25, 0, 0}));
        const cga::Vec3 spin{0.5, 0, 3.0};  // rad/s, world: about z, and about the rod's axis x
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const cga::Motor& M = rod.motors()[static_cast<size_t>(i)];
            const cga::Vec3 v = cga::cross(spin, cga::location(M));  // the rigid spin's velocity
            rod.setNode(i, M, cga::twist(spin, v));                  // frames along the world's: body = world
        }
        const double E0 = rod.kineticEnergy() + rod.elasticEnergy();
        const cga::Vec3 L0 = rod.angularMomentum(), p0 = rod.linearMomentum();
        const int steps = static_cast<int>(std::lround(1.0 / dt));
        for (int k = 0; k < steps; ++k) rod.step(dt, CosseratIntegrator::Verlet);
        const double E1 = rod.kineticEnergy() + rod.elasticEnergy();
        EXPECT_NEAR(E1, E0, 1e-4 * E0) << "dt " << dt;
        EXPECT_LT(cga::norm(rod.linearMomentum() - p0), 1e-9) << "dt " << dt;
        drift[run] = cga::norm(rod.angularMomentum() - L0) / cga::norm(L0);
        EXPECT_LT(drift[run], 1e-5) << "dt " << dt;
        // It turned: about 3 rad about z in 1 s.
        const cga::Vec3 axis = rod.positions().back() - rod.positions().front();
        EXPECT_LT(std::abs(std::atan2(axis.y, axis.x) - std::remainder(3.0, 2 * M_PI)), 0.05);
    }
    EXPECT_LT(drift[1], drift[0] / 3) << "second order in dt: " << drift[0] << " then " << drift[1];
    RecordProperty("angular_momentum_drift", figure(drift[0]));
}

// A steel rod (E 2e11, 1 m, 2 cm) under gravity at Bullet's 1/60 s, its stable explicit step
// a thousand times shorter: the implicit step converges every step and settles on the static
// solve's shape.
TEST(CosseratDynamics, SteelRodAtBulletsSubstepSettlesOnItsStaticShape) {
    const CosseratSettings s = circularRod(1.0, 20, 0.02, 2e11, 7800);
    CosseratRod rod(s), reference(s);
    rod.clamp(0);
    reference.clamp(0);
    rod.setGravity({0, 0, -9.81});
    reference.setGravity({0, 0, -9.81});
    ASSERT_TRUE(reference.solveStatic().converged);
    int most = 0;
    for (int k = 0; k < 60; ++k) {
        rod.step(1.0 / 60, CosseratIntegrator::Implicit);
        most = std::max(most, rod.lastNewtonIterations());
    }
    const double want = reference.positions().back().z;
    EXPECT_NEAR(rod.positions().back().z, want, 0.01 * std::abs(want));
    EXPECT_LE(most, 5);
    RecordProperty("most_newton_iterations", figure(most));
}

}  // namespace
}  // namespace cgarods::test

namespace cgarods::test {
namespace {

// A stiff rod pinned at one end swings as a physical pendulum, T = 2 pi sqrt(2 L / (3 g)) for a
// small swing (the lumped rod's inertia about the pin is m L^2 / 3 to 0.3% on 10 segments), its
// pinned end where it was; the implicit step at 1/240 s.
TEST(CosseratDynamics, ARodPinnedAtAnEndSwingsAsAPendulum) {
    CosseratSettings s = circularRod(0.5, 10, 0.02, 1e9, 1000);
    const double start = 0.1;  // rad below the horizontal... from hanging: turned by 0.1 rad about y
    CosseratRod rod(s, cga::rigidMotion(cga::rotor({0, 1, 0}, M_PI / 2 - start), {0, 0, 0}));
    rod.pin(0);
    rod.setGravity({0, 0, -9.81});
    std::vector<double> crossings;
    double prev = rod.positions().back().x;
    const double dt = 1.0 / 240, want = 2 * M_PI * std::sqrt(2 * 0.5 / (3 * 9.81));
    for (double t = dt; t < 2.2 * want; t += dt) {
        rod.step(dt, CosseratIntegrator::Implicit);
        const double x = rod.positions().back().x;
        if ((prev < 0) != (x < 0)) crossings.push_back(t - dt * x / (x - prev));
        prev = x;
        ASSERT_LT(cga::norm(rod.positions().front()), 1e-12) << "the pin holds";
    }
    ASSERT_GE(crossings.size(), 3u);
    const double period = 2 * (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
    EXPECT_NEAR(period, want, 0.01 * want);
}

// A driven root (a hand dragging a hose along y at 0.5 m/s while turning it about z) is exactly
// where its motion puts it at every step, and the rod follows without stretching.
TEST(CosseratDynamics, ADrivenNodeFollowsItsMotion) {
    CosseratSettings s = circularRod(0.5, 10, 0.02, 1e7, 1000);
    s.material.setRayleighDamping(2, 0);
    CosseratRod rod(s);
    const auto motion = [](double t) { return cga::rigidMotion(cga::rotor({0, 0, 1}, 0.3 * t), {0, 0.5 * t, 0}); };
    rod.drive(0, motion);
    for (int k = 1; k <= 60; ++k) {
        rod.step(1.0 / 60, CosseratIntegrator::Implicit);
        const cga::Motor want = motion(k / 60.0);  // the root started at the identity
        const cga::Motor& got = rod.motors().front();
        ASSERT_LT(cga::norm(cga::location(got) - cga::location(want)), 1e-12) << "step " << k;
        ASSERT_NEAR(std::abs(got.s * want.s + got.e12 * want.e12 + got.e13 * want.e13 + got.e23 * want.e23), 1, 1e-12);
    }
    double stretch = 0;
    for (int seg = 0; seg < rod.segmentCount(); ++seg) stretch = std::max(stretch, std::abs(rod.strain(seg)[3]));
    EXPECT_LT(stretch, 1e-3);
    EXPECT_NEAR(rod.positions().back().y, 0.5, 0.2);  // it came along
    EXPECT_THROW(rod.drive(0, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace cgarods::test

namespace cgarods::test {
namespace {

// The explicit stable step is 2 / omega_max of the linearised rod (all its modes: the dense
// generalized eigenproblem) to 1%; Verlet at 0.9 of it keeps a swinging rod's energy.
TEST(CosseratDynamics, StableStepIsABoundThatVerletKeeps) {
    const reference::Beam b = slenderBeam();
    CosseratRod rod = cosseratCantilever(b, 10);
    const int n = rod.nodeCount();
    Eigen::MatrixXd K, M;
    linearised(rod, K, M);
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(K, M);
    const double exact = 2 / std::sqrt(eig.eigenvalues().maxCoeff());
    const double bound = rod.maxStableTimeStep();
    EXPECT_NEAR(bound, exact, 0.01 * exact);
    RecordProperty("stable_step_over_exact", figure(bound / exact));
    // A sagging start released, 0.9 of the bound, 2000 steps: the energy stays.
    rod.setNodeLoad(n - 1, {0, 0, -1e-3}, {0, 0, 0});
    ASSERT_TRUE(rod.solveStatic().converged);
    rod.setNodeLoad(n - 1, {0, 0, 0}, {0, 0, 0});
    const double E0 = rod.elasticEnergy() + rod.kineticEnergy();
    for (int k = 0; k < 2000; ++k) rod.step(0.9 * bound, CosseratIntegrator::Verlet);
    EXPECT_NEAR(rod.elasticEnergy() + rod.kineticEnergy(), E0, 1e-2 * E0);
}

}  // namespace
}  // namespace cgarods::test
