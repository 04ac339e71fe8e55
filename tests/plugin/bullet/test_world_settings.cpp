// What a world controls about a rod: friction through Bullet's combined-friction callback, and the
// settings a world either honours or refuses with a message (rod_body.h, "Settings in a world").
#include "bullet_test_util.h"

#include <BulletCollision/CollisionDispatch/btManifoldResult.h>

namespace cgarods::test {
namespace {

// Sets Bullet's combined-friction callback for the scope, and restores what it was.
struct FrictionCallback {
    CalculateCombinedCallback saved = gCalculateCombinedFrictionCallback;
    explicit FrictionCallback(CalculateCombinedCallback f) { gCalculateCombinedFrictionCallback = f; }
    ~FrictionCallback() { gCalculateCombinedFrictionCallback = saved; }
};

btScalar frictionless(const btCollisionObject*, const btCollisionObject*) { return 0; }

// How far along +x the soft rod's centre moves in `seconds` lying on a plane under gravity tilted
// by 20 degrees towards +x (tan 20 = 0.36), rod and plane both of friction 1; no mass-proportional
// damping (which would slow a sliding rod).
double slideOnTiltedPlane(double seconds) {
    const double tilt = 20.0 * M_PI / 180.0;
    Scene scene;
    scene.world.setGravity(btVector3(btScalar(9.81 * std::sin(tilt)), 0, btScalar(-9.81 * std::cos(tilt))));
    btRigidBody* ground = scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    ground->setFriction(1);
    RodBody* rod = scene.rod(softRod(0.3, 0.04, 3, Integrator::VerletIC, Warping::None, 1e6, 1e-4, 0.0), at(0, 0, 0.0205));  // its bottom 0.5 mm above the plane
    rod->setFriction(1);
    const double x0 = meanPosition(rod->rod()).x;
    scene.run(seconds, 1.0 / 240);
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    EXPECT_FALSE(rod->contacts().empty());
    return meanPosition(rod->rod()).x - x0;
}

// Friction is Bullet's combined friction of the rod and the object, taken through
// gCalculateCombinedFrictionCallback: by default the product (1 here: the rod sticks on a slope of
// tan 20 = 0.36); a callback that returns 0 lets it slide as a frictionless block,
// x = g sin(20) t^2 / 2.
TEST(BulletWorldSettings, FrictionComesFromBulletsCombinedFrictionCallback) {
    const double seconds = 0.5;
    const double sticking = slideOnTiltedPlane(seconds);
    double sliding = 0;
    {
        FrictionCallback zero(&frictionless);
        sliding = slideOnTiltedPlane(seconds);
    }
    EXPECT_EQ(gCalculateCombinedFrictionCallback, &btManifoldResult::calculateCombinedFriction);
    const double free = 0.5 * 9.81 * std::sin(20.0 * M_PI / 180.0) * seconds * seconds;
    std::printf("tilted plane: the rod moved %.3g mm with Bullet's default friction, %.4g m with a callback returning 0 "
                "(frictionless %.4g m)\n",
                1e3 * sticking, sliding, free);
    EXPECT_LT(std::abs(sticking), 0.001);
    EXPECT_NEAR(sliding, free, 0.01 * free);
}

}  // namespace
}  // namespace cgarods::test
