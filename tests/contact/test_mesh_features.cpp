// Triangle meshes and heightfields meet the rod's surface, not only its nodes (issue 13, item 1):
// a mesh's edge or a ridge narrower than the rod's node spacing presses the surface triangles it
// comes under, as a box's edge does. Each scene asserts the deepest true penetration over its run,
// measured from the geometry (cgarods/penetration.h: the mesh's vertices and edges inside the
// rod's closed surface, the rod's nodes inside the mesh).
#include <gtest/gtest.h>

#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "cgarods/bullet/penetration.h"
#include "cgarods_bullet_scene/scene.h"
#include "cgarods/rod/mesh.h"

namespace cgarods {
namespace {

using bullet_scene::Scene;

// A soft coarse rod (0.8 m x 4 cm, 4 quadratic cells: nodes 0.1 m apart) placed with its middle
// 5 cm beside x = 0, so that a feature at x = 0 falls between its nodes, its bottom at z0 + 5 mm.
RodBody* coarseRod(Scene& scene, double z0) {
    RodMeshSettings m;
    m.length = 0.8;
    m.width = m.height = 0.04;
    m.cellsAlong = 4;
    m.cellsAcross = 1;
    m.order = ElementOrder::Quadratic;
    TetMesh mesh = generateRod(m);
    for (cga::Vec3& x : mesh.nodes) x.x -= 0.4;
    Material material;
    material.setYoungsModulus(3e6).setPoissonRatio(0.3).setDensity(1000).setRayleighDamping(2.0, 1e-4);
    auto settings = std::make_shared<RodSettings>(std::move(mesh), material, Integrator::VerletIC, Warping::None);
    return scene.rod(settings, btTransform(btQuaternion::getIdentity(), btVector3(0.05, 0, btScalar(z0 + 0.025))));
}

// The deepest true penetration over `seconds`, and where.
double deepest(Scene& scene, double seconds, const char* name) {
    double worst = 0;
    scene.run(seconds, 1.0 / 240, [&] { worst = std::max(worst, measurePenetration(scene.world).depth); });
    for (RodBody* rod : scene.world.rodSystem().rods()) EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    std::printf("%-40s deepest %.3g mm\n", name, 1e3 * worst);
    return worst;
}

// A closed box of 12 triangles, centred at c with half extents h.
std::unique_ptr<btTriangleMesh> boxMesh(const btVector3& c, const btVector3& h) {
    auto mesh = std::make_unique<btTriangleMesh>();
    auto v = [&](int k) { return c + btVector3(k & 1 ? h.x() : -h.x(), k & 2 ? h.y() : -h.y(), k & 4 ? h.z() : -h.z()); };
    const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
        mesh->addTriangle(v(f[0]), v(f[1]), v(f[2]));
        mesh->addTriangle(v(f[0]), v(f[2]), v(f[3]));
    }
    return mesh;
}

TEST(MeshFeatures, RodOverAThinTriangleMeshFin) {
    // A 1 cm fin, 10 cm tall, standing on the ground, as a static btBvhTriangleMeshShape: the rod
    // drapes over it, its ends on the ground, the fin's top edge between the rod's nodes.
    Scene scene;
    scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    auto mesh = boxMesh(btVector3(0, 0, 0.05), btVector3(0.005, 0.2, 0.05));
    auto* shape = scene.shape<btBvhTriangleMeshShape>(mesh.get(), true);
    scene.meshes.push_back(std::move(mesh));
    scene.body(shape, 0, btVector3(0, 0, 0));
    RodBody* rod = coarseRod(scene, 0.1);
    EXPECT_LE(deepest(scene, 1.5, "rod over a 1 cm triangle-mesh fin"), 0.002);
    // Held up by the fin's edge, not fallen through it: the rod's middle stays above the fin.
    double over = INFINITY;
    for (const cga::Vec3& x : rod->rod().positions())
        if (std::abs(x.x) < 0.05) over = std::min(over, x.z);
    EXPECT_GT(over, 0.1 - 0.002);
}

TEST(MeshFeatures, RodAcrossAHeightfieldRidge) {
    // A heightfield of 2 cm cells (1.2 m square, wider than the rod is long), flat but for one row
    // of points 5 cm high along y at x = 0: a ridge 4 cm wide at its foot under a rod whose nodes
    // are 10 cm apart.
    Scene scene;
    const int n = 61;
    std::vector<btScalar> heights(static_cast<size_t>(n * n), btScalar(0));
    for (int j = 0; j < n; ++j) heights[static_cast<size_t>(j * n + n / 2)] = btScalar(0.05);
    scene.heights.push_back(std::move(heights));
    auto* shape = scene.shape<btHeightfieldTerrainShape>(n, n, scene.heights.back().data(), btScalar(1), btScalar(0),
                                                        btScalar(0.05), 2, sizeof(btScalar) == sizeof(float) ? PHY_FLOAT : PHY_DOUBLE,
                                                        false);
    shape->setLocalScaling(btVector3(0.02, 0.02, 1));
    // Bullet centres a heightfield on its AABB: heights 0..0.05 put the origin at z = 0.025.
    scene.body(shape, 0, btVector3(0, 0, btScalar(0.025)));
    coarseRod(scene, 0.05);
    EXPECT_LE(deepest(scene, 1.5, "rod across a heightfield ridge"), 0.002);
}

}  // namespace
}  // namespace cgarods
