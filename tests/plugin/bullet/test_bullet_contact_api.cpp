// Rod contacts where Bullet code looks for contacts (issue 13, item 7): contactTest and
// contactPairTest report them, gContactAddedCallback fires for them (and may change their
// friction, as it does for rigid contacts), and asking never changes the simulation.
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "bullet_test_util.h"

namespace cgarods::test {
namespace {

// Every point a contact query reports, with which object was A.
struct Collector : btCollisionWorld::ContactResultCallback {
    struct Point {
        const btCollisionObject *a, *b;
        btVector3 onA, onB, normalOnB;
        btScalar distance;
    };
    std::vector<Point> points;
    btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper* a, int, int,
                             const btCollisionObjectWrapper* b, int, int) override {
        points.push_back({a->getCollisionObject(), b->getCollisionObject(), cp.getPositionWorldOnA(),
                          cp.getPositionWorldOnB(), cp.m_normalWorldOnB, cp.getDistance()});
        return 0;
    }
};

// A 0.6 m rod resting on a static 1 m box whose top is at z = 0, after `seconds`.
struct RestingRod {
    Scene scene;
    btRigidBody* box;
    btRigidBody* far;
    RodBody* rod;
    explicit RestingRod(double seconds = 0.5) {
        box = scene.body(scene.shape<btBoxShape>(btVector3(0.5, 0.5, 0.5)), 0, btVector3(0, 0, -0.5));
        far = scene.body(scene.shape<btBoxShape>(btVector3(0.1, 0.1, 0.1)), 0, btVector3(3, 0, 0.5));
        rod = scene.rod(softRod(), at(0, 0, 0.021));
        scene.run(seconds, 1.0 / 240);
    }
};

std::uint64_t hashNodes(const Rod& rod) {
    std::uint64_t h = 1469598103934665603ull;
    for (const cga::Vec3& x : rod.positions())
        for (double v : {x.x, x.y, x.z}) {
            unsigned char b[sizeof v];
            std::memcpy(b, &v, sizeof v);
            for (unsigned char c : b) h = (h ^ c) * 1099511628211ull;
        }
    return h;
}

// Every point of a query of the resting rod and the box: A and B as asked, B's normal at A, B's
// point on its surface, A's a distance along the normal, touching by less than the rod's skin and
// its compression, under the rod.
void expectRestingContacts(const Collector& found, const btCollisionObject* a, const btCollisionObject* b, bool rodIsA) {
    ASSERT_FALSE(found.points.empty());
    const double up = rodIsA ? 1.0 : -1.0;  // from the box up at the rod, or from the rod down into it
    for (const Collector::Point& p : found.points) {
        EXPECT_EQ(p.a, a);
        EXPECT_EQ(p.b, b);
        EXPECT_NEAR(double(p.normalOnB.z()), up, 1e-3);
        EXPECT_NEAR(double((rodIsA ? p.onB : p.onA).z()), 0.0, 1e-4);  // the box's point on its top
        EXPECT_LE(double(p.distance), 0.0);
        EXPECT_GT(double(p.distance), -2e-3);
        EXPECT_NEAR(double((p.onA - p.onB).dot(p.normalOnB)), double(p.distance), 1e-6);
        EXPECT_LE(std::abs(double(p.onB.x())), 0.3 + 1e-3);
    }
}

TEST(BulletContactApi, ContactTestOfTheRodReportsItsContactsWithTheBox) {
    RestingRod s;
    Collector found;
    s.scene.world.contactTest(s.rod, found);
    expectRestingContacts(found, s.rod, s.box, true);
}

TEST(BulletContactApi, ContactTestOfTheBoxReportsTheRodWithTheBoxAsA) {
    RestingRod s;
    Collector found;
    s.scene.world.contactTest(s.box, found);
    expectRestingContacts(found, s.box, s.rod, false);
}

TEST(BulletContactApi, ContactPairTestReportsThePairOnlyWhenItTouches) {
    RestingRod s;
    Collector touching, apart;
    s.scene.world.contactPairTest(s.rod, s.box, touching);
    s.scene.world.contactPairTest(s.rod, s.far, apart);
    EXPECT_FALSE(touching.points.empty());
    EXPECT_TRUE(apart.points.empty());
}

TEST(BulletContactApi, AskingDoesNotChangeTheSimulation) {
    // Two identical runs, one of them asking contactTest and contactPairTest after every substep:
    // the queries leave nothing behind for the next substep (bit-identical nodes).
    RestingRod quiet(0.25), asked(0.25);
    quiet.scene.run(0.25, 1.0 / 240);
    asked.scene.run(0.25, 1.0 / 240, [&] {
        Collector c;
        asked.scene.world.contactTest(asked.rod, c);
        asked.scene.world.contactTest(asked.box, c);
        asked.scene.world.contactPairTest(asked.box, asked.rod, c);
        asked.scene.world.performDiscreteCollisionDetection();  // an app's own extra detection
    });
    EXPECT_EQ(hashNodes(asked.rod->rod()), hashNodes(quiet.rod->rod()));
}

// gContactAddedCallback, as Bullet apps use it for custom materials: it sees each rod contact
// with an object flagged CF_CUSTOM_MATERIAL_CALLBACK and may set the contact's friction.
int gAdded = 0;
bool gRodWasA = false;
btScalar gFriction = -1;
bool countAndSetFriction(btManifoldPoint& cp, const btCollisionObjectWrapper* a, int, int, const btCollisionObjectWrapper*,
                         int, int) {
    ++gAdded;
    gRodWasA = RodBody::upcast(a->getCollisionObject()) != nullptr;
    if (gFriction >= 0) cp.m_combinedFriction = gFriction;
    return true;
}

struct CallbackGuard {
    ContactAddedCallback saved = gContactAddedCallback;
    CallbackGuard() {
        gContactAddedCallback = countAndSetFriction;
        gAdded = 0;
        gFriction = -1;
    }
    ~CallbackGuard() { gContactAddedCallback = saved; }
};

TEST(BulletContactApi, ContactAddedCallbackFiresForFlaggedObjectsOnly) {
    CallbackGuard guard;
    {
        RestingRod plain(0.1);
        EXPECT_EQ(gAdded, 0);  // neither object asks for it
    }
    Scene scene;
    btRigidBody* box = scene.body(scene.shape<btBoxShape>(btVector3(0.5, 0.5, 0.5)), 0, btVector3(0, 0, -0.5));
    box->setCollisionFlags(box->getCollisionFlags() | btCollisionObject::CF_CUSTOM_MATERIAL_CALLBACK);
    scene.rod(softRod(), at(0, 0, 0.021));
    scene.run(0.1, 1.0 / 240);
    EXPECT_GT(gAdded, 24);  // at least one a substep
    EXPECT_TRUE(gRodWasA);
}

TEST(BulletContactApi, ContactAddedCallbackSetsTheRodContactsFriction) {
    // A rod on a plane under gravity tilted by 20 degrees (tan 20 = 0.36), both objects of
    // friction 0: it would slide; the callback's friction wins, holding it at 1 and letting it
    // slide at 0 as a frictionless block (g sin 20 t^2 / 2 = 0.42 m in 0.5 s).
    auto slide = [](btScalar friction) {
        CallbackGuard guard;
        gFriction = friction;
        Scene scene;
        const double tilt = 20.0 * M_PI / 180.0;
        scene.world.setGravity(btVector3(btScalar(9.81 * std::sin(tilt)), 0, btScalar(-9.81 * std::cos(tilt))));
        btRigidBody* ground = scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
        ground->setFriction(0);
        ground->setCollisionFlags(ground->getCollisionFlags() | btCollisionObject::CF_CUSTOM_MATERIAL_CALLBACK);
        RodBody* rod = scene.rod(softRod(0.3, 0.04, 3, Integrator::VerletIC, Warping::None, 1e6, 1e-4, 0.0), at(0, 0, 0.0205));
        rod->setFriction(0);
        const double x0 = meanPosition(rod->rod()).x;
        scene.run(0.5, 1.0 / 240);
        EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
        return meanPosition(rod->rod()).x - x0;
    };
    const double sticks = slide(btScalar(1.0)), slides = slide(btScalar(0.0));
    const double free = 0.5 * 9.81 * std::sin(20.0 * M_PI / 180.0) * 0.25;
    EXPECT_LT(std::abs(sticks), 0.001);
    EXPECT_NEAR(slides, free, 0.01 * free);
}

}  // namespace
}  // namespace cgarods::test
