#include "bullet_test_util.h"
namespace cgarods::test {
TEST(Debug, RodRod) {
    Scene scene;
    RodBody* lower = scene.rod(softRod(0.6, 0.04, 6, Integrator::VerletIC, Warping::None, 1e7), at(0, 0, 0));
    lower->rod().pin(restNodesWhere(lower->rod(), [](const cga::Vec3& x) { return std::abs(std::abs(x.x) - 0.3) < 1e-9; }));
    RodBody* upper = scene.rod(softRod(0.4, 0.04, 4, Integrator::VerletIC, Warping::None, 1e7),
                               at(0, 0, 0.12, btQuaternion(btVector3(0, 0, 1), btScalar(M_PI / 2))));
    int k = 0;
    scene.run(0.5, 1.0 / 240, [&] {
        if (k++ % 10) return;
        std::printf("t %.3f upper z [%.4f %.4f] lower z [%.4f %.4f] contacts %zu %zu pairs %d aabbU %.3f %.3f aabbL %.3f %.3f\n", k / 240.0, zRange(upper->rod()).first, zRange(upper->rod()).second,
            zRange(lower->rod()).first, zRange(lower->rod()).second, upper->contacts().size(), lower->contacts().size(), scene.world.getPairCache()->getNumOverlappingPairs(),
            double(upper->aabbMin().z()), double(upper->aabbMax().z()), double(lower->aabbMin().z()), double(lower->aabbMax().z()));
    });
}
}
namespace cgarods::test {
TEST(Debug, Ball) {
    Scene scene;
    auto settings = softRod(0.6, 0.04, 6, Integrator::VerletIC, Warping::None, 1e7, 0.0, 2.0);
    RodBody* rod = scene.rod(settings, at(0, 0, 0));
    const auto ends = restNodesWhere(rod->rod(), [](const cga::Vec3& x) { return std::abs(std::abs(x.x) - 0.3) < 1e-9; });
    rod->rod().pin(ends);
    btRigidBody* ball = scene.body(scene.shape<btSphereShape>(btScalar(0.05)), 1.0, btVector3(0, 0, 0.12));
    int k = 0;
    scene.run(0.5, 1.0 / 240, [&] {
        if (k++ % 5) return;
        double pen = 0; for (const RodContact& c : rod->contacts()) pen = std::max(pen, c.penetration);
        std::printf("t %.3f ball z %.4f vz %.3f rod z [%.4f %.4f] contacts %zu pen %.3g steps %d\n", k / 240.0, double(ball->getCenterOfMassPosition().z()), double(ball->getLinearVelocity().z()),
            zRange(rod->rod()).first, zRange(rod->rod()).second, rod->contacts().size(), pen, scene.world.rodSystem().lastRodSteps());
    });
}
}
namespace cgarods::test {
TEST(Debug, Capsule) {
    Scene scene;
    scene.body(scene.shape<btCapsuleShapeZ>(btScalar(0.1), btScalar(0.8)), 0, btVector3(0, 0, 0), btQuaternion(btVector3(0, 1, 0), btScalar(M_PI / 2)));
    RodBody* rod = scene.rod(softRod(), at(0, 0, 0.25));
    int k = 0;
    scene.run(2.0, 1.0 / 240, [&] {
        if (k++ % 12) return;
        cga::Vec3 m = meanPosition(rod->rod());
        double pen = 0; for (const RodContact& c : rod->contacts()) pen = std::max(pen, c.penetration);
        std::printf("t %.3f centre %.4f %.4f %.4f contacts %zu pen %.3g anchors %zu\n", k / 240.0, m.x, m.y, m.z, rod->contacts().size(), pen, rod->anchors().size());
    });
}
}
namespace cgarods::test {
TEST(Debug, Plank) {
    Scene scene;
    RodBody* rails[2];
    for (int k = 0; k < 2; ++k) {
        rails[k] = scene.rod(softRod(0.6, 0.04, 6, Integrator::VerletIC, Warping::None, 1e7), at(0, k ? 0.15 : -0.15, 0));
        rails[k]->rod().pin(restNodesWhere(rails[k]->rod(), [](const cga::Vec3& x) { return std::abs(std::abs(x.x) - 0.3) < 1e-9; }));
    }
    RodBody* plank = scene.rod(softRod(0.5, 0.04, 5, Integrator::VerletIC, Warping::None, 1e7), at(0, 0, 0.12, btQuaternion(btVector3(0, 0, 1), btScalar(M_PI / 2))));
    int k = 0;
    scene.run(1.0, 1.0 / 240, [&] {
        if (k++ % 12) return;
        cga::Vec3 c = meanPosition(plank->rod());
        std::printf("t %.3f plank c %.3f %.3f %.4f z [%.4f %.4f] rails z [%.4f %.4f] [%.4f %.4f] contacts %zu %zu %zu\n", k / 240.0, c.x, c.y, c.z, zRange(plank->rod()).first, zRange(plank->rod()).second,
            zRange(rails[0]->rod()).first, zRange(rails[0]->rod()).second, zRange(rails[1]->rod()).first, zRange(rails[1]->rod()).second, plank->contacts().size(), rails[0]->contacts().size(), rails[1]->contacts().size());
    });
}
}
namespace cgarods::test {
TEST(Debug, Stack) {
    Scene scene;
    auto s0 = softRod(0.6, 0.03, 6, Integrator::VerletIC, Warping::None, 1e7, 0.0, 2.0);
    TetMesh mesh = s0->mesh(); for (cga::Vec3& x : mesh.nodes) x.y *= 4;
    auto settings = std::make_shared<RodSettings>(std::move(mesh), s0->material(), s0->integrator());
    RodBody* lower = scene.rod(settings, at(0, 0, 0));
    lower->rod().pin(restNodesWhere(lower->rod(), [](const cga::Vec3& x) { return std::abs(std::abs(x.x) - 0.3) < 1e-9; }));
    RodBody* upper = scene.rod(softRod(0.5, 0.04, 5, Integrator::VerletIC, Warping::None, 1e7), at(0, 0, 0.1));
    int k = 0;
    scene.run(1.5, 1.0 / 240, [&] {
        if (k++ % 12) return;
        cga::Vec3 c = meanPosition(upper->rod());
        std::printf("t %.3f upper c %.4f %.4f %.4f z [%.4f %.4f] lower z [%.4f %.4f] contacts %zu %zu pend\n", k / 240.0, c.x, c.y, c.z, zRange(upper->rod()).first, zRange(upper->rod()).second,
            zRange(lower->rod()).first, zRange(lower->rod()).second, upper->contacts().size(), lower->contacts().size());
    });
}
}
