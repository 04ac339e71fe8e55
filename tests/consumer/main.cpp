// Uses both libraries of an installed cgarods through find_package(cgarods) only.
#include <cga/elements.h>
#include <btBulletDynamicsCommon.h>
#include <cgarods/bullet/plugin.h>
#include <cgarods/bullet/rod_world.h>
#ifdef CONSUMER_WITH_FCL
#include <cgarods/fcl/environment.h>
#endif

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

int main() {
    const cga::Motor m;
    std::printf("cgarods %s, Bullet %d (%s), identity motor s = %g\n", cgarods::version(),
                cgarods::bulletVersion(), cgarods::bulletUsesDoublePrecision() ? "double" : "float",
                m.s);

#ifdef BT_USE_DOUBLE_PRECISION
    const bool consumerDouble = true;
#else
    const bool consumerDouble = false;
#endif
    if (consumerDouble != cgarods::bulletUsesDoublePrecision()) {
        std::printf("FAIL: consumer and plugin disagree on BT_USE_DOUBLE_PRECISION\n");
        return 1;
    }
    // The algebra through the installed headers and library: a quarter turn about +z.
    const cga::Vec3 y = cga::apply(cga::rotor({0, 0, 1}, M_PI / 2), cga::Vec3{1, 0, 0});
    if (std::strlen(cgarods::version()) == 0 || m.s != 1.0 || std::fabs(y.y - 1.0) > 1e-12) {
        std::printf("FAIL: bad version or motor\n");
        return 1;
    }
    // A rod in a Bullet world through the installed headers and libraries.
    btDefaultCollisionConfiguration config;
    btCollisionDispatcher dispatcher(&config);
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    cgarods::RodDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
    world.setGravity(btVector3(0, 0, -9.81));
    btStaticPlaneShape groundShape(btVector3(0, 0, 1), 0);
    btRigidBody ground(btRigidBody::btRigidBodyConstructionInfo(0, nullptr, &groundShape));
    world.addRigidBody(&ground);
    cgarods::RodMeshSettings mesh;
    mesh.width = mesh.height = 0.05;
    mesh.cellsAlong = 4;
    mesh.cellsAcross = 1;
    mesh.order = cgarods::ElementOrder::Quadratic;
    cgarods::Material soft;
    soft.setYoungsModulus(1e6).setRayleighDamping(2.0, 0.0);
    cgarods::RodBody rod(std::make_shared<cgarods::RodSettings>(cgarods::generateRod(mesh), soft),
                         btTransform(btQuaternion::getIdentity(), btVector3(0, 0, 0.1)));
    world.addRod(&rod);
#ifdef CONSUMER_WITH_FCL
    // An FCL box beside the rod, which it never reaches: the back-end links and runs.
    cgarods::FclEnvironment env(world.rodSystem());
    fcl::Transform3d away = fcl::Transform3d::Identity();
    away.translation() = Eigen::Vector3d(5, 0, 0.5);
    env.add(std::make_shared<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(1, 1, 1), away));
#endif
    for (int i = 0; i < 60; ++i) world.stepSimulation(1.0 / 60, 10, 1.0 / 240);
    const cga::Vec3 first = rod.rod().position(0);
    std::printf("rod node 0 at z = %.4f m after 1 s on the ground\n", first.z);
    world.removeRod(&rod);
    world.removeRigidBody(&ground);
    if (rod.rod().failed() || first.z < 0 || first.z > 0.01) {
        std::printf("FAIL: expected the rod to rest on the ground\n");
        return 1;
    }
    return 0;
}
