// The FCL back-end used with the rod core alone, through an installed cgarods: a rod lying across
// a box is collided with it through the obstacle seam (cgarods/rod/obstacles.h), no Bullet in the
// build. Exits 1 on a failed check.
#include <cgarods/fcl/environment.h>
#include <cgarods/rod/mesh.h>

#include <cstdio>
#include <memory>

#ifdef BT_BULLET_VERSION
#error "Bullet reached a program that uses only the rod core and the FCL back-end"
#endif

namespace {

// The smallest ObstacleHost: it records what registered with it.
struct Host : cgarods::ObstacleHost {
    cgarods::RodObstacles* obstacles = nullptr;
    int removed = 0;
    void addObstacles(cgarods::RodObstacles* o) override { obstacles = o; }
    void removeObstacles(cgarods::RodObstacles*) override { obstacles = nullptr; }
    void objectRemoved(const void*) override { ++removed; }
};

}  // namespace

int main() {
    cgarods::RodMeshSettings mesh;
    mesh.length = 1.0;
    mesh.width = mesh.height = 0.04;
    mesh.cellsAlong = 10;
    mesh.cellsAcross = 1;
    auto settings = std::make_shared<cgarods::RodSettings>(cgarods::generateRod(mesh), cgarods::Material{});
    const cgarods::Rod rod(settings);  // along +x, its section centred on the x axis
    const cgarods::SphereTree tree(cgarods::surfaceTriangles(settings->mesh()), rod.positions());

    Host host;
    int found = 0;
    {
        cgarods::FclEnvironment env(host);
        if (host.obstacles != &env) {
            std::printf("FAIL: the environment did not register with its host\n");
            return 1;
        }
        // A box whose top is 5 mm above the rod's axis: the rod's lower half is inside it.
        fcl::Transform3d pose = fcl::Transform3d::Identity();
        pose.translation() = Eigen::Vector3d(0.5, 0, -0.1 + 0.005);
        env.add(std::make_shared<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(0.2, 0.2, 0.2), pose));
        const cgarods::ObstacleQuery query{rod, tree, 5e-4, 0.04, 0.0, 0.0, {0, -0.02, -0.02}, {1, 0.02, 0.02}, true,
                                           [](const void*, int, cga::Vec3&, cga::Vec3&) {}};
        env.beginSubstep(1.0 / 240);
        cgarods::ObstacleResult result;
        env.collide(query, 1.0 / 240, result);
        for (const cgarods::ObstacleContact& c : result.contacts)
            if (c.normal.z > 0.99) ++found;  // the box's top pushes the rod up
    }
    std::printf("FCL back-end without Bullet: %d contacts pushing up; the host was told of %d removed objects\n", found,
                host.removed);
    if (found == 0 || host.removed != 1 || host.obstacles != nullptr) {
        std::printf("FAIL\n");
        return 1;
    }
    return 0;
}
