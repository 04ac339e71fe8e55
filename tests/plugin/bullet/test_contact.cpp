// Rods resting on Bullet shapes: every collider kind through the one contact path.
#include "bullet_test_util.h"

namespace cgarods::test {
namespace {

TEST(BulletContact, RodRestsOnStaticPlane) {
    Scene scene;
    btCollisionShape* ground = scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0));
    scene.body(ground, 0, btVector3(0, 0, 0));
    RodBody* rod = scene.rod(softRod(), at(0, 0, 0.1));
    scene.run(2.0, 1.0 / 240);
    const auto [lo, hi] = zRange(rod->rod());
    std::printf("plane: z in [%g, %g], steps %d, contacts %zu\n", lo, hi, scene.world.rodSystem().lastRodSteps(),
                rod->contacts().size());
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    EXPECT_NEAR(lo, rod->contactRadius(), 0.5 * rod->contactRadius());
}

}  // namespace
}  // namespace cgarods::test
