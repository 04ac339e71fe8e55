// Implicit rods in a Bullet world at a game's substep: one rod step a substep whatever the rod's
// stiffness or the bodies on it, contacts and the bodies' masses inside the step.
#include "bullet_test_util.h"
#include "cgarods/bullet/penetration.h"

namespace cgarods::test {
namespace {

// The stress suite's steel bar (0.4 x 0.03 x 0.03 m, E = 2e11 Pa), pinned at both ends, and a
// 0.1 kg box of 4 cm set onto its middle (2 mm above, at `speed`), at Bullet's default substep
// of 1/60 s. An explicit bar needs about 20,000 rod steps a substep for this (8,300 at 1/240 s).
struct SteelBarUnderABox {
    Scene scene;
    RodBody* bar = nullptr;
    btRigidBody* box = nullptr;
    double top = 0;  // the bar's top face, z

    explicit SteelBarUnderABox(double speed) {
        auto settings = softRod(0.4, 0.03, 8, Integrator::Implicit, Warping::PerElement, 2e11, 0.0, 2.0);
        bar = scene.rod(settings, at(0, 0, 0));
        bar->rod().pin(restNodesWhere(bar->rod(), [](const cga::Vec3& x) { return std::abs(std::abs(x.x) - 0.2) < 1e-9; }));
        top = 0.015 + bar->contactRadius();
        box = scene.body(scene.shape<btBoxShape>(btVector3(0.02, 0.02, 0.02)), 0.1, btVector3(0.03, 0, btScalar(top + 0.022)));
        box->setLinearVelocity(btVector3(0, 0, btScalar(-speed)));
        box->setActivationState(DISABLE_DEACTIVATION);
    }
};

TEST(ImplicitCoupling, SteelBarHoldsALightBoxSetOnItAtASixtiethOfASecond) {
    // Set down (an impact still stops the bar: issue 15's note).
    for (double substep : {1.0 / 60, 1.0 / 240}) {
        const double speed = 0;
        SteelBarUnderABox s(speed);
        int mostSteps = 0, steps = 0, unconverged = 0;
        double deepest = 0, lowest = INFINITY;
        s.scene.run(1.0, substep, [&] {
            mostSteps = std::max(mostSteps, s.scene.world.rodSystem().lastRodSteps());
            ++steps;
            if (!s.bar->rod().lastStepConverged()) ++unconverged;
            deepest = std::max(deepest, measurePenetration(s.scene.world).depth);
            lowest = std::min(lowest, double(s.box->getCenterOfMassPosition().z()) - 0.02);
        });
        ASSERT_FALSE(s.bar->rod().failed()) << s.bar->rod().error() << " substep " << substep;
        const double v = double(s.box->getLinearVelocity().length());
        std::printf("  substep 1/%.0f s, box at %.0f m/s: %d rod step(s) a substep at most; deepest %.3f mm (from the geometry); box bottom at "
                    "least %.3f mm above the bar's skin, at rest at %.2g m/s; %d of %d steps unconverged\n",
                    1 / substep, speed, mostSteps, 1e3 * deepest, 1e3 * (lowest - s.top), v, unconverged, steps);
        EXPECT_EQ(mostSteps, 1) << speed;           // no frame spike on impact
        EXPECT_LT(deepest, 2e-3) << speed;          // held
        EXPECT_GT(lowest - s.top, -2e-3) << speed;
        EXPECT_LT(v, 0.05) << speed;                // and resting on it
        // Newton converges (measured unconverged: 0 of 60 and 2 of 240 steps in double Bullet, 2
        // and 3 in float; 59 of 60 before its line search took the step's energy and the first
        // touch)
        EXPECT_LE(10 * unconverged, steps) << speed;
    }
}

// An impact a step cannot follow: the box thrown down at 8 m/s onto the bar at 1/60 s. The
// first contact step fails (the energy check); taken again in pieces (ImplicitSettings::
// maxHalvings) it holds the box. Without the pieces the rod is stopped, and the step it refused
// leaves the box as it found it: still falling, not thrown by that step's impulses. Which
// speeds fail in one piece is round-off's choice (measured in double: 3, 4 and 8 m/s; at 4 m/s
// stopped at 0.24 s even in 8 pieces). In float Bullet none does: the contact's hardness is
// bounded by what the box's float position resolves (RodSystem::precisionHardness, 1.8e6 N/m
// here against the rod's own 3.4e9), and that contact holds the box in one step (measured at 8,
// 10, 15, 20, 25 and 30 m/s; at 12 the box passed through the bar between the contacts found
// at the substep's start). There the test checks that, with no pieces.
TEST(ImplicitCoupling, AnImpactTheStepCannotFollowIsTakenAgainInPieces) {
    const double speed = 8.0;
    const bool floatBullet = sizeof(btScalar) == sizeof(float);
    for (const int halvings : {3, 0}) {
        SteelBarUnderABox s(speed);
        ImplicitSettings is = s.bar->rod().implicitSettings();
        is.maxHalvings = halvings;
        s.bar->rod().setImplicitSettings(is);
        int mostPieces = 0;
        double fastestUp = 0;
        s.scene.run(0.5, 1.0 / 60, [&] {
            mostPieces = std::max(mostPieces, s.bar->rod().lastStepPieces());
            fastestUp = std::max(fastestUp, double(s.box->getLinearVelocity().z()));
        });
        const double bottom = double(s.box->getCenterOfMassPosition().z()) - 0.02;
        std::printf("  max halvings %d: %s; %d pieces at most; box bottom %.3f mm above the bar's skin, fastest up %.3f m/s\n",
                    halvings, s.bar->rod().failed() ? s.bar->rod().error().c_str() : "running", mostPieces, 1e3 * (bottom - s.top),
                    fastestUp);
        if (floatBullet) {
            EXPECT_FALSE(s.bar->rod().failed()) << s.bar->rod().error();
            EXPECT_EQ(mostPieces, 1);
            EXPECT_GT(bottom - s.top, -2e-3);  // held on the bar
            EXPECT_LT(bottom - s.top, 1e-3);   // and resting on it
        } else if (halvings > 0) {
            EXPECT_FALSE(s.bar->rod().failed()) << s.bar->rod().error();
            EXPECT_GE(mostPieces, 2);
            EXPECT_GT(bottom - s.top, -2e-3);  // held on the bar
            EXPECT_LT(bottom - s.top, 1e-3);   // and resting on it
        } else {
            EXPECT_TRUE(s.bar->rod().failed());
            // The refused step's impulses did not reach the box: it falls as it would without
            // the rod (Bullet's 30 substeps of v += g dt, x += v dt from 2 mm above; with those
            // impulses it was 1.29 m below the skin, not 5.27).
            const double dt = 1.0 / 60, fall = 0.002 - speed * 0.5 - 9.81 * dt * dt * 30 * 31 / 2;
            EXPECT_NEAR(bottom - s.top, fall, 1e-3);
            EXPECT_LT(fastestUp, 1e-9);
        }
    }
}

// The budget degrades, not stops: issue 15's clamped 1 m x 5 cm beam (E = 1e8 Pa, Rayleigh beta
// 1e-4 s, Verlet, no warping) at Bullet's default 1/60 s substep needs more rod steps a substep
// than the default budget of 1,000 (501 without beta), and was stopped as unstable at the first
// substep. Now it takes one implicit step a substep and settles at its static sag (0.01% off).
TEST(ImplicitCoupling, AnExplicitBeamPastItsBudgetTakesImplicitStepsAndSettles) {
    auto settings = softRod(1.0, 0.05, 10, Integrator::VerletIC, Warping::None, 1e8, 1e-4, 2.0);
    const auto clamp = [](const cga::Vec3& x) { return x.x < -0.5 + 1e-9; };
    Rod reference(settings);
    reference.pin(restNodesWhere(reference, clamp));
    reference.setGravity({0, 0, -9.81});
    const StaticReport sag = reference.solveStatic();
    ASSERT_TRUE(sag.converged);
    const std::vector<int> tip = restNodesWhere(reference, [](const cga::Vec3& x) { return x.x > 0.5 - 1e-9; });
    const double staticTip = meanPosition(reference).z, staticEnd = reference::meanPosition(reference.positions(), tip).z;

    Scene scene;
    RodBody* beam = scene.rod(settings, at(0, 0, 0));
    beam->rod().pin(restNodesWhere(beam->rod(), clamp));
    int coarse = 0, most = 0;
    scene.run(3.0, 1.0 / 60, [&] {
        coarse = std::max(coarse, scene.world.rodSystem().lastCoarseRods());
        most = std::max(most, scene.world.rodSystem().lastRodSteps());
    });
    ASSERT_FALSE(beam->rod().failed()) << beam->rod().error();
    const double end = reference::meanPosition(beam->rod().positions(), tip).z;
    std::printf("  beam at 1/60 s: %d coarse rod(s), %d rod step(s) a substep at most; tip at %.3f mm, static %.3f mm (centre %.3f)\n",
                coarse, most, 1e3 * end, 1e3 * staticEnd, 1e3 * staticTip);
    EXPECT_EQ(coarse, 1);
    EXPECT_EQ(most, 1);
    EXPECT_NEAR(end, staticEnd, 0.02 * std::abs(staticEnd));
}

}  // namespace
}  // namespace cgarods::test
