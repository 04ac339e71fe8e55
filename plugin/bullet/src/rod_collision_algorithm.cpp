// The rods' collision algorithm, registered on the world's dispatcher for every pair with a rod
// (CUSTOM_CONCAVE_SHAPE_TYPE), in Bullet's two tables:
//   - contact points (the world's collision detection): it records the rods' contacts for their
//     step (contact_cache.h) instead of filling a manifold, since Bullet's rigid solver would
//     solve every manifold point and a rod is not a rigid body; gContactAddedCallback fires for
//     each contact as Bullet fires it for its manifolds' points (RodSystem::contactsAdded);
//   - closest points (btCollisionWorld::contactTest and contactPairTest): it reports the pair's
//     touching contacts to the query's result, as Bullet's own algorithms do, and changes nothing.
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>

#include <new>
#include <stdexcept>

#include "cgarods/bullet/rod_world.h"
#include "contact_cache.h"
#include "convert.h"
#include "rod_pool.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

namespace {

class RodCollisionAlgorithm : public btCollisionAlgorithm {
public:
    RodCollisionAlgorithm(const btCollisionAlgorithmConstructionInfo& ci, RodSystem* system, bool query)
        : btCollisionAlgorithm(ci), m_system(system), m_query(query) {}
    ~RodCollisionAlgorithm() override {
        if (m_manifold) m_dispatcher->releaseManifold(m_manifold);
    }

    void processCollision(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                          const btDispatcherInfo& info, btManifoldResult* result) override {
        if (m_query) {
            // Bullet's query results report through the result's manifold (btBridgedManifoldResult
            // reads which body is A from it): one of its own, never solved.
            if (!m_manifold) m_manifold = m_dispatcher->getNewManifold(body0->getCollisionObject(), body1->getCollisionObject());
            result->setPersistentManifold(m_manifold);
            m_system->reportQuery(body0, body1, info, *result);
            return;
        }
        RodBody* a = RodBody::upcast(const_cast<btCollisionObject*>(body0->getCollisionObject()));
        RodBody* b = RodBody::upcast(const_cast<btCollisionObject*>(body1->getCollisionObject()));
        if (a && b)
            m_system->collideRods(*a, *b, info);
        else if (a)
            m_system->collide(*a, body1, info);
        else if (b)
            m_system->collide(*b, body0, info);
    }
    btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                   btManifoldResult*) override {
        return 1;
    }
    void getAllContactManifolds(btManifoldArray&) override {}

private:
    RodSystem* m_system;
    bool m_query;
    btPersistentManifold* m_manifold = nullptr;
};

}  // namespace

struct RodSystem::CreateFunc : btCollisionAlgorithmCreateFunc {
    RodSystem* system = nullptr;
    btCollisionConfiguration* configuration = nullptr;
    bool query = false;  // the closest-points table's

    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper* body0,
                                                   const btCollisionObjectWrapper* body1) override {
        if (!RodBody::upcast(body0->getCollisionObject()) && !RodBody::upcast(body1->getCollisionObject())) {
            // Another custom concave shape: Bullet's own algorithm for it.
            const int t0 = body0->getCollisionShape()->getShapeType(), t1 = body1->getCollisionShape()->getShapeType();
            btCollisionAlgorithmCreateFunc* f = query ? configuration->getClosestPointsAlgorithmCreateFunc(t0, t1)
                                                      : configuration->getCollisionAlgorithmCreateFunc(t0, t1);
            return f->CreateCollisionAlgorithm(ci, body0, body1);
        }
        void* memory = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(RodCollisionAlgorithm));
        return new (memory) RodCollisionAlgorithm(ci, system, query);
    }
};

RodSystem::RodSystem(btCollisionWorld* world) : m_world(world), m_cache(std::make_unique<ContactCache>()) {
    if (!world) throw std::invalid_argument("RodSystem: the world is null");
    m_dispatcher = dynamic_cast<btCollisionDispatcher*>(world->getDispatcher());
    if (!m_dispatcher)
        throw std::invalid_argument("RodSystem: the world's dispatcher must be a btCollisionDispatcher (it registers "
                                    "the rods' collision algorithm)");
    m_createFunc = new CreateFunc;
    m_queryFunc = new CreateFunc;
    for (CreateFunc* f : {m_createFunc, m_queryFunc}) {
        f->system = this;
        f->configuration = m_dispatcher->getCollisionConfiguration();
    }
    m_queryFunc->query = true;
    for (int t = 0; t < MAX_BROADPHASE_COLLISION_TYPES; ++t) {
        m_dispatcher->registerCollisionCreateFunc(CUSTOM_CONCAVE_SHAPE_TYPE, t, m_createFunc);
        m_dispatcher->registerCollisionCreateFunc(t, CUSTOM_CONCAVE_SHAPE_TYPE, m_createFunc);
        m_dispatcher->registerClosestPointsCreateFunc(CUSTOM_CONCAVE_SHAPE_TYPE, t, m_queryFunc);
        m_dispatcher->registerClosestPointsCreateFunc(t, CUSTOM_CONCAVE_SHAPE_TYPE, m_queryFunc);
    }
}

RodSystem::~RodSystem() {
    btCollisionConfiguration* config = m_createFunc->configuration;
    const int rod = CUSTOM_CONCAVE_SHAPE_TYPE;
    for (int t = 0; t < MAX_BROADPHASE_COLLISION_TYPES; ++t) {
        m_dispatcher->registerCollisionCreateFunc(rod, t, config->getCollisionAlgorithmCreateFunc(rod, t));
        m_dispatcher->registerCollisionCreateFunc(t, rod, config->getCollisionAlgorithmCreateFunc(t, rod));
        m_dispatcher->registerClosestPointsCreateFunc(rod, t, config->getClosestPointsAlgorithmCreateFunc(rod, t));
        m_dispatcher->registerClosestPointsCreateFunc(t, rod, config->getClosestPointsAlgorithmCreateFunc(t, rod));
    }
    delete m_createFunc;
    delete m_queryFunc;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
