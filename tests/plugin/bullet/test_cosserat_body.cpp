// Cosserat rods in a Bullet world (cosserat_body.h) in the scenes users build, at Bullet's
// default 1/60 s substep: cables holding boxes (soft and steel), a rod on dynamic boxes, a light
// box on a stiff bar, a rod spawned into the ground, rayTest. Penetrations are measured from the
// geometry (the rod's axis against the boxes' faces), not from the contacts the rod reports.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "../rod/cosserat/cosserat_test_rods.h"
#include "bullet_test_util.h"
#include "cgarods/bullet/penetration.h"
#include "cgarods_bullet_scene/scene.h"

namespace cgarods {
namespace {

using bullet_scene::Scene;
constexpr double kDt = 1.0 / 60;
constexpr double kG = 9.81;

CosseratSettings cable(double length, int segments, double diameter, double E, double rho) {
    return test::circularRod(length, segments, diameter, E, rho);
}

// A rod from a to b clamped at a (and at b with `bothEnds`), in the scene; and a box body (10 cm
// cube) of mass m at x.
CosseratBody* clampedRod(Scene& scene, const cga::Vec3& a, const cga::Vec3& b, const CosseratSettings& s, bool bothEnds = false) {
    CosseratRod rod = CosseratRod::between(a, b, s);
    rod.clamp(0);
    if (bothEnds) rod.clamp(rod.nodeCount() - 1);
    return scene.cosserat(std::move(rod));
}
btRigidBody* box(Scene& scene, double m, const btVector3& x) { return scene.body(scene.shape<btBoxShape>(btVector3(0.05, 0.05, 0.05)), m, x); }

// How deep the rod (its axis sampled 8 times a segment, swept by its radius) is inside a box
// body, m (<= 0: outside): the box's half extents against the samples in its frame.
double depthInBox(const CosseratBody& rod, const btRigidBody& box) {
    const btBoxShape* shape = static_cast<const btBoxShape*>(box.getCollisionShape());
    const btVector3 h = shape->getHalfExtentsWithMargin();
    const btTransform toBox = box.getWorldTransform().inverse();
    const std::vector<cga::Vec3> x = rod.rod().positions();
    double depth = -INFINITY;
    for (size_t s = 0; s + 1 < x.size(); ++s)
        for (int k = 0; k <= 8; ++k) {
            const btVector3 p = toBox * test::toBtVector((1 - k / 8.0) * x[s] + (k / 8.0) * x[s + 1]);
            const btVector3 d(std::abs(p.x()) - h.x(), std::abs(p.y()) - h.y(), std::abs(p.z()) - h.z());
            const btVector3 out(std::max(d.x(), btScalar(0)), std::max(d.y(), btScalar(0)), std::max(d.z(), btScalar(0)));
            const double signedDistance = out.length() > 0 ? double(out.length()) : double(std::max({d.x(), d.y(), d.z()}));
            depth = std::max(depth, rod.contactRadius() - signedDistance);
        }
    return depth;
}

// A cable hanging from a clamp 2 m up with a 0.2 kg box (10 cm cube) held at its lower end by a
// ball joint: at rest the box hangs where the cable's stretch puts it, (m g L + 1/2 rho A g L^2)
// / (E A) (the tension grows linearly up the cable).
void hangBox(double E, double diameter, double rho) {
    Scene scene;
    const double L = 1.0, mb = 0.2;
    CosseratBody* body = clampedRod(scene, {0, 0, 2}, {0, 0, 2 - L}, cable(L, 20, diameter, E, rho));
    btRigidBody* load = box(scene, mb, btVector3(0, 0, btScalar(2 - L - 0.05)));
    body->attach(body->rod().nodeCount() - 1, load, false);
    scene.run(3.0, kDt);
    ASSERT_EQ(body->error(), "") << E;
    const double A = M_PI * diameter * diameter / 4;
    const double stretch = (mb * kG * L + 0.5 * rho * A * kG * L * L) / (E * A);
    const double z = double(load->getCenterOfMassPosition().z());
    std::printf("  E %g: stretch %.4g mm, analytic %.4g mm\n", E, 1e3 * (2 - L - 0.05 - z), 1e3 * stretch);
    EXPECT_NEAR(z, 2 - L - 0.05 - stretch, 0.02 * stretch + 1e-4) << "E " << E << " stretch " << stretch;
    EXPECT_LT(load->getLinearVelocity().length(), 1e-3) << E;
    const cga::Vec3 end = body->rod().positions().back();
    EXPECT_LT(std::abs(end.z - (z + 0.05)), 1e-4) << E;  // the box's top at the cable's end
}

TEST(CosseratBody, ASoftCableHoldsABoxAtBulletsDefaultSubstep) { hangBox(5e6, 0.012, 1100); }
TEST(CosseratBody, ASteelWireHoldsABoxAtBulletsDefaultSubstep) { hangBox(2e11, 0.002, 7800); }

// A weld (orientation held) makes the box hang on the cable's section: a box attached off its
// centre tilts only as far as the cable bends under it, not freely as on a ball joint.
TEST(CosseratBody, AWeldHoldsTheBoxsOrientation) {
    Scene scene;
    CosseratBody* body = clampedRod(scene, {0, 0, 2}, {0.5, 0, 2}, cable(0.5, 10, 0.02, 1e9, 1000));
    btRigidBody* load = box(scene, 0.1, btVector3(0.55, 0, 2));
    body->attach(body->rod().nodeCount() - 1, load, true);
    scene.run(2.0, kDt);
    ASSERT_EQ(body->error(), "");
    // A cantilever (E I = 1e9 pi d^4 / 64) under its weight w, the box's weight P at its tip and
    // the moment of P at e = 5 cm: the tip turns by (w L^3 / 6 + P L^2 / 2 + P e L) / (E I),
    // about 1.5 degrees.
    const double EI = 1e9 * M_PI * std::pow(0.02, 4) / 64, P = 0.1 * kG, L = 0.5, e = 0.05;
    const double w = 1000 * M_PI * 0.02 * 0.02 / 4 * kG;
    const double expected = (w * L * L * L / 6 + P * L * L / 2 + P * e * L) / EI;
    const double tilt = double(load->getWorldTransform().getRotation().getAngle());
    std::printf("  weld: the box tilts %.4f rad, the cantilever's %.4f\n", tilt, expected);
    EXPECT_NEAR(tilt, expected, 0.1 * expected + 1e-3);
    EXPECT_LT(load->getAngularVelocity().length(), 1e-2);
}

// A rod dropped across two dynamic boxes standing on the ground rests on them: measured from the
// geometry it is not inside either (both ways: the boxes are not pressed into the ground). The
// ground is a box: Bullet's plane keeps one new contact point a step against a box, and a box
// pressed on it from above sinks by centimetres with no rod at all (bullet3 issue 1514).
TEST(CosseratBody, ARodRestsOnDynamicBoxes) {
    Scene scene;
    scene.body(scene.shape<btBoxShape>(btVector3(2, 2, 0.5)), 0, btVector3(0, 0, -0.5));
    std::vector<btRigidBody*> boxes;
    for (double x : {-0.3, 0.3}) boxes.push_back(box(scene, 0.5, btVector3(btScalar(x), 0, 0.05)));
    CosseratBody* body = scene.cosserat(CosseratRod::between({-0.5, 0, 0.13}, {0.5, 0, 0.13}, cable(1.0, 20, 0.02, 1e8, 1000)));
    double worst = -INFINITY;
    scene.run(3.0, kDt, [&] {
        for (btRigidBody* b : boxes) worst = std::max(worst, depthInBox(*body, *b));
    });
    ASSERT_EQ(body->error(), "");
    std::printf("  rod on dynamic boxes: deepest %.3f mm (landing), at rest %.3f mm; boxes at z %.4f, %.4f\n", 1e3 * worst,
                1e3 * std::max(depthInBox(*body, *boxes[0]), depthInBox(*body, *boxes[1])), double(boxes[0]->getCenterOfMassPosition().z()),
                double(boxes[1]->getCenterOfMassPosition().z()));
    EXPECT_LT(worst, 1e-3);  // never more than 1 mm into a box, landing included
    for (btRigidBody* b : boxes) {
        EXPECT_LT(depthInBox(*body, *b), 2e-4);
        EXPECT_NEAR(double(b->getCenterOfMassPosition().z()), 0.05, 2e-3);
    }
    const double zMid = body->rod().positions()[10].z;
    EXPECT_LT(zMid, 0.11);  // it sags between the boxes (it is not held up by anything else)
    EXPECT_GT(zMid, 0.10);
    EXPECT_FALSE(body->contacts().empty());
}

// A light box (50 g) dropped on two steel bars clamped at both ends, 6 cm apart (a box on one
// round bar is balanced on a line: float round-off tips it off), at 1/60 s: the box's compliance
// in the rods' steps keeps the stiff contacts stable; the box comes to rest on the bars.
TEST(CosseratBody, ALightBoxRestsOnSteelBars) {
    Scene scene;
    std::vector<CosseratBody*> bars;
    for (double y : {-0.03, 0.03}) bars.push_back(clampedRod(scene, {-0.5, y, 1}, {0.5, y, 1}, cable(1.0, 20, 0.02, 2e11, 7800), true));
    btRigidBody* light = box(scene, 0.05, btVector3(0.02, 0, 1.2));
    auto depth = [&] { return std::max(depthInBox(*bars[0], *light), depthInBox(*bars[1], *light)); };
    double worst = -INFINITY;
    scene.run(2.0, kDt, [&] { worst = std::max(worst, depth()); });
    for (const CosseratBody* bar : bars) ASSERT_EQ(bar->error(), "");
    const btVector3 at = light->getCenterOfMassPosition();
    std::printf("  50 g box on steel bars: deepest %.3f mm (landing), at rest %.3f mm, the box at (%.4f %.4f %.4f) turned %.4f rad\n",
                1e3 * worst, 1e3 * depth(), double(at.x()), double(at.y()), double(at.z()), double(light->getOrientation().getAngle()));
    EXPECT_LT(worst, 2e-3);  // the landing at 1.7 m/s included
    EXPECT_LT(depth(), 2e-4);
    EXPECT_NEAR(double(light->getCenterOfMassPosition().z()), 1.01 + 0.05, 1e-3);
    EXPECT_LT(light->getLinearVelocity().length(), 1e-2);
}

// Spawned 5 mm into the ground (a third of its radius), a rod is pushed out without a jump and
// rests on it.
TEST(CosseratBody, ARodSpawnedIntoTheGroundComesOutAndRests) {
    Scene scene;
    btRigidBody* ground = scene.body(scene.shape<btBoxShape>(btVector3(2, 2, 0.5)), 0, btVector3(0, 0, -0.5));
    CosseratBody* body = scene.cosserat(CosseratRod::between({-0.5, 0, 0.01}, {0.5, 0, 0.01}, cable(1.0, 10, 0.03, 1e7, 1000)));
    // The world's penetration measure (capsules by GJK/EPA) sees the overlap it was made with.
    const Penetration made = measurePenetration(scene.world);
    EXPECT_NEAR(made.depth, 0.005, 1e-5);
    EXPECT_EQ(made.cosserat, body);
    EXPECT_EQ(made.object, ground);
    double fastest = 0;
    scene.run(2.0, kDt, [&] {
        for (const cga::Twist& V : body->rod().twists()) fastest = std::max(fastest, cga::norm(cga::linear(V)));
    });
    ASSERT_EQ(body->error(), "");
    EXPECT_LT(fastest, 0.5);
    for (const cga::Vec3& x : body->rod().positions()) EXPECT_NEAR(x.z, 0.015, 3e-4);
    EXPECT_LT(depthInBox(*body, *ground), 3e-4);
    EXPECT_NEAR(measurePenetration(scene.world).depth, depthInBox(*body, *ground), 1e-5);
}

// Bullet's rayTest sees the rod's capsules where the rod is now (its AABB refreshed after each
// substep): a soft rod pinned at both ends has sagged from where it was made.
TEST(CosseratBody, RayTestHitsTheRodWhereItIs) {
    Scene scene;
    CosseratRod rod = CosseratRod::between({0, 0, 1}, {1, 0, 1}, cable(1.0, 10, 0.02, 1e6, 1000));
    rod.pin(0);
    rod.pin(rod.nodeCount() - 1);
    CosseratBody* body = scene.cosserat(std::move(rod));
    scene.run(1.0, kDt);
    const cga::Vec3 mid = body->rod().positions()[5];
    ASSERT_LT(mid.z, 0.97);  // it sags
    btCollisionWorld::ClosestRayResultCallback hit(btVector3(btScalar(mid.x), btScalar(mid.y), 3), btVector3(btScalar(mid.x), btScalar(mid.y), -3));
    scene.world.rayTest(hit.m_rayFromWorld, hit.m_rayToWorld, hit);
    ASSERT_TRUE(hit.hasHit());
    EXPECT_EQ(hit.m_collisionObject, body);
    EXPECT_NEAR(double(hit.m_hitPointWorld.z()), mid.z + 0.01, 1e-3);
    btCollisionWorld::ClosestRayResultCallback miss(btVector3(0.5, 0, 1.5), btVector3(0.5, 0, mid.z + 0.02));
    scene.world.rayTest(miss.m_rayFromWorld, miss.m_rayToWorld, miss);
    EXPECT_FALSE(miss.hasHit());  // nothing left where it was made
}

// A rod dropped across another clamped at both ends rests on it (measured capsule against
// capsule, not by the contacts' spheres), and a rod thrown at a free one in zero gravity passes
// its momentum on.
TEST(CosseratBody, RodsRestOnEachOtherAndPassMomentum) {
    {
        Scene scene;
        CosseratBody* a = clampedRod(scene, {-0.5, 0, 0.5}, {0.5, 0, 0.5}, cable(1.0, 20, 0.02, 1e9, 1000), true);
        CosseratBody* b = scene.cosserat(CosseratRod::between({0.02, -0.4, 0.54}, {0.02, 0.4, 0.54}, cable(0.8, 16, 0.02, 1e7, 1000)));
        double worst = 0;
        scene.run(2.0, kDt, [&] { worst = std::max(worst, measurePenetration(scene.world).depth); });
        ASSERT_EQ(a->error(), "");
        ASSERT_EQ(b->error(), "");
        const Penetration now = measurePenetration(scene.world);
        std::printf("  rod on a rod: deepest %.3f mm (landing), at rest %.3f mm\n", 1e3 * worst, 1e3 * now.depth);
        EXPECT_LT(worst, 1e-3);
        EXPECT_LT(now.depth, 2e-4);
        const double z = b->rod().positions()[8].z;
        EXPECT_NEAR(z, a->rod().positions()[10].z + 0.02, 5e-4);  // on top of it, not through
    }
    {
        Scene scene(0.0);
        CosseratBody* a = scene.cosserat(CosseratRod::between({0, -0.3, 0.5}, {0, 0.3, 0.5}, cable(0.6, 12, 0.02, 1e7, 1000)));
        CosseratRod thrown = CosseratRod::between({-0.3, 0, 0.45}, {-0.3, 0, 0.55}, cable(0.1, 4, 0.02, 1e7, 1000));
        for (int i = 0; i < thrown.nodeCount(); ++i) {  // 1 m/s along +x: its body frame's R^T (1, 0, 0)
            const cga::Rotor R = cga::rotorPart(thrown.motors()[size_t(i)]);
            thrown.setNode(i, thrown.motors()[size_t(i)], cga::twist({0, 0, 0}, cga::apply(cga::Rotor{R.s, -R.e12, -R.e13, -R.e23}, {1, 0, 0})));
        }
        CosseratBody* b = scene.cosserat(std::move(thrown));
        const cga::Vec3 p0 = a->rod().linearMomentum() + b->rod().linearMomentum();
        double worst = 0;
        scene.run(0.8, kDt, [&] { worst = std::max(worst, measurePenetration(scene.world).depth); });
        // Until a substep without contact: the last contact's impulse reaches `a` a substep late.
        for (int k = 0; k < 60 && !b->contacts().empty(); ++k) scene.run(kDt, kDt);
        ASSERT_TRUE(b->contacts().empty());
        ASSERT_EQ(a->error(), "");
        ASSERT_EQ(b->error(), "");
        const cga::Vec3 pa = a->rod().linearMomentum(), p1 = pa + b->rod().linearMomentum();
        std::printf("  thrown rod: momentum %.9g -> %.9g N s (%.3g of it passed on), deepest %.3f mm\n", p0.x, p1.x, pa.x / p0.x,
                    1e3 * worst);
        // The contacts' impulses pass whole (the later rod's on it, their opposite on the earlier
        // one); what is lost is the rods' own backward-Euler steps' while they vibrate (a body-
        // frame momentum balance on turning nodes: 1e-4 in free flight after the hit).
        EXPECT_NEAR(p1.x, p0.x, 1e-3 * std::abs(p0.x));
        EXPECT_GT(pa.x, 0.5 * p0.x);  // it was hit
        EXPECT_LT(worst, 2e-3);
    }
}

// Two rods at rest on the ground fall asleep (they are not stepped: they stay where they were)
// and a box dropped across both wakes them: they hold it up as awake ones do (across both: a box
// on one round rod is balanced on a line and tips off).
TEST(CosseratBody, RestingRodsSleepAndABodyWakesThem) {
    Scene scene;
    scene.body(scene.shape<btBoxShape>(btVector3(2, 2, 0.5)), 0, btVector3(0, 0, -0.5));
    std::vector<CosseratBody*> rods;
    for (double y : {-0.03, 0.03})
        rods.push_back(scene.cosserat(CosseratRod::between({-0.5, y, 0.02}, {0.5, y, 0.02}, cable(1.0, 10, 0.03, 1e7, 1000))));
    double slept = -1;
    scene.run(4.0, kDt, [&] {
        if (slept < 0 && rods[0]->isSleeping() && rods[1]->isSleeping()) slept = rods[0]->rod().time();
    });
    for (const CosseratBody* rod : rods) ASSERT_EQ(rod->error(), "");
    std::printf("  asleep at t = %.3f s\n", slept);
    EXPECT_GT(slept, 2.0);  // Bullet's deactivation time still first
    EXPECT_LT(slept, 3.5);
    const double asleepAt = rods[0]->rod().time();
    const std::vector<cga::Vec3> before = rods[0]->rod().positions();
    scene.run(0.5, kDt);
    EXPECT_EQ(rods[0]->rod().time(), asleepAt);  // not stepped
    EXPECT_EQ(rods[0]->rod().positions()[5].z, before[5].z);
    btRigidBody* load = box(scene, 0.5, btVector3(0, 0, 0.2));
    scene.run(2.0, kDt);
    for (const CosseratBody* rod : rods) EXPECT_GT(rod->rod().time(), asleepAt);  // woken by the falling box
    EXPECT_NEAR(double(load->getCenterOfMassPosition().z()), 0.03 + 0.05, 1e-3);  // on the rods, not through them
    for (const CosseratBody* rod : rods) EXPECT_LT(depthInBox(*rod, *load), 3e-4);
}

TEST(CosseratBody, RemovingAnAttachedBodyDetachesIt) {
    Scene scene;
    CosseratBody* body = clampedRod(scene, {0, 0, 2}, {0, 0, 1}, cable(1.0, 10, 0.01, 1e7, 1000));
    btRigidBody* load = box(scene, 0.2, btVector3(0, 0, 0.95));
    EXPECT_THROW(body->attach(11, load), std::invalid_argument);
    EXPECT_THROW(body->attach(10, nullptr), std::invalid_argument);
    body->attach(10, load);
    scene.run(0.5, kDt);
    scene.world.removeRigidBody(load);
    EXPECT_EQ(body->attachments()[0].body, nullptr);
    scene.run(0.5, kDt);
    EXPECT_EQ(body->error(), "");
    EXPECT_THROW(scene.world.addCosserat(body), std::invalid_argument);
}

}  // namespace
}  // namespace cgarods
