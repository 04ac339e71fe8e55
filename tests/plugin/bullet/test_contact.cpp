// Rods resting on Bullet shapes: every collider kind through the one contact path.
#include "bullet_test_util.h"

#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>

namespace cgarods::test {
namespace {

// The largest penetration of a rod's contact spheres over a run, and where the rod ends.
struct RestResult {
    double maxPenetration = 0, minZ = 0, maxSpeed = 0;
    cga::Vec3 centre{0, 0, 0};
    bool failed = false;
    std::string error;
};

// Drops the soft rod (0.6 x 0.04 x 0.04 m, contact radius 4 mm) from 0.15 m above `top` onto a
// static collider and runs 10 s at Bullet's 1/240 s substeps.
RestResult dropOnto(Scene& scene, double top, double seconds = 10.0) {
    RodBody* rod = scene.rod(softRod(), at(0, 0, top + 0.15));
    RestResult r;
    scene.run(seconds, 1.0 / 240, [&] {
        for (const RodContact& c : rod->contacts()) r.maxPenetration = std::max(r.maxPenetration, c.penetration);
    });
    r.minZ = zRange(rod->rod()).first;
    r.centre = meanPosition(rod->rod());
    for (int i = 0; i < rod->rod().nodeCount(); ++i) r.maxSpeed = std::max(r.maxSpeed, cga::norm(rod->rod().velocity(i)));
    r.failed = rod->rod().failed();
    r.error = rod->rod().error();
    return r;
}

// Every collider below holds the rod for 10 s: it ends at rest on top (its centre near the
// middle, no node below the collider's top by more than 2 mm) with its contact spheres never
// sinking more than 3/4 of their radius (3 mm): no surface node ever enters the collider.
// `floor`: the collider's lowest point under the rod (its top where the rod lies flat on it).
void expectRests(const RestResult& r, double top, const char* what, double floor = NAN) {
    if (std::isnan(floor)) floor = top;
    SCOPED_TRACE(what);
    std::printf("%-11s max penetration %.3g mm, lowest node %.4g m (floor %.4g), centre (%.3g %.3g %.4g), max speed %.3g m/s\n",
                what, 1e3 * r.maxPenetration, r.minZ, floor, r.centre.x, r.centre.y, r.centre.z, r.maxSpeed);
    EXPECT_FALSE(r.failed) << r.error;
    EXPECT_LT(r.maxPenetration, 0.003);
    EXPECT_GT(r.minZ, floor - 0.002);         // no tunnelling: nothing sank into the collider
    EXPECT_LT(r.centre.z, top + 0.04);        // it came down and rests on it
    // and did not slide off (a Kuhn-split mesh shears as it lands, and friction turns that into
    // a hop of up to 2 cm: the rod core does the same on its own planes)
    EXPECT_LT(std::hypot(r.centre.x, r.centre.y), 0.03);
    EXPECT_LT(r.maxSpeed, 0.02);
}

TEST(BulletContact, RodRestsOnStaticPlane) {
    Scene scene;
    scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, 0.0), 0.0, "plane");
}

TEST(BulletContact, RodRestsOnBox) {
    Scene scene;
    scene.body(scene.shape<btBoxShape>(btVector3(0.5, 0.5, 0.1)), 0, btVector3(0, 0, 0.1));
    expectRests(dropOnto(scene, 0.2), 0.2, "box");
}

TEST(BulletContact, RodRestsOnSphere) {
    Scene scene;
    scene.body(scene.shape<btSphereShape>(btScalar(0.3)), 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, 0.3), 0.3, "sphere", 0.3 * std::cos(0.3 / 0.3));  // the ends drape
}

// The round shapes lie with their axes along x, under the rod's length (a rod across a round
// top balances on a line, unstably, and slides off as any body would).
const btQuaternion kAxisZToX(btVector3(0, 1, 0), btScalar(M_PI / 2));

TEST(BulletContact, RodRestsOnCapsule) {
    Scene scene;
    scene.body(scene.shape<btCapsuleShapeZ>(btScalar(0.1), btScalar(0.8)), 0, btVector3(0, 0, 0), kAxisZToX);
    expectRests(dropOnto(scene, 0.1), 0.1, "capsule");
}

TEST(BulletContact, RodRestsOnCylinder) {
    Scene scene;
    scene.body(scene.shape<btCylinderShapeZ>(btVector3(0.1, 0.1, 0.4)), 0, btVector3(0, 0, 0), kAxisZToX);
    expectRests(dropOnto(scene, 0.1), 0.1, "cylinder");
}

TEST(BulletContact, RodRestsOnCone) {
    // Tilted by atan(h / r) about y so that its top side line is level, along x.
    Scene scene;
    const double r = 0.15, h = 0.8, tilt = std::atan2(h, r);
    scene.body(scene.shape<btConeShapeZ>(btScalar(r), btScalar(h)), 0, btVector3(0, 0, 0),
               btQuaternion(btVector3(0, 1, 0), btScalar(tilt)));
    const double top = 0.5 * h * std::cos(tilt) + scene.shapes.back()->getMargin();
    // Its sections narrow towards the apex (0.04 m under the rod's end, plus the margin): the
    // rod's 2 cm hop sideways lowers that end by up to y^2 / 2r = 5 mm.
    expectRests(dropOnto(scene, top), top, "cone", top - 0.005);
}

TEST(BulletContact, RodRestsOnConvexHull) {
    Scene scene;
    auto* hull = scene.shape<btConvexHullShape>();
    for (double x : {-0.4, 0.4})
        for (double y : {-0.4, 0.4}) {
            hull->addPoint(btVector3(btScalar(1.2 * x), btScalar(1.2 * y), 0));  // a frustum
            hull->addPoint(btVector3(btScalar(x), btScalar(y), btScalar(0.2)));
        }
    scene.body(hull, 0, btVector3(0, 0, 0));
    // Bullet's convex hulls keep a collision margin (0.04 m by default) around their points.
    const double top = 0.2 + hull->getMargin();
    expectRests(dropOnto(scene, top), top, "hull");
}

TEST(BulletContact, RodRestsOnCompound) {
    Scene scene;
    auto* compound = scene.shape<btCompoundShape>();
    auto* half = scene.shape<btBoxShape>(btVector3(0.25, 0.4, 0.1));
    compound->addChildShape(at(-0.25, 0, 0.1), half);  // two boxes, their seam under the rod's middle
    compound->addChildShape(at(0.25, 0, 0.1), half);
    scene.body(compound, 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, 0.2), 0.2, "compound");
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
    scene.body(shape, 0, btVector3(0, 0, 0));
    expectRests(dropOnto(scene, 0.1), 0.1, "trimesh");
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
    scene.body(shape, 0, btVector3(0, 0, btScalar(0.05)));
    expectRests(dropOnto(scene, 0.0), 0.0, "heightfield");
}

}  // namespace
}  // namespace cgarods::test
