// Kinematic bodies that a game moves once a frame, holding rods: the rods see them move through
// the frame's substeps (kinematic_bodies.cpp), not jump once a frame.
#include "bullet_test_util.h"

#include <cstdio>
#include <vector>

namespace cgarods::test {
namespace {

// A soft rod held at one end by a kinematic box that the game moves along +y at `speed` (m/s)
// and turns about the rod's axis (x) at `turnRate` (rad/s), setting its motion state once a frame
// (60 Hz), Bullet stepping 4 substeps a frame. Returns, after every substep over `seconds`, the
// held end's mean y, or with a turn the position of a corner of the held end.
std::vector<cga::Vec3> heldEndOverSubsteps(double speed, double turnRate, double seconds) {
    Scene scene(0.0);
    btRigidBody* box = scene.body(scene.shape<btBoxShape>(btVector3(0.02, 0.02, 0.02)), 0, btVector3(-0.15, 0, 0.5));
    box->setCollisionFlags(box->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    box->setActivationState(DISABLE_DEACTIVATION);
    RodBody* rod = scene.rod(softRod(0.3, 0.04, 3), at(0, 0, 0.5));
    const std::vector<int> end = restNodesWhere(rod->rod(), [](const cga::Vec3& x) { return x.x < -0.15 + 1e-9; });
    rod->attach(end, box);
    struct Record {
        RodBody* rod;
        const std::vector<int>* end;
        bool corner;
        std::vector<cga::Vec3> x;
    } record{rod, &end, turnRate != 0, {}};
    scene.world.setInternalTickCallback(
        [](btDynamicsWorld* world, btScalar) {
            auto& r = *static_cast<Record*>(world->getWorldUserInfo());
            cga::Vec3 x{0, 0, 0};
            for (int i : *r.end) x = x + (1.0 / double(r.end->size())) * r.rod->rod().position(i);
            r.x.push_back(r.corner ? r.rod->rod().position(r.end->front()) : x);
        },
        &record);
    const double frame = 1.0 / 60;
    for (int f = 0; f < int(seconds / frame + 0.5); ++f) {
        const double t = (f + 1) * frame;
        const btTransform T(btQuaternion(btVector3(1, 0, 0), btScalar(turnRate * t)), btVector3(-0.15, btScalar(speed * t), 0.5));
        box->getMotionState()->setWorldTransform(T);
        scene.world.stepSimulation(btScalar(frame), 8, btScalar(frame / 4));
    }
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    return record.x;
}

// The held end moves by the same amount every substep: v dt (2.08 mm at 0.5 m/s and 1/240 s),
// not by a frame's motion at the first substep of each frame and nothing at the other three (309%
// of v dt off, measured without following the body through the frame).
TEST(KinematicBody, ARodHeldByABodyMovedOnceAFrameFollowsItSmoothly) {
    const double speed = 0.5, dt = 1.0 / 240;
    const std::vector<cga::Vec3> x = heldEndOverSubsteps(speed, 0.0, 1.0);
    ASSERT_GE(x.size(), 240u);
    double worst = 0;
    for (size_t k = x.size() / 2; k < x.size(); ++k) worst = std::max(worst, std::abs((x[k].y - x[k - 1].y) - speed * dt));
    std::printf("  held end: largest change of a substep's move from v dt = %.4f mm, %.2f%% of v dt; at 1 s it is at y %.4f m "
                "(the box at %.4f m)\n",
                1e3 * worst, 100 * worst / (speed * dt), x.back().y, speed * 1.0);
    EXPECT_LT(worst, 0.02 * speed * dt);
    EXPECT_NEAR(x.back().y, speed * 1.0, 1e-3);
}

// Turned once a frame (3 rad/s about the rod's axis): a corner of the held end moves by a smooth
// arc from one substep to the next, not by a frame's turn at the first substep of each frame
// (427% of the mean arc, measured without following the body through the frame).
TEST(KinematicBody, ARodHeldByABodyTurnedOnceAFrameFollowsItSmoothly) {
    const std::vector<cga::Vec3> x = heldEndOverSubsteps(0.0, 3.0, 1.0);
    ASSERT_GE(x.size(), 240u);
    double worst = 0, mean = 0;
    const size_t first = x.size() / 2;
    for (size_t k = first; k < x.size(); ++k) {
        const double arc = cga::norm(x[k] - x[k - 1]), before = cga::norm(x[k - 1] - x[k - 2]);
        worst = std::max(worst, std::abs(arc - before));
        mean += arc / double(x.size() - first);
    }
    std::printf("  held corner: %.4f mm a substep on average; largest change from one substep's to the next's %.4f mm, %.2f%%\n",
                1e3 * mean, 1e3 * worst, 100 * worst / mean);
    EXPECT_GT(mean, 1e-4);  // m: it turns
    EXPECT_LT(worst, 0.05 * mean);
}

}  // namespace
}  // namespace cgarods::test
