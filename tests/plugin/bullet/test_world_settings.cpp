// What a world controls about a rod: friction through Bullet's combined-friction callback, and the
// settings a world either honours or refuses with a message (rod_body.h, "Settings in a world").
#include "bullet_test_util.h"

#include <BulletCollision/CollisionDispatch/btManifoldResult.h>

#include <stdexcept>
#include <string>
#include <utility>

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

// Expects one substep to refuse the rod: it does not move, and the system's errors name `what`
// (an exception from inside stepSimulation would leave Bullet's substep half done).
void expectRefusedInStep(Scene& scene, const RodBody& rod, const std::string& what) {
    const std::vector<cga::Vec3> before = rod.rod().positions();
    scene.world.stepSimulation(btScalar(1.0 / 240), 1, btScalar(1.0 / 240));
    const std::vector<std::string>& errors = scene.world.rodSystem().errors();
    bool named = false;
    for (const std::string& e : errors) named = named || e.find(what) != std::string::npos;
    EXPECT_TRUE(named) << "no error naming " << what << " among " << errors.size();
    for (size_t i = 0; i < before.size(); ++i) EXPECT_EQ(rod.rod().positions()[i].z, before[i].z) << "node " << i;
}

// Expects f() to throw std::invalid_argument whose message contains `what`.
template <class F>
void expectRefused(F&& f, const std::string& what) {
    try {
        f();
        ADD_FAILURE() << "not refused: " << what;
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

// The deepest contact of the soft rod resting 1 s on a plane, with its contact hardness scaled
// after the body was made.
double restingDepth(double hardnessScale) {
    Scene scene;
    scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    RodBody* rod = scene.rod(softRod(0.3, 0.04, 3), at(0, 0, 0.0205));
    ContactSettings contact = rod->rod().contact();
    contact.hardness *= hardnessScale;
    rod->rod().setContact(contact);
    scene.run(1.0, 1.0 / 240);
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    double depth = 0;
    for (const RodContact& c : rod->contacts()) depth = std::max(depth, c.penetration);
    return depth;
}

// The hardness the body sets when it is made is a default: one set afterwards is what the
// contacts use (a tenth as hard rests deeper; the held force of rod_body.h takes most of a steady
// load off the spring, so the depth is small either way).
TEST(BulletWorldSettings, HardnessSetAfterTheBodyIsMadeIsHonoured) {
    const double made = restingDepth(1.0), soft = restingDepth(0.1);
    std::printf("resting depth: %.3g mm at the body's hardness, %.3g mm at a tenth of it\n", 1e3 * made, 1e3 * soft);
    EXPECT_GT(made, 0.0);
    EXPECT_GT(soft, 2.0 * made);
}

// ContactSettings damping, friction and threshold are the world's to set (the damping ratio,
// Bullet's friction, the contact radius): a changed one is refused by addRod (it throws) and by
// the next substep (the rod does not step; RodSystem::errors() names the field).
TEST(BulletWorldSettings, ContactSettingsTheWorldControlsAreRefused) {
    auto settings = softRod(0.3, 0.04, 3);
    const std::pair<const char*, void (*)(ContactSettings&)> fields[] = {
        {"ContactSettings.damping", [](ContactSettings& c) { c.damping = 5; }},
        {"ContactSettings.friction", [](ContactSettings& c) { c.friction = 0.9; }},
        {"ContactSettings.threshold", [](ContactSettings& c) { c.threshold = 0.001; }},
    };
    for (const auto& [field, change] : fields) {
        SCOPED_TRACE(field);
        Scene scene;
        {  // changed before the rod joins the world: addRod refuses it, and the rod stays out
            RodBody rod(settings, at(0, 0, 0.1));
            ContactSettings c = rod.rod().contact();
            change(c);
            rod.rod().setContact(c);
            expectRefused([&] { scene.world.addRod(&rod); }, field);
            EXPECT_EQ(scene.world.getNumRods(), 0);
            EXPECT_FALSE(rod.getBroadphaseHandle());
        }
        RodBody* rod = scene.rod(settings, at(0, 0, 0.1));
        scene.run(0.05, 1.0 / 240);
        const ContactSettings made = rod->rod().contact();
        ContactSettings c = made;
        change(c);
        rod->rod().setContact(c);  // changed in the world: the next substep refuses it
        expectRefusedInStep(scene, *rod, field);
        rod->rod().setContact(made);
        scene.run(0.05, 1.0 / 240);  // as made again: it steps
        EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    }
}

// A rod falls with the world's gravity until it has its own (RodBody::setGravity, or
// rod().setGravity to another value), which is then kept when the world's changes.
TEST(BulletWorldSettings, ARodsOwnGravityIsHonoured) {
    Scene scene;  // -9.81
    auto settings = softRod(0.3, 0.04, 3, Integrator::VerletIC, Warping::None, 1e6, 1e-4, 0.0);  // no mass damping
    RodBody* world = scene.rod(settings, at(0, 0, 10));
    RodBody* weightless = scene.rod(settings, at(0, 1, 10));
    weightless->setGravity(btVector3(0, 0, 0));
    RodBody* moon = scene.rod(settings, at(0, 2, 10));
    moon->rod().setGravity({0, 0, -1.62});
    const double seconds = 0.5, start = meanPosition(world->rod()).z;
    scene.run(seconds, 1.0 / 240);
    auto drop = [&](const RodBody* r) { return start - meanPosition(r->rod()).z; };
    const double t2 = 0.5 * seconds * seconds;
    std::printf("dropped in %.2g s: %.4g m (world), %.3g m (own gravity 0), %.4g m (own gravity 1.62)\n", seconds,
                drop(world), drop(weightless), drop(moon));
    EXPECT_FALSE(world->hasOwnGravity());
    EXPECT_TRUE(weightless->hasOwnGravity());
    EXPECT_TRUE(moon->hasOwnGravity());
    EXPECT_NEAR(drop(world), 9.81 * t2, 0.01 * 9.81 * t2);
    EXPECT_NEAR(drop(weightless), 0.0, 1e-9);
    EXPECT_NEAR(drop(moon), 1.62 * t2, 0.01 * 1.62 * t2);
    scene.world.setGravity(btVector3(0, 0, btScalar(-5)));
    scene.run(1.0 / 240, 1.0 / 240);
    EXPECT_EQ(world->rod().gravity().z, -5.0);
    EXPECT_EQ(weightless->rod().gravity().z, 0.0);
    EXPECT_EQ(moon->rod().gravity().z, -1.62);
}

// A rod's transform is the identity: RodBody::setWorldTransform refuses any other (it throws),
// and one set through Bullet's base class is refused at the next substep (the rod does not step).
TEST(BulletWorldSettings, ARodsWorldTransformIsRefused) {
    Scene scene;
    RodBody* rod = scene.rod(softRod(0.3, 0.04, 3), at(0, 0, 0.1));
    expectRefused([&] { rod->setWorldTransform(at(1, 0, 0)); }, "RodBody::setWorldTransform");
    rod->setWorldTransform(btTransform::getIdentity());  // the identity is fine
    scene.run(1.0 / 240, 1.0 / 240);
    btCollisionObject* object = rod;
    object->setWorldTransform(at(1, 0, 0));
    expectRefusedInStep(scene, *rod, "world transform");
    object->setWorldTransform(btTransform::getIdentity());
    scene.run(1.0 / 240, 1.0 / 240);
    EXPECT_FALSE(rod->rod().failed());
}

// A game's respawn of a failed rod: a rod stepped past its critical step stops as unstable;
// RodSystem::reset puts it back where it was made, and in the world it then falls and rests on
// the ground, stable.
TEST(BulletWorldSettings, AFailedRodResetStepsAgain) {
    Scene scene;
    scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    RodBody* rod = scene.rod(softRod(0.3, 0.04, 3, Integrator::VerletIC, Warping::None, 1e6), at(0, 0, 0.05));
    const cga::Vec3 made = meanPosition(rod->rod());
    // Stepped by hand past its critical step (a world degrades to implicit steps instead).
    rod->rod().setVelocity(0, {0, 0, 1});
    for (int k = 0; k < 5000 && !rod->rod().failed(); ++k) rod->rod().step(2.0 * rod->rod().criticalTimeStep());
    ASSERT_TRUE(rod->rod().failed()) << "a rod stepped at twice its critical step did not stop";

    scene.world.rodSystem().reset(rod);
    EXPECT_FALSE(rod->rod().failed());
    EXPECT_LT(cga::norm(meanPosition(rod->rod()) - made), 1e-12);
    double lowest = INFINITY;
    scene.run(1.0, 1.0 / 240, [&] {
        for (int i = 0; i < rod->rod().nodeCount(); ++i) lowest = std::min(lowest, rod->rod().position(i).z);
    });
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    EXPECT_TRUE(scene.world.rodSystem().errors().empty());
    const double drop = made.z - meanPosition(rod->rod()).z;
    std::printf("  after the reset: fell %.2f mm and rests, lowest node %.2f mm above the ground\n", 1e3 * drop, 1e3 * lowest);
    EXPECT_NEAR(drop, 0.03, 2e-3);          // from 5 cm to lying on the ground (its half thickness 2 cm)
    EXPECT_GT(lowest, -1e-3);               // on the ground, not through it
    EXPECT_THROW(scene.world.rodSystem().reset(nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace cgarods::test
