#include <cgarods/plugin.h>

#include <LinearMath/btScalar.h>
#include <gtest/gtest.h>

#include <cstring>

#ifndef CGAROD_EXPECT_BULLET_DOUBLE
#error "CGAROD_EXPECT_BULLET_DOUBLE is set by tests/CMakeLists.txt from CGAROD_BULLET_DOUBLE"
#endif

TEST(Plugin, VersionIsNotEmpty) {
    ASSERT_NE(cgarods::version(), nullptr);
    EXPECT_GT(std::strlen(cgarods::version()), 0u);
}

TEST(Plugin, PrecisionMatchesOption) {
    EXPECT_EQ(cgarods::bulletUsesDoublePrecision(), CGAROD_EXPECT_BULLET_DOUBLE != 0);
    // This file got BT_USE_DOUBLE_PRECISION (or not) from cgarods::plugin's usage requirements.
    EXPECT_EQ(sizeof(btScalar), CGAROD_EXPECT_BULLET_DOUBLE ? sizeof(double) : sizeof(float));
}

TEST(Plugin, BulletVersion) { EXPECT_EQ(cgarods::bulletVersion(), btGetVersion()); }

TEST(Plugin, BulletWorldSteps) {
    // Free fall for 1 s: 1/2 g t^2 = 4.905 m; the semi-implicit integrator overshoots slightly.
    EXPECT_NEAR(cgarods::bulletFallDistance(), 4.9, 0.2);
}
