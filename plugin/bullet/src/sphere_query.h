// A contact sphere's closest points to a Bullet object, as Bullet's closest-point algorithms
// report them (private: the tetrahedral rod's nodes, rod_collision.cpp, and the Cosserat rod's
// spheres along its segments, cosserat_world.cpp, ask them the same way).
#pragma once

#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>

#include "cgarods/bullet/config.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {
namespace detail {

// The closest points of one node's contact sphere (body 0) and an object (body 1), as Bullet's
// closest-point algorithms report them: up to four, one per distinct normal (a node in a concave
// corner touches several faces; neighbouring triangles report the same face twice).
class NodeQueryResult : public btManifoldResult {
public:
    struct Hit {
        btVector3 pointOnObject, normal;  // normal: from the object towards the node
        btScalar distance;
    };

    NodeQueryResult(const btCollisionObjectWrapper* sphere, const btCollisionObjectWrapper* object, btScalar threshold)
        : btManifoldResult(sphere, object), m_threshold(threshold) {
        m_closestPointDistanceThreshold = threshold;
    }

    void addContactPoint(const btVector3& normalOnBInWorld, const btVector3& pointInWorld, btScalar depth) override {
        if (depth > m_threshold) return;
        // Bullet reports the point on its body B and the normal from B towards A; an algorithm
        // that runs swapped (the object first) has the sphere as B.
        const bool swapped = m_manifoldPtr && m_manifoldPtr->getBody0() != m_body0Wrap->getCollisionObject();
        const btVector3 n = swapped ? -normalOnBInWorld : normalOnBInWorld;
        const btVector3 p = swapped ? pointInWorld + normalOnBInWorld * depth : pointInWorld;
        if (!(n.length2() > btScalar(0.25))) return;  // no usable normal
        for (int k = 0; k < m_count; ++k)
            if (m_hits[k].normal.dot(n) > btScalar(0.95)) {
                if (depth < m_hits[k].distance) m_hits[k] = {p, n.normalized(), depth};
                return;
            }
        if (m_count < 4) m_hits[m_count++] = {p, n.normalized(), depth};
    }

    int count() const { return m_count; }
    const Hit& hit(int k) const { return m_hits[k]; }

private:
    btScalar m_threshold;
    Hit m_hits[4];
    int m_count = 0;
};

}  // namespace detail
}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
