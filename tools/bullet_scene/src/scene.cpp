// The tests' and tools' Bullet scene (see scene.h).
#include "cgarods_bullet_scene/scene.h"

#include <cmath>

namespace cgarods::bullet_scene {

Scene::Scene(double gravity) { world.setGravity(btVector3(0, 0, btScalar(gravity))); }

Scene::~Scene() {
    for (auto& r : rods)
        if (r->getBroadphaseHandle()) world.removeRod(r.get());
    for (auto& r : cosserats)
        if (r->getBroadphaseHandle()) world.removeCosserat(r.get());
    for (auto& b : bodies)
        if (b->isInWorld()) world.removeRigidBody(b.get());
}

btRigidBody* Scene::body(btCollisionShape* s, double mass, const btVector3& origin, const btQuaternion& rotation) {
    btVector3 inertia(0, 0, 0);
    if (mass > 0) s->calculateLocalInertia(btScalar(mass), inertia);
    motions.push_back(std::make_unique<btDefaultMotionState>(btTransform(rotation, origin)));
    btRigidBody::btRigidBodyConstructionInfo info(btScalar(mass), motions.back().get(), s, inertia);
    bodies.push_back(std::make_unique<btRigidBody>(info));
    world.addRigidBody(bodies.back().get());
    return bodies.back().get();
}

RodBody* Scene::rod(std::shared_ptr<const RodSettings> settings, const btTransform& placement) {
    rods.push_back(std::make_unique<RodBody>(std::move(settings), placement));
    world.addRod(rods.back().get());
    return rods.back().get();
}

CosseratBody* Scene::cosserat(CosseratRod rod) {
    cosserats.push_back(std::make_unique<CosseratBody>(std::move(rod)));
    world.addCosserat(cosserats.back().get());
    return cosserats.back().get();
}

void Scene::run(double seconds, double dt, const std::function<void()>& each) {
    const int n = static_cast<int>(std::lround(seconds / dt));
    for (int i = 0; i < n; ++i) {
        world.stepSimulation(btScalar(dt), 1, btScalar(dt));
        if (each) each();
    }
}

}  // namespace cgarods::bullet_scene
