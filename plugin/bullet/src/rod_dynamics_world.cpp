// The world and the action that step rods with Bullet's rigid bodies (see rod_world.h): each
// hands its substeps to a RodSystem (rod_world.cpp).
#include "cgarods/bullet/rod_world.h"

#include <stdexcept>

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

// --- RodDynamicsWorld ------------------------------------------------------------------------

RodDynamicsWorld::RodDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* pairCache,
                                   btConstraintSolver* constraintSolver, btCollisionConfiguration* collisionConfiguration)
    : btDiscreteDynamicsWorld(dispatcher, pairCache, constraintSolver, collisionConfiguration), m_rods(this) {}

RodDynamicsWorld::~RodDynamicsWorld() = default;

void RodDynamicsWorld::addRod(RodBody* rod, int group, int mask) {
    if (!rod) throw std::invalid_argument("RodDynamicsWorld::addRod: the rod is null");
    m_rods.addRod(rod);
    addCollisionObject(rod, group, mask);
}

void RodDynamicsWorld::removeRod(RodBody* rod) {
    m_rods.removeRod(rod);
    btCollisionWorld::removeCollisionObject(rod);
}

void RodDynamicsWorld::addCosserat(CosseratBody* rod, int group, int mask) {
    m_cosserat.addRod(rod);  // throws for null or twice, before the world has it
    addCollisionObject(rod, group, mask);
}

void RodDynamicsWorld::removeCosserat(CosseratBody* rod) {
    m_cosserat.removeRod(rod);
    btCollisionWorld::removeCollisionObject(rod);
}

void RodDynamicsWorld::removeCollisionObject(btCollisionObject* object) {
    if (RodBody* rod = RodBody::upcast(object)) {
        removeRod(rod);
        return;
    }
    if (CosseratBody* rod = CosseratBody::upcast(object)) {
        removeCosserat(rod);
        return;
    }
    m_rods.objectRemoved(object);
    m_cosserat.objectRemoved(object);
    btDiscreteDynamicsWorld::removeCollisionObject(object);
}

void RodDynamicsWorld::removeRigidBody(btRigidBody* body) {
    m_rods.objectRemoved(body);
    m_cosserat.objectRemoved(body);
    btDiscreteDynamicsWorld::removeRigidBody(body);
}

void RodDynamicsWorld::internalSingleStepSimulation(btScalar timeStep) {
    m_rods.refit(timeStep);  // the rods' AABBs for this substep's collision detection
    btDiscreteDynamicsWorld::internalSingleStepSimulation(timeStep);
}

void RodDynamicsWorld::solveConstraints(btContactSolverInfo& solverInfo) {
    m_rods.step(solverInfo.m_timeStep, getGravity());
    m_cosserat.step(solverInfo.m_timeStep, getGravity());
    btDiscreteDynamicsWorld::solveConstraints(solverInfo);
}

void RodDynamicsWorld::updateActivationState(btScalar timeStep) {
    btDiscreteDynamicsWorld::updateActivationState(timeStep);
    m_rods.updateActivation(timeStep);
}

// --- RodAction -------------------------------------------------------------------------------

RodAction::RodAction(btDiscreteDynamicsWorld* world)
    : m_world(world ? world : throw std::invalid_argument("RodAction: the world is null")), m_rods(world), m_cosserat(world) {}

RodAction::~RodAction() = default;

void RodAction::addRod(RodBody* rod, int group, int mask) {
    if (!rod) throw std::invalid_argument("RodAction::addRod: the rod is null");
    m_rods.addRod(rod);
    m_world->addCollisionObject(rod, group, mask);
}

void RodAction::removeRod(RodBody* rod) {
    m_rods.removeRod(rod);
    m_world->removeCollisionObject(rod);
}

void RodAction::addCosserat(CosseratBody* rod, int group, int mask) {
    m_cosserat.addRod(rod);
    m_world->addCollisionObject(rod, group, mask);
}

void RodAction::removeCosserat(CosseratBody* rod) {
    m_cosserat.removeRod(rod);
    m_world->removeCollisionObject(rod);
}

void RodAction::updateAction(btCollisionWorld*, btScalar deltaTimeStep) {
    m_rods.step(deltaTimeStep, m_world->getGravity());
    m_cosserat.step(deltaTimeStep, m_world->getGravity());
    m_rods.updateActivation(deltaTimeStep);
    m_rods.refit(deltaTimeStep);
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
