// Shared set-ups of the Bullet plugin tests: a RodDynamicsWorld with owned shapes and bodies, and
// the soft rubber-like rod most tests drop.
#pragma once

#include <gtest/gtest.h>

#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "cgarods/bullet/rod_world.h"

namespace cgarods::test {

inline cga::Vec3 v3(const btVector3& v) { return {double(v.x()), double(v.y()), double(v.z())}; }
inline btVector3 toBtVector(const cga::Vec3& v) { return btVector3(btScalar(v.x), btScalar(v.y), btScalar(v.z)); }

/// The usual Bullet set-up around a RodDynamicsWorld; owns every shape, body and rod it makes.
struct Scene {
    btDefaultCollisionConfiguration config;
    btCollisionDispatcher dispatcher{&config};
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    RodDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
    std::vector<std::unique_ptr<btCollisionShape>> shapes;
    std::vector<std::unique_ptr<btDefaultMotionState>> motions;
    std::vector<std::unique_ptr<btRigidBody>> bodies;
    std::vector<std::unique_ptr<RodBody>> rods;
    std::vector<std::unique_ptr<btTriangleMesh>> meshes;
    std::vector<std::vector<btScalar>> heights;

    explicit Scene(double gravity = -9.81) { world.setGravity(btVector3(0, 0, btScalar(gravity))); }
    ~Scene() {
        for (auto& r : rods)
            if (r->getBroadphaseHandle()) world.removeRod(r.get());
        for (auto& b : bodies)
            if (b->isInWorld()) world.removeRigidBody(b.get());
    }

    template <class Shape, class... Args>
    Shape* shape(Args&&... args) {
        auto s = std::make_unique<Shape>(std::forward<Args>(args)...);
        Shape* raw = s.get();
        shapes.push_back(std::move(s));
        return raw;
    }

    /// A rigid body (mass 0: static) with its centre of mass at `origin`.
    btRigidBody* body(btCollisionShape* s, double mass, const btVector3& origin,
                      const btQuaternion& rotation = btQuaternion::getIdentity()) {
        btVector3 inertia(0, 0, 0);
        if (mass > 0) s->calculateLocalInertia(btScalar(mass), inertia);
        motions.push_back(std::make_unique<btDefaultMotionState>(btTransform(rotation, origin)));
        btRigidBody::btRigidBodyConstructionInfo info(btScalar(mass), motions.back().get(), s, inertia);
        bodies.push_back(std::make_unique<btRigidBody>(info));
        world.addRigidBody(bodies.back().get());
        return bodies.back().get();
    }

    RodBody* rod(std::shared_ptr<const RodSettings> settings, const btTransform& placement) {
        rods.push_back(std::make_unique<RodBody>(std::move(settings), placement));
        world.addRod(rods.back().get());
        return rods.back().get();
    }

    /// Steps `seconds` in substeps of `dt` (stepSimulation(dt, 1, dt)); calls each() after every one.
    void run(double seconds, double dt, const std::function<void()>& each = {}) {
        const int n = static_cast<int>(std::lround(seconds / dt));
        for (int i = 0; i < n; ++i) {
            world.stepSimulation(btScalar(dt), 1, btScalar(dt));
            if (each) each();
        }
    }
};

/// A soft rod (E = 1e6 Pa, like rubber; rho 1000; Rayleigh damping alpha 2/s, beta 1e-4 s) of
/// quadratic elements along +x, centred on its placement, cells x 1 x 1 hexahedra (by default).
inline std::shared_ptr<RodSettings> softRod(double length = 0.6, double thickness = 0.04, int cells = 6,
                                            Integrator integrator = Integrator::VerletIC,
                                            Warping warping = Warping::None, double E = 1e6, double beta = 1e-4,
                                            double alpha = 2.0, ElementOrder order = ElementOrder::Quadratic,
                                            int cellsAcross = 1) {
    RodMeshSettings m;
    m.length = length;
    m.width = m.height = thickness;
    m.cellsAlong = cells;
    m.cellsAcross = cellsAcross;
    m.order = order;
    TetMesh mesh = generateRod(m);
    for (cga::Vec3& x : mesh.nodes) x.x -= 0.5 * length;  // centred
    Material mat;
    mat.setYoungsModulus(E).setPoissonRatio(0.3).setDensity(1000).setRayleighDamping(alpha, beta);
    return std::make_shared<RodSettings>(std::move(mesh), mat, integrator, warping);
}

inline btTransform at(double x, double y, double z, const btQuaternion& q = btQuaternion::getIdentity()) {
    return btTransform(q, btVector3(btScalar(x), btScalar(y), btScalar(z)));
}

/// Lowest and highest z of a rod's nodes.
inline std::pair<double, double> zRange(const Rod& rod) {
    double lo = INFINITY, hi = -INFINITY;
    for (const cga::Vec3& x : rod.positions()) lo = std::min(lo, x.z), hi = std::max(hi, x.z);
    return {lo, hi};
}

/// Nodes of a rod whose rest position satisfies `pred`.
inline std::vector<int> restNodesWhere(const Rod& rod, const std::function<bool(const cga::Vec3&)>& pred) {
    std::vector<int> r;
    for (int i = 0; i < rod.nodeCount(); ++i)
        if (pred(rod.restPosition(i))) r.push_back(i);
    return r;
}

/// Linear and angular momentum (about the origin) of a rod's nodes (their spins are never driven
/// by contact, so they are left out) and of rigid bodies.
struct Momentum {
    cga::Vec3 linear{0, 0, 0}, angular{0, 0, 0};
    void add(const Rod& rod) {
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const cga::Vec3 p = rod.settings().masses()[static_cast<size_t>(i)] * rod.velocity(i);
            linear = linear + p;
            angular = angular + cga::cross(rod.position(i), p);
        }
    }
    void add(const btRigidBody& b) {
        const cga::Vec3 p = (1.0 / double(b.getInvMass())) * v3(b.getLinearVelocity());
        linear = linear + p;
        btMatrix3x3 inertia = b.getInvInertiaTensorWorld().inverse();
        angular = angular + cga::cross(v3(b.getCenterOfMassPosition()), p) + v3(inertia * b.getAngularVelocity());
    }
};

/// Mean position of a rod's nodes.
inline cga::Vec3 meanPosition(const Rod& rod) {
    cga::Vec3 s{0, 0, 0};
    for (const cga::Vec3& x : rod.positions()) s = s + x;
    return (1.0 / rod.nodeCount()) * s;
}

}  // namespace cgarods::test
