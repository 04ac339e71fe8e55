#include <btBulletDynamicsCommon.h>
#include <cgarods/bullet/plugin.h>
#include <cgarods/bullet/rod_world.h>

#include <LinearMath/btScalar.h>
#include <gtest/gtest.h>

#include <cstring>

#ifndef CGAROD_EXPECT_BULLET_DOUBLE
#error "CGAROD_EXPECT_BULLET_DOUBLE is set by tests/CMakeLists.txt from CGAROD_BULLET_DOUBLE"
#endif
#ifndef CGAROD_EXPECT_BULLET_VERSION
#error "CGAROD_EXPECT_BULLET_VERSION is set by tests/CMakeLists.txt from the Bullet package's version"
#endif

TEST(Plugin, VersionIsNotEmpty) {
    ASSERT_NE(cgarods::version(), nullptr);
    EXPECT_GT(std::strlen(cgarods::version()), 0u);
}

TEST(Plugin, PrecisionMatchesOption) {
    EXPECT_EQ(cgarods::bulletUsesDoublePrecision(), CGAROD_EXPECT_BULLET_DOUBLE != 0);
    // This file got BT_USE_DOUBLE_PRECISION (or not) from cgarods::bullet's usage requirements.
    EXPECT_EQ(sizeof(btScalar), CGAROD_EXPECT_BULLET_DOUBLE ? sizeof(double) : sizeof(float));
    // The plugin's report agrees with the define this file was compiled with.
#ifdef BT_USE_DOUBLE_PRECISION
    EXPECT_TRUE(cgarods::bulletUsesDoublePrecision());
#else
    EXPECT_FALSE(cgarods::bulletUsesDoublePrecision());
#endif
}

// The Bullet the plugin was compiled against (its headers' btGetVersion()) and the one this test
// was, against the version of the package CMake found (BulletConfig.cmake's BULLET_VERSION_STRING,
// "3.24" -> 324): headers from another Bullet on the include path fail it.
TEST(Plugin, BulletVersionIsTheConfiguredOne) {
    if (CGAROD_EXPECT_BULLET_VERSION == 0) GTEST_SKIP() << "the Bullet package gave no BULLET_VERSION_STRING";
    EXPECT_EQ(cgarods::bulletVersion(), CGAROD_EXPECT_BULLET_VERSION);
    EXPECT_EQ(btGetVersion(), CGAROD_EXPECT_BULLET_VERSION);
}

TEST(Plugin, RodWorldIsADiscreteDynamicsWorld) {
    // The world a Bullet app already knows: its type and its stepping, with no rods in it.
    btDefaultCollisionConfiguration config;
    btCollisionDispatcher dispatcher(&config);
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    cgarods::RodDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
    EXPECT_EQ(world.getWorldType(), BT_DISCRETE_DYNAMICS_WORLD);
    world.setGravity(btVector3(0, 0, btScalar(-9.81)));
    btSphereShape shape(btScalar(0.1));
    btDefaultMotionState motion(btTransform(btQuaternion::getIdentity(), btVector3(0, 0, 10)));
    btVector3 inertia(0, 0, 0);
    shape.calculateLocalInertia(1, inertia);
    btRigidBody body(btRigidBody::btRigidBodyConstructionInfo(1, &motion, &shape, inertia));
    world.addRigidBody(&body);
    for (int i = 0; i < 60; ++i) world.stepSimulation(btScalar(1.0 / 60), 0);
    // Free fall for 1 s: 1/2 g t^2 = 4.905 m; the semi-implicit integrator overshoots slightly.
    EXPECT_NEAR(10.0 - double(body.getWorldTransform().getOrigin().z()), 4.9, 0.2);
    world.removeRigidBody(&body);
}
