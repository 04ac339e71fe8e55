// One Bullet scene set-up for the tests and the tools: a RodDynamicsWorld with the parts Bullet
// apps give it (collision configuration, dispatcher, broadphase, constraint solver), and owners
// for the shapes, bodies and rods put in it. Not for apps: they own their parts their own way.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "cgarods/bullet/rod_world.h"

namespace cgarods::bullet_scene {

/// The usual Bullet set-up around a RodDynamicsWorld; owns every shape, body and rod it makes and
/// takes them out of the world before it goes.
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
    std::vector<std::unique_ptr<CosseratBody>> cosserats;
    std::vector<std::unique_ptr<btTriangleMesh>> meshes;  ///< kept for triangle-mesh shapes
    std::vector<std::vector<btScalar>> heights;           ///< kept for heightfield shapes

    /// A world with gravity `gravity` along z, m/s^2 (usually -9.81).
    explicit Scene(double gravity = -9.81);
    ~Scene();
    Scene(const Scene&) = delete;
    Scene& operator=(const Scene&) = delete;

    /// A shape the scene owns, made from `args`.
    template <class Shape, class... Args>
    Shape* shape(Args&&... args) {
        auto s = std::make_unique<Shape>(std::forward<Args>(args)...);
        Shape* raw = s.get();
        shapes.push_back(std::move(s));
        return raw;
    }

    /// A rigid body (mass in kg; 0: static) of shape `s`, its centre of mass at `origin`, added
    /// to the world.
    btRigidBody* body(btCollisionShape* s, double mass, const btVector3& origin,
                      const btQuaternion& rotation = btQuaternion::getIdentity());

    /// A rod body of `settings` placed at `placement`, added to the world.
    RodBody* rod(std::shared_ptr<const RodSettings> settings, const btTransform& placement);

    /// A Cosserat rod's body, added to the world.
    CosseratBody* cosserat(CosseratRod rod);

    /// Steps `seconds` in substeps of `dt` (stepSimulation(dt, 1, dt)); calls each() after every one.
    void run(double seconds, double dt, const std::function<void()>& each = {});
};

}  // namespace cgarods::bullet_scene
