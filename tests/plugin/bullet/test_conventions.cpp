// Rods follow Bullet's conventions: filtering, rayTest, debug drawing, removal, sleeping, kinematic
// and sleeping rigid bodies, contact reports, attachments, and the action adapter.
#include "bullet_test_util.h"

namespace cgarods::test {
namespace {

std::vector<int> endNodes(const Rod& rod, double x) {
    return restNodesWhere(rod, reference::onPlaneX(x));
}

// The nodes of a hanging rod at height z (rest).
std::vector<int> nodesAtHeight(const Rod& rod, double z) {
    return restNodesWhere(rod, [&](const cga::Vec3& p) { return std::abs(p.z - z) < 1e-6; });
}

// A rod resting on a static ground plane (the scene most of these tests start from).
struct GroundScene : Scene {
    btRigidBody* ground;
    RodBody* rod;
    GroundScene() {
        ground = body(shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
        rod = Scene::rod(softRod(), at(0, 0, 0.03));
    }
};

TEST(BulletConventions, RodIsItsOwnCollisionObjectType) {
    GroundScene s;
    EXPECT_EQ(s.rod->getInternalType(), int(btCollisionObject::CO_USER_TYPE));
    EXPECT_EQ(RodBody::upcast(static_cast<btCollisionObject*>(s.rod)), s.rod);
    EXPECT_EQ(RodBody::upcast(static_cast<btCollisionObject*>(s.ground)), nullptr);
    EXPECT_EQ(btRigidBody::upcast(static_cast<btCollisionObject*>(s.rod)), nullptr);
    EXPECT_FALSE(s.rod->isStaticOrKinematicObject());
    EXPECT_EQ(s.rod->getCollisionShape()->getShapeType(), int(CUSTOM_CONCAVE_SHAPE_TYPE));
    // The AABB holds the rod's contact spheres, and follows it.
    btVector3 lo, hi;
    s.rod->getCollisionShape()->getAabb(s.rod->getWorldTransform(), lo, hi);
    const double r = s.rod->contactRadius();
    EXPECT_NEAR(double(lo.x()), -0.3 - r, 1e-6);  // (btScalar may be float)
    EXPECT_NEAR(double(hi.z()), 0.05 + r, 1e-6);
    s.run(0.5, 1.0 / 240);
    btVector3 lo2, hi2;
    s.rod->getCollisionShape()->getAabb(s.rod->getWorldTransform(), lo2, hi2);
    EXPECT_LT(double(hi2.z()), double(hi.z()) - 0.005);  // it fell 1 cm onto the ground
    EXPECT_EQ(s.world.getNumRods(), 1);
    EXPECT_THROW(s.rod->setContactRadius(0), std::invalid_argument);
    EXPECT_THROW(s.rod->attach({10000}, nullptr), std::invalid_argument);
    EXPECT_THROW(RodBody(nullptr), std::invalid_argument);
}

TEST(BulletConventions, CollisionFilteringIsHonoured) {
    // A small box whose mask leaves out the rod's group falls through it onto the ground; one
    // with the default filter rests on it. (A ball on a 4 cm rod balances on a line and rolls
    // off, as it would in life: the rod's contact is its surface, not spheres it can dip between.)
    for (bool filtered : {false, true}) {
        GroundScene s;
        s.run(0.5, 1.0 / 240);
        btRigidBody* ball = s.body(s.shape<btBoxShape>(btVector3(0.015, 0.015, 0.015)), 0.1, btVector3(0, 0, 0.15));
        s.world.removeRigidBody(ball);
        if (filtered)
            s.world.addRigidBody(ball, 64, btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::DefaultFilter);
        else
            s.world.addRigidBody(ball);
        s.run(1.5, 1.0 / 240);
        const double z = double(ball->getCenterOfMassPosition().z());
        std::printf("%s box ends at z = %.4g\n", filtered ? "filtered" : "default", z);
        if (filtered)
            EXPECT_NEAR(z, 0.015, 0.002);  // on the ground, through the rod
        else
            EXPECT_NEAR(z, 0.04 + 0.015, 0.002);  // on the rod's top (z = 0.04)
    }
}

TEST(BulletConventions, RayTestHitsTheRod) {
    GroundScene s;
    s.run(0.5, 1.0 / 240);
    btCollisionWorld::ClosestRayResultCallback ray(btVector3(0.1, 0.005, 1), btVector3(0.1, 0.005, -1));
    s.world.rayTest(ray.m_rayFromWorld, ray.m_rayToWorld, ray);
    ASSERT_TRUE(ray.hasHit());
    EXPECT_EQ(ray.m_collisionObject, s.rod);
    const double top = zRange(s.rod->rod()).second;
    EXPECT_NEAR(double(ray.m_hitPointWorld.z()), top, 1e-3);
    EXPECT_NEAR(double(ray.m_hitNormalWorld.z()), 1.0, 1e-3);
    // A ray beside the rod hits the ground.
    btCollisionWorld::ClosestRayResultCallback beside(btVector3(0.1, 0.2, 1), btVector3(0.1, 0.2, -1));
    s.world.rayTest(beside.m_rayFromWorld, beside.m_rayToWorld, beside);
    ASSERT_TRUE(beside.hasHit());
    EXPECT_EQ(beside.m_collisionObject, s.ground);
}

struct LineCounter : btIDebugDraw {
    int lines = 0, mode = DBG_DrawWireframe;
    void drawLine(const btVector3&, const btVector3&, const btVector3&) override { ++lines; }
    void drawContactPoint(const btVector3&, const btVector3&, btScalar, int, const btVector3&) override {}
    void reportErrorWarning(const char*) override {}
    void draw3dText(const btVector3&, const char*) override {}
    void setDebugMode(int m) override { mode = m; }
    int getDebugMode() const override { return mode; }
};

TEST(BulletConventions, DebugDrawDrawsTheRodsSurface) {
    GroundScene s;
    LineCounter withRod, without;
    s.world.setDebugDrawer(&withRod);
    s.world.debugDrawWorld();
    s.world.removeRod(s.rod);
    s.world.setDebugDrawer(&without);
    s.world.debugDrawWorld();
    s.world.setDebugDrawer(nullptr);
    const int triangles = static_cast<int>(s.rod->sphereTree().triangles().size());
    std::printf("debug draw: %d lines with the rod, %d without, %d surface triangles\n", withRod.lines, without.lines, triangles);
    EXPECT_EQ(withRod.lines - without.lines, 3 * triangles);  // every surface triangle's three edges
}

TEST(BulletConventions, RemovalIsClean) {
    GroundScene s;
    btRigidBody* ball = s.body(s.shape<btBoxShape>(btVector3(0.015, 0.015, 0.015)), 0.1, btVector3(0, 0, 0.1));
    s.run(1.0, 1.0 / 240);
    ASSERT_GT(double(ball->getCenterOfMassPosition().z()), 0.05);  // on the rod
    s.world.removeCollisionObject(s.rod);
    EXPECT_EQ(s.world.getNumRods(), 0);
    EXPECT_EQ(s.rod->getBroadphaseHandle(), nullptr);
    s.run(1.0, 1.0 / 240);
    EXPECT_NEAR(double(ball->getCenterOfMassPosition().z()), 0.015, 0.002);  // it fell to the ground
    btCollisionWorld::ClosestRayResultCallback ray(btVector3(0.2, 0, 1), btVector3(0.2, 0, -1));
    s.world.rayTest(ray.m_rayFromWorld, ray.m_rayToWorld, ray);
    EXPECT_EQ(ray.m_collisionObject, s.ground);
}

TEST(BulletConventions, RodsSleepAndWake) {
    GroundScene s;
    s.run(4.0, 1.0 / 240);
    ASSERT_EQ(s.rod->getActivationState(), ISLAND_SLEEPING);
    const std::vector<cga::Vec3> asleep = s.rod->rod().positions();
    s.run(0.5, 1.0 / 240);
    double still = 0;
    for (int i = 0; i < s.rod->rod().nodeCount(); ++i)
        still = std::max(still, cga::norm(s.rod->rod().position(i) - asleep[static_cast<size_t>(i)]));
    EXPECT_EQ(still, 0.0);  // not stepped while asleep
    btRigidBody* ball = s.body(s.shape<btSphereShape>(btScalar(0.03)), 0.5, btVector3(0, 0, 0.2));
    s.run(0.5, 1.0 / 240);
    EXPECT_NE(s.rod->getActivationState(), ISLAND_SLEEPING);
    double moved = 0;
    for (int i = 0; i < s.rod->rod().nodeCount(); ++i)
        moved = std::max(moved, cga::norm(s.rod->rod().position(i) - asleep[static_cast<size_t>(i)]));
    EXPECT_GT(moved, 1e-4);  // the ball dents it
    EXPECT_GT(double(ball->getCenterOfMassPosition().z()), 0.05);
}

TEST(BulletConventions, KinematicBodyPushesRodAndSleepingBodyWakes) {
    // A kinematic paddle sweeps along x into a resting rod; the rod, pushed, knocks a sleeping box.
    GroundScene s;
    btRigidBody* box = s.body(s.shape<btBoxShape>(btVector3(0.05, 0.05, 0.05)), 0.2, btVector3(0.45, 0, 0.05));
    btRigidBody* paddle = s.body(s.shape<btBoxShape>(btVector3(0.02, 0.2, 0.05)), 0, btVector3(-0.4, 0, 0.05));
    s.world.removeRigidBody(paddle);  // kinematic before it is added, as Bullet wants
    paddle->setCollisionFlags(paddle->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    paddle->setActivationState(DISABLE_DEACTIVATION);
    s.world.addRigidBody(paddle);
    s.run(3.0, 1.0 / 240);
    ASSERT_EQ(box->getActivationState(), ISLAND_SLEEPING);
    const double boxX = double(box->getCenterOfMassPosition().x());
    const double rodX = meanPosition(s.rod->rod()).x;
    double t = 0;
    s.run(1.0, 1.0 / 240, [&] {
        t += 1.0 / 240;
        btTransform T = paddle->getWorldTransform();
        T.setOrigin(btVector3(btScalar(-0.4 + 0.3 * t), 0, btScalar(0.05)));
        paddle->getMotionState()->setWorldTransform(T);
    });
    const double pushed = meanPosition(s.rod->rod()).x - rodX;
    std::printf("kinematic paddle: rod moved %.4g m, box moved %.4g m\n", pushed, double(box->getCenterOfMassPosition().x()) - boxX);
    EXPECT_GT(pushed, 0.05);
    EXPECT_GT(double(box->getCenterOfMassPosition().x()) - boxX, 0.01);  // woken and pushed
}

TEST(BulletConventions, ContactsAreReported) {
    GroundScene s;
    s.run(1.0, 1.0 / 240);
    ASSERT_FALSE(s.rod->contacts().empty());
    double total = 0;
    for (const RodContact& c : s.rod->contacts()) {
        EXPECT_EQ(c.object, s.ground);
        EXPECT_NEAR(double(c.normal.z()), 1.0, 1e-6);
        EXPECT_NEAR(double(c.pointOnObject.z()), 0.0, 1e-6);
        total += double(c.impulse.z());
    }
    // At rest the ground carries the rod's weight.
    const double weight = s.rod->rod().settings().totalMass() * 9.81;
    EXPECT_NEAR(total * 240, weight, 0.02 * weight);
}

// A box hangs from a vertical rod clamped at the top: the rod's extension is W L / (E A) plus
// its own weight's rho g L^2 / (2 E), within 3%.
TEST(BulletConventions, BoxHangingFromRodStretchesItAsEAL) {
    Scene s;
    const double L = 0.6, a = 0.04, E = 1e6, rho = 1000, M = 1.0;
    // Along -z from z = 0.6: turned so that the rod's +x runs down.
    RodBody* rod = s.rod(softRod(L, a, 6, Integrator::VerletIC, Warping::None, E, 1e-4, 2.0),
                         at(0, 0, 0.3 + 0.05, btQuaternion(btVector3(0, 1, 0), btScalar(M_PI / 2))));
    rod->rod().pin(nodesAtHeight(rod->rod(), 0.35 + 0.3));
    const std::vector<int> bottom = nodesAtHeight(rod->rod(), 0.35 - 0.3);
    ASSERT_FALSE(bottom.empty());
    btRigidBody* box = s.body(s.shape<btBoxShape>(btVector3(0.05, 0.05, 0.05)), M, btVector3(0, 0, 0.05 - 0.05));
    box->setDamping(btScalar(2), btScalar(2));
    rod->attach(bottom, box);
    s.run(3.0, 1.0 / 240);
    ASSERT_FALSE(rod->rod().failed()) << rod->rod().error();
    double stretch = 0;
    for (int i : bottom) stretch += rod->rod().restPosition(i).z - rod->rod().position(i).z;
    stretch /= static_cast<double>(bottom.size());
    const double expected = M * 9.81 * L / (E * a * a) + rho * 9.81 * L * L / (2 * E);
    std::printf("hanging box: extension %.5g m, E A L predicts %.5g m (%.2f%%)\n", stretch, expected,
                100 * (stretch - expected) / expected);
    EXPECT_NEAR(stretch, expected, 0.03 * expected);
}

TEST(BulletConventions, HangingBoxSwingsAndBendsTheRod) {
    Scene s;
    RodBody* rod = s.rod(softRod(0.6, 0.04, 6, Integrator::VerletIC, Warping::PerElement, 1e6),
                         at(0, 0, 0.35, btQuaternion(btVector3(0, 1, 0), btScalar(M_PI / 2))));
    rod->rod().pin(nodesAtHeight(rod->rod(), 0.65));
    btRigidBody* box = s.body(s.shape<btBoxShape>(btVector3(0.05, 0.05, 0.05)), 0.5, btVector3(0, 0, 0));
    rod->attach(nodesAtHeight(rod->rod(), 0.05), box);
    box->setLinearVelocity(btVector3(1, 0, 0));
    double maxX = 0, minV = 1;
    s.run(1.0, 1.0 / 240, [&] {
        maxX = std::max(maxX, double(box->getCenterOfMassPosition().x()));
        minV = std::min(minV, double(box->getLinearVelocity().x()));
    });
    ASSERT_FALSE(rod->rod().failed()) << rod->rod().error();
    std::printf("swing: box out to x = %.3g m, back at %.3g m/s\n", maxX, minV);
    EXPECT_GT(maxX, 0.02);   // it swung out, bending the rod
    EXPECT_LT(minV, -0.1);   // and the rod brought it back
}

TEST(BulletConventions, AttachmentToAFixedPointHolds) {
    Scene s;
    RodBody* rod = s.rod(softRod(), at(0, 0, 0.5));
    const std::vector<int> left = endNodes(rod->rod(), -0.3);
    rod->attach(left, nullptr);
    s.run(2.0, 1.0 / 240);
    double drift = 0;
    for (int i : left) drift = std::max(drift, cga::norm(rod->rod().position(i) - rod->rod().restPosition(i)));
    EXPECT_LT(drift, 0.01);                              // held (a stiff spring, not a pin)
    EXPECT_LT(zRange(rod->rod()).first, 0.5 - 0.1);      // and the rest of it hangs down
}

// The same coupling for an app with its own world class: a RodAction in a plain
// btDiscreteDynamicsWorld (staggered by a substep).
TEST(BulletConventions, ActionAdapterInAPlainWorld) {
    btDefaultCollisionConfiguration config;
    btCollisionDispatcher dispatcher(&config);
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
    world.setGravity(btVector3(0, 0, btScalar(-9.81)));
    RodAction action(&world);
    world.addAction(&action);
    btBoxShape boxShape(btVector3(0.5, 0.5, 0.1));
    btRigidBody ground(btRigidBody::btRigidBodyConstructionInfo(0, nullptr, &boxShape));
    ground.setWorldTransform(at(0, 0, 0.1));
    world.addRigidBody(&ground);
    RodBody rod(softRod(), at(0, 0, 0.3));
    action.addRod(&rod);
    for (int i = 0; i < 480; ++i) world.stepSimulation(btScalar(1.0 / 240), 1, btScalar(1.0 / 240));
    const auto [lo, hi] = zRange(rod.rod());
    std::printf("action adapter: rod z in [%.4g, %.4g]\n", lo, hi);
    EXPECT_NEAR(lo, 0.2 + rod.contactRadius(), 0.002);
    EXPECT_FALSE(rod.contacts().empty());
    action.removeRod(&rod);
    world.removeAction(&action);
    world.removeRigidBody(&ground);
}

}  // namespace
}  // namespace cgarods::test
