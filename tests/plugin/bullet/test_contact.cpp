// Rods resting on Bullet shapes: every collider kind through the one contact path.
#include "bullet_test_util.h"

#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>

#include "cgarods/bullet/penetration.h"

namespace cgarods::test {
namespace {

// How a drop ended: the deepest contact-sphere penetration over the run, the least distance of
// any node's centre from the collider at the end (by Bullet's own contactPairTest), the rod's
// centre and its fastest node.
struct RestResult {
    double maxPenetration = 0, minClearance = INFINITY, maxSpeed = 0, centreSpeed = 0;
    double truePenetration = 0;  // deepest over the run, from the geometry (cgarods/bullet/penetration.h)
    double gap = INFINITY;       // the rod's surface from the collider at the end
    cga::Vec3 centre{0, 0, 0};
    bool touching = false, failed = false;
    std::string error;
};

struct ClearanceCallback : btCollisionWorld::ContactResultCallback {
    double distance = INFINITY;
    btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper*, int, int, const btCollisionObjectWrapper*,
                             int, int) override {
        distance = std::min(distance, double(cp.getDistance()));
        return 0;
    }
};

// Drops the soft rod (0.6 x 0.04 x 0.04 m, contact radius 4 mm) from 0.15 m above `top` onto a
// static collider and runs 10 s at Bullet's 1/240 s substeps.
RestResult dropOnto(Scene& scene, btCollisionObject* collider, double top, double seconds = 10.0, double y = 0) {
    RodBody* rod = scene.rod(softRod(), at(0, y, top + 0.15));  // (the mesh spans y in [0, 0.04])
    rod->setFriction(1);  // with the collider's default 0.5: Bullet's combined friction 0.5
    RestResult r;
    scene.run(seconds, 1.0 / 240, [&] {
        for (const RodContact& c : rod->contacts()) r.maxPenetration = std::max(r.maxPenetration, c.penetration);
        r.truePenetration = std::max(r.truePenetration, measurePenetration(scene.world, *rod).depth);
    });
    r.gap = surfaceGap(*rod, *collider);
    const Rod& state = rod->rod();
    r.centre = meanPosition(state);
    cga::Vec3 momentum{0, 0, 0};
    for (int i = 0; i < state.nodeCount(); ++i) {
        r.maxSpeed = std::max(r.maxSpeed, cga::norm(state.velocity(i)));
        momentum = momentum + state.settings().masses()[static_cast<size_t>(i)] * state.velocity(i);
    }
    r.centreSpeed = cga::norm(momentum) / state.settings().totalMass();
    for (const RodContact& c : rod->contacts()) r.touching = r.touching || c.object == collider;
    r.failed = state.failed();
    r.error = state.error();
    // Every node's centre against the collider: a tiny sphere probe (the clearance of the node).
    btSphereShape point{btScalar(1e-4)};
    btCollisionObject probe;
    probe.setCollisionShape(&point);
    for (int i = 0; i < state.nodeCount(); ++i) {
        probe.getWorldTransform().setOrigin(toBtVector(state.position(i)));
        ClearanceCallback cb;
        cb.m_closestDistanceThreshold = btScalar(0.01);
        scene.world.contactPairTest(&probe, collider, cb);
        r.minClearance = std::min(r.minClearance, cb.distance + 1e-4);
    }
    return r;
}

// Every collider below holds the rod for 10 s: it ends at rest (its centre slower than 5 mm/s,
// no node faster than 5 cm/s) touching it, with no node's centre inside it (the clearance
// reported by Bullet's own contactPairTest), its surface never more than 2 mm into the collider
// over the whole run (measured from the geometry) and resting on it: a gap of at most 0.8 mm
// (2% of the 4 cm section; issue 9's rest gap), contacts (their skin included) at most 3 mm deep.
void expectRests(const RestResult& r, double top, const char* what) {
    SCOPED_TRACE(what);
    std::printf("%-11s max penetration %.3g mm (true %.3g mm), rest gap %.3g mm, least node clearance %.3g mm, centre (%.3g "
                "%.3g %.4g) at %.2g m/s, max node speed %.3g m/s\n",
                what, 1e3 * r.maxPenetration, 1e3 * r.truePenetration, 1e3 * r.gap, 1e3 * r.minClearance, r.centre.x,
                r.centre.y, r.centre.z, r.centreSpeed, r.maxSpeed);
    EXPECT_FALSE(r.failed) << r.error;
    EXPECT_LT(r.maxPenetration, 0.003);
    EXPECT_LT(r.truePenetration, 0.002);
    EXPECT_LT(std::abs(r.gap), 0.0008);
    EXPECT_GT(r.minClearance, 0.0);   // no tunnelling: every node outside the collider
    EXPECT_TRUE(r.touching);          // resting on it
    EXPECT_LT(r.centre.z, top + 0.04);
    EXPECT_LT(r.centreSpeed, 0.005);
    EXPECT_LT(r.maxSpeed, 0.05);
}

TEST(BulletContact, RodRestsOnStaticPlane) {
    Scene scene;
    auto* c = scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, c, 0.0), 0.0, "plane");
}

TEST(BulletContact, RodRestsOnBox) {
    Scene scene;
    auto* c = scene.body(scene.shape<btBoxShape>(btVector3(0.5, 0.5, 0.1)), 0, btVector3(0, 0, 0.1));
    expectRests(dropOnto(scene, c, 0.2), 0.2, "box");
}

TEST(BulletContact, RodRestsOnSphere) {
    Scene scene;
    auto* c = scene.body(scene.shape<btSphereShape>(btScalar(0.3)), 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, c, 0.3), 0.3, "sphere");
}

// The round shapes lie in pairs with their axes along x, 2 cm apart, the rod in the groove
// between them: a rod across a round top balances on a line, unstably, and one along a single
// crest rocks on its 4 cm wide face and rolls off once the rocking passes the face's edge (it
// did with warped elements; it rested only on the 4 mm node spheres of the old contact model).
const btQuaternion kAxisZToX(btVector3(0, 1, 0), btScalar(M_PI / 2));

// The groove's floor: where a 4 cm rod touches both (its bottom corners on the two crests).
double grooveTop(double radius, double gap) {
    const double centre = radius + 0.5 * gap;  // each axis from the groove's middle
    return std::sqrt(radius * radius - (centre - 0.02) * (centre - 0.02));
}

TEST(BulletContact, RodRestsOnCapsule) {
    Scene scene;
    auto* shape = scene.shape<btCapsuleShapeZ>(btScalar(0.2), btScalar(0.8));
    auto* c = scene.body(shape, 0, btVector3(0, -0.21, 0), kAxisZToX);
    scene.body(shape, 0, btVector3(0, 0.21, 0), kAxisZToX);
    const double top = grooveTop(0.2, 0.02);
    expectRests(dropOnto(scene, c, top, 10.0, -0.02), top, "capsule");
}

TEST(BulletContact, RodRestsOnCylinder) {
    Scene scene;
    auto* shape = scene.shape<btCylinderShapeZ>(btVector3(0.2, 0.2, 0.4));
    auto* c = scene.body(shape, 0, btVector3(0, -0.21, 0), kAxisZToX);
    scene.body(shape, 0, btVector3(0, 0.21, 0), kAxisZToX);
    const double top = grooveTop(0.2, 0.02);
    expectRests(dropOnto(scene, c, top, 10.0, -0.02), top, "cylinder");
}

TEST(BulletContact, RodRestsOnCone) {
    // Apex down: the rod lands on its base disk and rim.
    Scene scene;
    auto* c = scene.body(scene.shape<btConeShapeZ>(btScalar(0.4), btScalar(0.3)), 0, btVector3(0, 0, 0),
                         btQuaternion(btVector3(1, 0, 0), btScalar(M_PI)));
    const double top = 0.15 + scene.shapes.back()->getMargin();
    expectRests(dropOnto(scene, c, top), top, "cone");
}

TEST(BulletContact, RodRestsOnConvexHull) {
    Scene scene;
    auto* hull = scene.shape<btConvexHullShape>();
    for (double x : {-0.4, 0.4})
        for (double y : {-0.4, 0.4}) {
            hull->addPoint(btVector3(btScalar(1.2 * x), btScalar(1.2 * y), 0));  // a frustum
            hull->addPoint(btVector3(btScalar(x), btScalar(y), btScalar(0.2)));
        }
    auto* c = scene.body(hull, 0, btVector3(0, 0, 0));
    // Bullet's convex hulls keep a collision margin (0.04 m by default) around their points.
    const double top = 0.2 + hull->getMargin();
    expectRests(dropOnto(scene, c, top), top, "hull");
}

TEST(BulletContact, RodRestsOnCompound) {
    Scene scene;
    auto* compound = scene.shape<btCompoundShape>();
    auto* half = scene.shape<btBoxShape>(btVector3(0.25, 0.4, 0.1));
    compound->addChildShape(at(-0.25, 0, 0.1), half);  // two boxes, their seam under the rod's middle
    compound->addChildShape(at(0.25, 0, 0.1), half);
    auto* c = scene.body(compound, 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, c, 0.2), 0.2, "compound");
}

TEST(BulletContact, RodRestsOnTriangleMesh) {
    Scene scene;
    auto mesh = std::make_unique<btTriangleMesh>();
    const int n = 8;  // a gently curved sheet of 2 n^2 triangles, z = 0.1 - 0.1 y^2
    auto p = [&](int i, int j) {
        const double x = -0.6 + 1.2 * i / n, y = -0.6 + 1.2 * j / n;
        return btVector3(btScalar(x), btScalar(y), btScalar(0.1 - 0.1 * y * y));
    };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            mesh->addTriangle(p(i, j), p(i + 1, j), p(i + 1, j + 1));
            mesh->addTriangle(p(i, j), p(i + 1, j + 1), p(i, j + 1));
        }
    auto* shape = scene.shape<btBvhTriangleMeshShape>(mesh.get(), true);
    scene.meshes.push_back(std::move(mesh));
    auto* c = scene.body(shape, 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, c, 0.1), 0.1, "trimesh");
}

TEST(BulletContact, RodRestsOnHeightfield) {
    Scene scene;
    const int n = 17;  // 1.6 m square, 0.1 m cells, a trough along x under the rod
    std::vector<btScalar> heights(static_cast<size_t>(n * n));
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double y = -0.8 + 0.1 * j;
            heights[static_cast<size_t>(j * n + i)] = btScalar(0.1 * (1 - std::exp(-y * y / 0.1)));
        }
    scene.heights.push_back(std::move(heights));
    auto* shape = scene.shape<btHeightfieldTerrainShape>(n, n, scene.heights.back().data(), btScalar(1), btScalar(0),
                                                        btScalar(0.1), 2, PHY_FLOAT, false);
    shape->setLocalScaling(btVector3(0.1, 0.1, 1));
    // Bullet centres a heightfield on its AABB: heights 0..0.1 put the origin at z = 0.05.
    auto* c = scene.body(shape, 0, btVector3(0, 0, btScalar(0.05)));
    expectRests(dropOnto(scene, c, 0.0), 0.0, "heightfield");
}

}  // namespace
}  // namespace cgarods::test
