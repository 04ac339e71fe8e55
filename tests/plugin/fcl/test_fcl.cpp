// Rods against FCL geometry (label fcl): every geometry type, the same scenes against Bullet's
// equivalent shapes, a kinematic FCL box, OBJ meshes.
#include <gtest/gtest.h>

#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <filesystem>
#include <fstream>

#include "../bullet/bullet_test_util.h"
#include "cgarods/bullet/penetration.h"
#include "cgarods/fcl/environment.h"

namespace cgarods::test {
namespace {

namespace fs = std::filesystem;

fcl::Transform3d pose(double x, double y, double z, const Eigen::AngleAxisd& turn = Eigen::AngleAxisd(0, Eigen::Vector3d::UnitZ())) {
    fcl::Transform3d T = fcl::Transform3d::Identity();
    T.linear() = turn.toRotationMatrix();
    T.translation() = Eigen::Vector3d(x, y, z);
    return T;
}

std::shared_ptr<fcl::CollisionObjectd> object(std::shared_ptr<fcl::CollisionGeometryd> g, const fcl::Transform3d& T) {
    return std::make_shared<fcl::CollisionObjectd>(std::move(g), T);
}

// The curved sheet z = 0.1 - 0.1 y^2 over [-0.6, 0.6]^2 in 2 n^2 triangles.
TriangleMesh sheet(int n = 8) {
    TriangleMesh m;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
            const double x = -0.6 + 1.2 * i / n, y = -0.6 + 1.2 * j / n;
            m.vertices.push_back({x, y, 0.1 - 0.1 * y * y});
        }
    auto id = [&](int i, int j) { return i * (n + 1) + j; };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return m;
}

// The same rod as the Bullet contact tests, dropped from `top` + 0.15 m; the run's deepest
// contact-sphere penetration, and each node's clearance from the FCL object at the end.
struct Drop {
    double maxPenetration = 0, minClearance = INFINITY, maxSpeed = 0;
    bool touching = false;
    std::string error;
};

Drop dropOnFcl(const std::shared_ptr<fcl::CollisionObjectd>& obstacle, double top, double seconds = 3.0) {
    Scene scene;
    FclEnvironment env(scene.world.rodSystem());
    const int index = env.add(obstacle);
    RodBody* rod = scene.rod(softRod(), at(0, 0, top + 0.15));
    rod->setFriction(1);
    Drop d;
    scene.run(seconds, 1.0 / 240, [&] {
        for (const RodContact& c : rod->contacts()) d.maxPenetration = std::max(d.maxPenetration, c.penetration);
    });
    for (const RodContact& c : rod->contacts()) d.touching = d.touching || c.obstacle == env.key(index);
    fcl::CollisionObjectd probe(std::make_shared<fcl::Sphered>(1e-4));
    for (int i = 0; i < rod->rod().nodeCount(); ++i) {
        const cga::Vec3& x = rod->rod().position(i);
        probe.setTranslation(Eigen::Vector3d(x.x, x.y, x.z));
        probe.computeAABB();
        // (signed for shapes; a mesh has no inside, and FCL's signed distance asserts on it)
        fcl::DistanceRequestd request(false, obstacle->getObjectType() == fcl::OT_GEOM);
        fcl::DistanceResultd result;
        fcl::distance(&probe, obstacle.get(), request, result);
        d.minClearance = std::min(d.minClearance, result.min_distance + 1e-4);
        d.maxSpeed = std::max(d.maxSpeed, cga::norm(rod->rod().velocity(i)));
    }
    d.error = rod->rod().error();
    return d;
}

void expectStops(const Drop& d, const char* what) {
    SCOPED_TRACE(what);
    std::printf("fcl %-9s max penetration %.3g mm, least node clearance %.3g mm, max node speed %.3g m/s\n", what,
                1e3 * d.maxPenetration, 1e3 * d.minClearance, d.maxSpeed);
    EXPECT_TRUE(d.error.empty()) << d.error;
    EXPECT_TRUE(d.touching);
    EXPECT_LT(d.maxPenetration, 0.003);  // 3/4 of the contact radius, as for Bullet's shapes
    EXPECT_GT(d.minClearance, 0.0);      // no node inside
    EXPECT_LT(d.maxSpeed, 0.05);
}

const Eigen::AngleAxisd kAlongX(M_PI / 2, Eigen::Vector3d::UnitY());

TEST(Fcl, EveryGeometryStopsAFallingRod) {
    expectStops(dropOnFcl(object(std::make_shared<fcl::Boxd>(1.0, 1.0, 0.2), pose(0, 0, 0.1)), 0.2), "box");
    expectStops(dropOnFcl(object(std::make_shared<fcl::Sphered>(0.3), pose(0, 0, 0)), 0.3), "sphere");
    expectStops(dropOnFcl(object(std::make_shared<fcl::Cylinderd>(0.2, 0.8), pose(0, 0, 0, kAlongX)), 0.2), "cylinder");
    expectStops(dropOnFcl(object(std::make_shared<fcl::Capsuled>(0.2, 0.8), pose(0, 0, 0, kAlongX)), 0.2), "capsule");
    expectStops(dropOnFcl(object(std::make_shared<fcl::Coned>(0.4, 0.3), pose(0, 0, 0, Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))), 0.15),
                "cone");
    {  // a convex frustum, 0.96 m square at the bottom, 0.8 m at the top (z = 0.2)
        auto vertices = std::make_shared<std::vector<Eigen::Vector3d>>();
        for (double z : {0.0, 0.2})
            for (int k = 0; k < 4; ++k) {
                const double h = z > 0 ? 0.4 : 0.48;
                vertices->emplace_back((k == 0 || k == 3) ? -h : h, k < 2 ? -h : h, z);
            }
        // Faces as FCL wants them: a count, then the vertex indices, counter-clockwise from outside.
        auto faces = std::make_shared<std::vector<int>>(std::vector<int>{
            4, 0, 3, 2, 1,  4, 4, 5, 6, 7,  4, 0, 1, 5, 4,  4, 1, 2, 6, 5,  4, 2, 3, 7, 6,  4, 3, 0, 4, 7});
        expectStops(dropOnFcl(object(std::make_shared<fcl::Convexd>(vertices, 6, faces), pose(0, 0, 0)), 0.2), "convex");
    }
    expectStops(dropOnFcl(object(fclMesh(sheet()), pose(0, 0, 0)), 0.1), "mesh");
}

// The same drop with the obstacle as an FCL object and as the equivalent static Bullet shape:
// the node positions agree within 1% of the rod's thickness (0.4 mm) when it has come to rest.
// The rod is laid down from 1 cm, so that it lands softly: from higher it hops sideways as it
// lands (its Kuhn-split mesh shears), which is sensitive to the last bit of contact geometry.
// 6 s: with the rod's surface contact (triangles, held contact force) the rod draped over the
// sphere still rocks at 4 s on either back-end (fastest node 7.1 mm/s with FCL, 8.0 with Bullet);
// both are asleep by 5.5 s.
std::vector<cga::Vec3> dropOnBoth(bool useFcl, const std::function<std::shared_ptr<fcl::CollisionObjectd>()>& fclObject,
                                  const std::function<btRigidBody*(Scene&)>& bulletBody, double top) {
    Scene scene;
    FclEnvironment env(scene.world.rodSystem());
    if (useFcl)
        env.add(fclObject());
    else
        bulletBody(scene);
    RodBody* rod = scene.rod(softRod(), at(0, 0, top + 0.02 + 0.004 + 0.01));
    rod->setFriction(1);  // combined 0.5 with either's default 0.5
    scene.run(6.0, 1.0 / 240);
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    EXPECT_FALSE(rod->contacts().empty());
    double fastest = 0;
    for (int i = 0; i < rod->rod().nodeCount(); ++i) fastest = std::max(fastest, cga::norm(rod->rod().velocity(i)));
    EXPECT_LT(fastest, 5e-3) << (useFcl ? "fcl" : "bullet") << ": not at rest";
    return rod->rod().positions();
}

double largestDifference(const std::vector<cga::Vec3>& a, const std::vector<cga::Vec3>& b) {
    double d = 0;
    for (size_t i = 0; i < a.size(); ++i) d = std::max(d, cga::norm(a[i] - b[i]));
    return d;
}

TEST(Fcl, SameScenesAsBulletShapesAgree) {
    struct Case {
        const char* name;
        std::function<std::shared_ptr<fcl::CollisionObjectd>()> fcl;
        std::function<btRigidBody*(Scene&)> bullet;
        double top;
    };
    std::vector<btTriangleMesh*> meshes;
    const TriangleMesh ridge = sheet();
    const Case cases[] = {
        {"box", [] { return object(std::make_shared<fcl::Boxd>(1.0, 1.0, 0.2), pose(0, 0, 0.1)); },
         [](Scene& s) { return s.body(s.shape<btBoxShape>(btVector3(0.5, 0.5, 0.1)), 0, btVector3(0, 0, 0.1)); }, 0.2},
        // (large, so that the rod drapes over it and comes to rest: on a small sphere it rocks)
        {"sphere", [] { return object(std::make_shared<fcl::Sphered>(1.0), pose(0, 0, 0)); },
         [](Scene& s) { return s.body(s.shape<btSphereShape>(btScalar(1.0)), 0, btVector3(0, 0, 0)); }, 1.0},
        {"mesh", [&] { return object(fclMesh(ridge), pose(0, 0, 0)); },
         [&](Scene& s) {
             auto m = std::make_unique<btTriangleMesh>();
             for (const auto& t : ridge.triangles)
                 m->addTriangle(toBtVector(ridge.vertices[static_cast<size_t>(t[0])]), toBtVector(ridge.vertices[static_cast<size_t>(t[1])]),
                                toBtVector(ridge.vertices[static_cast<size_t>(t[2])]));
             auto* shape = s.shape<btBvhTriangleMeshShape>(m.get(), true);
             s.meshes.push_back(std::move(m));
             return s.body(shape, 0, btVector3(0, 0, 0));
         },
         0.1},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        const auto withFcl = dropOnBoth(true, c.fcl, c.bullet, c.top);
        const auto withBullet = dropOnBoth(false, c.fcl, c.bullet, c.top);
        const double d = largestDifference(withFcl, withBullet);
        std::printf("fcl against bullet, %-6s: largest node difference %.3g mm (1%% of the thickness: 0.4 mm)\n", c.name, 1e3 * d);
        EXPECT_LT(d, 0.01 * 0.04);
    }
}

// Two fins under the rod (1 cm thick, their tops at z = 0.1), each midway between two of the
// rod's cross-sections of nodes (5 cm apart): no node's sphere reaches them, only the rod's
// surface triangles do, against FCL's boxes and Bullet's boxes (the same boxes as FCL meshes, 12
// triangles each, are not tested: meshes are the nodes' only). With the node spheres alone the rod fell between them. It rests on them at
// Bullet's height (its mean within a quarter of the skin, 0.1 mm). Not compared: where it ends
// along and across them, nor its rest: carried by triangle contacts alone the rod still rocks on
// the fins after 4 s (3 to 6 cm/s at its fastest node) and creeps sideways, on Bullet's boxes as
// on FCL's.
enum class Fins { FclBoxes, FclMeshes, BulletBoxes };

struct FinRest {
    cga::Vec3 mean{0, 0, 0};
    int nodeContacts = 0, triangleContacts = 0;
};

// A box's surface as a mesh: 12 counter-clockwise triangles.
TriangleMesh boxMesh(const cga::Vec3& lo, const cga::Vec3& hi) {
    TriangleMesh m;
    for (int k = 0; k < 8; ++k) m.vertices.push_back({k & 1 ? hi.x : lo.x, k & 2 ? hi.y : lo.y, k & 4 ? hi.z : lo.z});
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
}

FinRest restOnFins(Fins fins) {
    Scene scene;
    FclEnvironment env(scene.world.rodSystem());
    for (double x : {-0.175, 0.175}) {
        if (fins == Fins::FclBoxes)
            env.add(object(std::make_shared<fcl::Boxd>(0.01, 0.2, 0.1), pose(x, 0, 0.05)));
        else if (fins == Fins::FclMeshes)
            env.add(object(fclMesh(boxMesh({x - 0.005, -0.1, 0}, {x + 0.005, 0.1, 0.1})), pose(0, 0, 0)));
        else
            scene.body(scene.shape<btBoxShape>(btVector3(0.005, 0.1, 0.05)), 0, btVector3(btScalar(x), 0, 0.05));
    }
    RodBody* rod = scene.rod(softRod(), at(0, 0, 0.1 + 0.02 + 0.004 + 0.01));
    rod->setFriction(1);
    scene.run(4.0, 1.0 / 240);
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    FinRest f;
    f.mean = meanPosition(rod->rod());
    for (const RodContact& c : rod->contacts()) ++(c.triangle >= 0 ? f.triangleContacts : f.nodeContacts);
    const char* name = fins == Fins::FclBoxes ? "fcl boxes" : fins == Fins::FclMeshes ? "fcl meshes" : "bullet boxes";
    std::printf("fins, %-12s: rod's mean (%.5f %.5f %.5f), contacts: %d of nodes, %d of triangles\n", name, f.mean.x,
                f.mean.y, f.mean.z, f.nodeContacts, f.triangleContacts);
    return f;
}

TEST(Fcl, FinsBetweenNodesHoldTheRodAsBulletsDo) {
    const FinRest bullet = restOnFins(Fins::BulletBoxes);
    // FCL boxes only: an FCL mesh's fins press the rod's triangles by their vertices and edges
    // (Fcl.ThinMeshFinBetweenNodesHoldsTheRod), not by triangle-triangle hits, and are not
    // compared here.
    for (Fins fins : {Fins::FclBoxes}) {
        SCOPED_TRACE("boxes");
        const FinRest f = restOnFins(fins);
        std::printf("fcl against bullet, fins  : mean height difference %.3g mm (a quarter of the skin: 0.1 mm)\n",
                    1e3 * (f.mean.z - bullet.mean.z));
        EXPECT_GT(f.mean.z, 0.1);  // on the fins, not between them
        EXPECT_GT(f.triangleContacts, 0);
        EXPECT_EQ(f.nodeContacts, 0);
        EXPECT_NEAR(f.mean.z, bullet.mean.z, 0.25 * 4e-4);
    }
}

// The true overlap of a rod and a box-shaped FCL mesh [lo, hi], from the geometry alone (the
// contacts are not looked at): points of the box's surface inside
// the rod's closed surface (generalized winding number), as deep as their distance to it, and the
// rod's nodes inside the box, as deep as their distance to its nearest face. It shares no code
// with measurePenetration (cgarods/bullet/penetration.h), which it checks.
double boxMeshPenetration(const RodBody& rod, const cga::Vec3& lo, const cga::Vec3& hi) {
    std::vector<std::array<btVector3, 3>> surface;
    btVector3 rodLo(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT), rodHi = -rodLo;
    for (const SurfaceTriangle& t : rod.sphereTree().triangles()) {
        surface.push_back({toBtVector(rod.rod().position(t[0])), toBtVector(rod.rod().position(t[1])), toBtVector(rod.rod().position(t[2]))});
        for (const btVector3& x : surface.back()) rodLo.setMin(x), rodHi.setMax(x);
    }
    double deepest = 0;
    auto probe = [&](const btVector3& p) {
        for (int k = 0; k < 3; ++k)
            if (p[k] < rodLo[k] || p[k] > rodHi[k]) return;
        double w = 0, distance = INFINITY;
        btVoronoiSimplexSolver solver;
        btSubSimplexClosestResult on;
        for (const auto& t : surface) {  // solid angles (Van Oosterom and Strackee)
            const btVector3 a = t[0] - p, b = t[1] - p, c = t[2] - p;
            const double la = a.length(), lb = b.length(), lc = c.length();
            w += 2.0 * std::atan2(double(a.dot(b.cross(c))),
                                  la * lb * lc + double(a.dot(b)) * lc + double(b.dot(c)) * la + double(c.dot(a)) * lb);
            solver.closestPtPointTriangle(p, t[0], t[1], t[2], on);
            distance = std::min(distance, double((on.m_closestPointOnSimplex - p).length()));
        }
        if (std::abs(w / (4 * M_PI)) > 0.5) deepest = std::max(deepest, distance);
    };
    const btVector3 l = toBtVector(lo), h = toBtVector(hi);
    // Each face on a grid, its edges every 2 mm, its inside every 5 mm (a face through the rod is
    // deeper than that).
    for (int n = 0; n < 3; ++n) {
        const int u = (n + 1) % 3, v = (n + 2) % 3;
        const int su = static_cast<int>(std::ceil(double(h[u] - l[u]) / 2e-3)), sv = static_cast<int>(std::ceil(double(h[v] - l[v]) / 2e-3));
        for (const btScalar side : {l[n], h[n]})
            for (int i = 0; i <= su; ++i)
                for (int j = 0; j <= sv; ++j) {
                    const bool edge = i == 0 || i == su || j == 0 || j == sv;
                    if (!edge && (i % 5 || j % 5)) continue;
                    btVector3 p;
                    p[n] = side;
                    p[u] = l[u] + (h[u] - l[u]) * btScalar(i) / btScalar(su);
                    p[v] = l[v] + (h[v] - l[v]) * btScalar(j) / btScalar(sv);
                    probe(p);
                }
    }
    for (int i = 0; i < rod.rod().nodeCount(); ++i) {
        const cga::Vec3& x = rod.rod().position(i);
        const double in = std::min({x.x - lo.x, hi.x - x.x, x.y - lo.y, hi.y - x.y, x.z - lo.z, hi.z - x.z});
        deepest = std::max(deepest, in);
    }
    return deepest;
}

// A coarse rod (0.8 m x 4 cm, 4 quadratic cells: cross-sections of nodes 0.1 m apart) dropped
// across a thin fin, an FCL mesh (a closed box 1 cm thick, 0.4 m long, 0.3 m tall, 12
// triangles), whose top edge falls midway between two cross-sections: no node's sphere reaches
// it, the mesh's vertices and edges against the rod's surface triangles do. Measured from the
// geometry over 1.5 s. With the nodes' spheres alone (before the mesh's features) the fin passed
// between the nodes: 20 mm (the fin through the rod's middle; the rod ended on the ground).
TEST(Fcl, ThinMeshFinBetweenNodesHoldsTheRod) {
    Scene scene;
    scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    FclEnvironment env(scene.world.rodSystem());
    const cga::Vec3 lo{0.045, -0.2, 0}, hi{0.055, 0.2, 0.3};
    env.add(object(fclMesh(boxMesh(lo, hi)), pose(0, 0, 0)));
    RodBody* rod = scene.rod(softRod(0.8, 0.04, 4), at(0, 0, 0.3 + 0.02 + 0.01));
    rod->setFriction(1);
    double deepest = 0, at = 0, time = 0, measured = 0;
    scene.run(1.5, 1.0 / 240, [&] {
        time += 1.0 / 240;
        const double d = boxMeshPenetration(*rod, lo, hi);
        if (d > deepest) deepest = d, at = time;
        measured = std::max(measured, measurePenetration(scene.world).depth);
    });
    int onTriangles = 0;
    for (const RodContact& c : rod->contacts()) onTriangles += c.triangle >= 0;
    const cga::Vec3 mean = meanPosition(rod->rod());
    std::printf("fcl mesh fin between nodes: true penetration %.3g mm at %.2f s (bound 2 mm; measurePenetration: %.3g mm); "
                "at the end the rod's mean (%.3f %.3f %.3f), %d contacts on its triangles\n",
                1e3 * deepest, at, 1e3 * measured, mean.x, mean.y, mean.z, onTriangles);
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
    EXPECT_LE(deepest, 0.002);
    EXPECT_LE(measured, 0.002);
}

// measurePenetration sees FCL objects as it sees Bullet's, from the geometry and both ways: a
// rod 0.8 m x 4 cm (cross-sections of nodes 0.1 m apart) laid 10 mm into an FCL box and into
// the same box as an FCL mesh (its nodes inside), and a cube's edge and a cube's corner poking
// 5 mm up into the rod's bottom midway between two cross-sections (no node inside: the rod's
// surface across the cube, the corner inside the rod). Nothing is stepped: no contact exists.
TEST(Fcl, PenetrationIsMeasuredFromTheGeometryBothWays) {
    const cga::Vec3 lo{-0.2, -0.2, -0.2}, hi{0.2, 0.2, 0};
    for (const bool asMesh : {false, true}) {
        SCOPED_TRACE(asMesh ? "mesh" : "box");
        Scene scene;
        FclEnvironment env(scene.world.rodSystem());
        const int index = asMesh ? env.add(object(fclMesh(boxMesh(lo, hi)), pose(0, 0, 0)))
                                 : env.add(object(std::make_shared<fcl::Boxd>(0.4, 0.4, 0.2), pose(0, 0, -0.1)));
        RodBody* rod = scene.rod(softRod(0.8, 0.04, 4), at(0, 0, 0.01));
        const Penetration p = measurePenetration(scene.world);
        std::printf("fcl %s: rod 10 mm in: measured %.4g mm (%s); independent measure %.4g mm\n", asMesh ? "mesh" : "box ",
                    1e3 * p.depth, p.kind.c_str(), 1e3 * boxMeshPenetration(*rod, lo, hi));
        EXPECT_NEAR(p.depth, 0.01, 1e-6);
        EXPECT_NEAR(p.depth, boxMeshPenetration(*rod, lo, hi), 1e-6);
        EXPECT_EQ(p.kind, "rod node inside obstacle");
        EXPECT_EQ(p.obstacle, env.key(index));
        EXPECT_EQ(p.rod, rod);
    }
    const double h = 0.1;  // the cube's half side
    const Eigen::AngleAxisd edgeUp(M_PI / 4, Eigen::Vector3d::UnitY());
    const Eigen::AngleAxisd cornerUp(std::acos(1 / std::sqrt(3.0)), Eigen::Vector3d(1, -1, 0).normalized());
    for (const bool corner : {false, true}) {
        SCOPED_TRACE(corner ? "corner" : "edge");
        Scene scene;
        FclEnvironment env(scene.world.rodSystem());
        const double reach = corner ? h * std::sqrt(3.0) : h * std::sqrt(2.0);  // the top above the centre
        env.add(object(std::make_shared<fcl::Boxd>(2 * h, 2 * h, 2 * h), pose(0.05, 0, -0.02 + 0.005 - reach, corner ? cornerUp : edgeUp)));
        scene.rod(softRod(0.8, 0.04, 4), at(0, 0, 0));
        const Penetration p = measurePenetration(scene.world);
        std::printf("fcl cube's %s 5 mm into the rod between its nodes: measured %.4g mm (%s)\n", corner ? "corner" : "edge",
                    1e3 * p.depth, p.kind.c_str());
        EXPECT_NEAR(p.depth, 0.005, 1e-4);
        EXPECT_NE(p.kind, "rod node inside obstacle");
    }
}

TEST(Fcl, KinematicBoxPushesARestingRod) {
    Scene scene;
    scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
    FclEnvironment env(scene.world.rodSystem());
    const int box = env.add(object(std::make_shared<fcl::Boxd>(0.04, 0.4, 0.1), pose(-0.4, 0, 0.05)), true);
    RodBody* rod = scene.rod(softRod(), at(0, 0, 0.025));
    scene.run(2.0, 1.0 / 240);  // at rest (and asleep)
    const double x0 = meanPosition(rod->rod()).x;
    double t = 0;
    for (int i = 0; i < 60; ++i) {  // 1 m/s for 0.5 s, moved once per stepSimulation of 1/120 s
        t += 1.0 / 120;
        env.setTransform(box, pose(-0.4 + t, 0, 0.05));
        scene.world.stepSimulation(btScalar(1.0 / 120), 4, btScalar(1.0 / 240));
    }
    const double moved = meanPosition(rod->rod()).x - x0;
    const double boxFront = -0.4 + t + 0.02;
    std::printf("fcl kinematic box: velocity %.3g m/s, rod moved %.4g m, its end at %.4g (box front %.4g)\n",
                env.velocity(box).first.x(), moved, x0 - 0.3 + moved, boxFront);
    EXPECT_NEAR(env.velocity(box).first.x(), 1.0, 1e-9);
    EXPECT_GT(moved, 0.1);                                  // pushed along
    EXPECT_GT(x0 - 0.3 + moved, boxFront - 0.01);           // ahead of the box, not through it
    EXPECT_FALSE(rod->rod().failed()) << rod->rod().error();
}

struct TempDir {
    fs::path path;
    TempDir() : path(fs::temp_directory_path() / ("cgarods_fcl_" + std::to_string(::getpid()))) { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
    std::string write(const std::string& name, const std::string& text) const {
        std::ofstream(path / name) << text;
        return (path / name).string();
    }
};

TEST(Fcl, MeshFromObjHoldsARod) {
    TempDir dir;
    std::string obj = "# a 1.2 m square, z = 0.05, two triangles\n"
                      "v -0.6 -0.6 0.05\nv 0.6 -0.6 0.05\nv 0.6 0.6 0.05\nv -0.6 0.6 0.05\n"
                      "f 1 2 3 4\n";  // a quad: triangulated
    const TriangleMesh mesh = loadObj(dir.write("floor.obj", obj));
    ASSERT_EQ(mesh.triangles.size(), 2u);
    expectStops(dropOnFcl(object(fclMesh(mesh), pose(0, 0, 0)), 0.05), "obj mesh");
}

TEST(Fcl, BrokenObjFilesAreRejectedWithAMessage) {
    TempDir dir;
    auto message = [](const std::string& path) {
        try {
            loadObj(path);
        } catch (const std::runtime_error& e) {
            return std::string(e.what());
        }
        return std::string("(accepted)");
    };
    const std::string missing = (dir.path / "missing.obj").string();
    EXPECT_EQ(message(missing), missing + ": cannot be opened");
    const std::string range = dir.write("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    const std::string empty = dir.write("empty.obj", "# nothing\nv 0 0 0\n");
    const std::string flat = dir.write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    const std::string garbage = dir.write("garbage.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nthis is not obj\n");
    for (const std::string& path : {range, empty, flat, garbage}) {
        const std::string m = message(path);
        std::printf("rejected: %s\n", m.c_str());
        EXPECT_EQ(m.rfind(path + ": ", 0), 0u) << m;  // names the file
        EXPECT_NE(m, "(accepted)");
    }
    EXPECT_NE(message(range).find("out of"), std::string::npos);
    EXPECT_NE(message(garbage).find("line 5: unknown statement 'this'"), std::string::npos);
    EXPECT_NE(message(empty).find("no triangles"), std::string::npos);
    EXPECT_NE(message(flat).find("degenerate"), std::string::npos);
    EXPECT_THROW(loadObj(range, -1.0), std::invalid_argument);
    EXPECT_THROW(fclMesh(TriangleMesh{}), std::invalid_argument);
}

TEST(Fcl, BadInputIsRejected) {
    Scene scene;
    FclEnvironment env(scene.world.rodSystem());
    EXPECT_THROW(env.add(nullptr), std::invalid_argument);
    const int still = env.add(object(std::make_shared<fcl::Boxd>(1, 1, 1), pose(0, 0, -0.5)));
    EXPECT_THROW(env.add(object(std::make_shared<fcl::Boxd>(1, 1, 1), pose(0, 0, 0)), false, -1), std::invalid_argument);
    EXPECT_THROW(env.setTransform(still, pose(0, 0, 0)), std::invalid_argument);  // static
    EXPECT_THROW(env.setTransform(7, pose(0, 0, 0)), std::invalid_argument);
    env.remove(still);
    EXPECT_THROW(env.remove(still), std::invalid_argument);
}

}  // namespace
}  // namespace cgarods::test
