#include <cgarods/plugin.h>

#include <btBulletDynamicsCommon.h>

#ifndef CGAROD_VERSION_STRING
#error "CGAROD_VERSION_STRING is set by plugin/CMakeLists.txt"
#endif

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

const char* version() { return CGAROD_VERSION_STRING; }

bool bulletUsesDoublePrecision() { return sizeof(btScalar) == sizeof(double); }

int bulletVersion() { return btGetVersion(); }

double bulletFallDistance() {
    btDefaultCollisionConfiguration config;
    btCollisionDispatcher dispatcher(&config);
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
    world.setGravity(btVector3(0, 0, btScalar(-9.81)));

    btSphereShape shape(btScalar(0.1));
    const btScalar mass(1);
    btVector3 inertia(0, 0, 0);
    shape.calculateLocalInertia(mass, inertia);
    btDefaultMotionState motion(btTransform(btQuaternion::getIdentity(), btVector3(0, 0, 10)));
    btRigidBody body(btRigidBody::btRigidBodyConstructionInfo(mass, &motion, &shape, inertia));
    body.setActivationState(DISABLE_DEACTIVATION);
    world.addRigidBody(&body);

    const btScalar dt = btScalar(1) / 60;
    for (int i = 0; i < 60; ++i) world.stepSimulation(dt, 0);

    const double fallen = 10.0 - double(body.getWorldTransform().getOrigin().z());
    world.removeRigidBody(&body);
    return fallen;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
