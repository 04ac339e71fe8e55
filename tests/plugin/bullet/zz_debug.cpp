#include "bullet_test_util.h"
namespace cgarods::test {
void plane(double friction) {
    Scene scene;
    scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    RodBody* rod = scene.rod(softRod(), at(0, 0, 0.15));
    rod->setFriction(btScalar(friction));
    int k = 0;
    scene.run(1.0, 1.0 / 240, [&] {
        double pen = 0; int touching = 0;
        for (const RodContact& c : rod->contacts()) { pen = std::max(pen, c.penetration); ++touching; }
        cga::Vec3 m = meanPosition(rod->rod());
        if (k++ % 12 == 0)
            std::printf("t %.4f centre %.5f %.5f %.5f pen %.3g mm touching %d pending? anchors %zu steps %d vz0 %.3g\n", 0.0 + k / 240.0, m.x, m.y, m.z, 1e3 * pen, touching,
                        rod->anchors().size(), scene.world.rodSystem().lastRodSteps(), rod->rod().velocity(0).z);
    });
}

TEST(Debug, Plane0) { plane(0); }
TEST(Debug, Plane1) { plane(1); }
}
namespace cgarods::test {
TEST(Debug, CorePlane) {
    auto s = softRod();
    Rod rod(s, cga::toMotor(cga::translator({0, 0, 0.15})));
    rod.setGravity({0, 0, -9.81});
    rod.addPlane(cga::plane({0, 0, 1}, 0.0));
    ContactSettings c; c.friction = 1.0; c.hardness = 1e4; c.damping = 2 * std::sqrt(1e4 * 0.004); c.threshold = 0.004;
    rod.setContact(c);
    double dt = 0.9 * rod.criticalTimeStep();
    for (int k = 0; k < 20; ++k) {
        for (int j = 0; j < static_cast<int>(0.05 / dt); ++j) rod.step(dt);
        cga::Vec3 m = meanPosition(rod);
        std::printf("core t %.3f centre %.5f %.5f %.5f\n", rod.diagnostics().time, m.x, m.y, m.z);
    }
}
}
namespace cgarods::test {
TEST(Debug, Sphere) {
    Scene scene;
    scene.body(scene.shape<btSphereShape>(btScalar(0.3)), 0, btVector3(0, 0, 0));
    RodBody* rod = scene.rod(softRod(), at(0, 0, 0.45));
    int k = 0;
    scene.run(6.0, 1.0 / 240, [&] {
        if (k++ % 60) return;
        double vmax = 0; int imax = 0;
        for (int i = 0; i < rod->rod().nodeCount(); ++i) { double v = cga::norm(rod->rod().velocity(i)); if (v > vmax) { vmax = v; imax = i; } }
        cga::Vec3 m = meanPosition(rod->rod());
        cga::Vec3 x = rod->rod().position(imax);
        double pen = 0; for (const RodContact& c : rod->contacts()) pen = std::max(pen, c.penetration);
        std::printf("t %.2f centre %.4f %.4f %.4f vmax %.3g at node %d (%.3f %.3f %.3f) contacts %zu pen %.3g KE %.3g E %.3g\n", k / 240.0, m.x, m.y, m.z, vmax, imax, x.x, x.y, x.z, rod->contacts().size(), pen, rod->rod().diagnostics().kineticEnergy, rod->rod().diagnostics().elasticEnergy);
    });
}
}
