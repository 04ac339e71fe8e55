// Rod contacts where Bullet code looks for contacts (rod_collision_algorithm.cpp registers the
// algorithm): gContactAddedCallback for the contacts the world's detection finds, and the
// contacts of a query (btCollisionWorld::contactTest, contactPairTest) reported to its result.
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>

#include <algorithm>

#include "cgarods/bullet/rod_world.h"
#include "contact_cache.h"
#include "contact_rules.h"
#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

namespace {

// A pending contact's world plane and the rod's signed distance to it (less the skin), m.
struct WorldContact {
    btVector3 point, normal;  // on the object; from the object towards the rod
    btScalar distance;
};

WorldContact worldContact(const RodBody& rod, const PendingContact& p) {
    const btTransform& T = p.object->getWorldTransform();
    WorldContact w{T * p.localPoint, (T.getBasis() * p.localNormal).normalized(), 0};
    cga::Vec3 x = rod.rod().position(p.node);
    if (p.triangle >= 0) {
        const SurfaceTriangle& tri = rod.sphereTree().triangles()[static_cast<size_t>(p.triangle)];
        x = cga::Vec3{0, 0, 0};
        for (size_t k = 0; k < 3; ++k) x = x + p.weights[k] * rod.rod().position(tri[k]);
    }
    w.distance = w.normal.dot(toBt(x) - w.point) - btScalar(rod.contactRadius());
    return w;
}

}  // namespace

// gContactAddedCallback for each new contact with an object, when either object asks for it
// (CF_CUSTOM_MATERIAL_CALLBACK), as btManifoldResult::addContactPoint calls it: the rod is A
// (partId0 its node, index0 its surface triangle or -1), the object B. The contact's friction
// is what the callback leaves in m_combinedFriction.
void RodSystem::contactsAdded(RodBody& rod, const btCollisionObjectWrapper* other, std::vector<PendingContact>& pending,
                              size_t first) {
    const btCollisionObject* object = other->getCollisionObject();
    if (!((rod.getCollisionFlags() | object->getCollisionFlags()) & btCollisionObject::CF_CUSTOM_MATERIAL_CALLBACK)) return;
    const btCollisionObjectWrapper rodWrap(nullptr, rod.getCollisionShape(), &rod, rod.getWorldTransform(), -1, -1);
    for (size_t k = first; k < pending.size(); ++k) {
        PendingContact& p = pending[k];
        const WorldContact w = worldContact(rod, p);
        const btVector3 onRod = w.point + w.normal * w.distance;
        btManifoldPoint cp(onRod, p.localPoint, w.normal, w.distance);
        cp.m_positionWorldOnA = onRod;
        cp.m_positionWorldOnB = w.point;
        cp.m_combinedFriction = gCalculateCombinedFrictionCallback(&rod, object);
        cp.m_combinedRestitution = gCalculateCombinedRestitutionCallback(&rod, object);
        cp.m_partId0 = p.node;
        cp.m_index0 = p.triangle;
        cp.m_partId1 = other->m_partId;
        cp.m_index1 = other->m_index;
        gContactAddedCallback(cp, &rodWrap, cp.m_partId0, cp.m_index0, other, cp.m_partId1, cp.m_index1);
        p.friction = double(cp.m_combinedFriction);
        p.customFriction = true;
    }
}

// A query's contacts: the pair's found as for a substep, into scratch lists, those touching
// reported with body0 as A (the rod's point on its surface, the object's on its own).
void RodSystem::reportQuery(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                            const btDispatcherInfo& info, btManifoldResult& result) {
    RodBody* a = RodBody::upcast(const_cast<btCollisionObject*>(body0->getCollisionObject()));
    RodBody* b = RodBody::upcast(const_cast<btCollisionObject*>(body1->getCollisionObject()));
    const btScalar within = std::max(result.m_closestPointDistanceThreshold, btScalar(0));
    m_querying = true;
    std::vector<PendingContact> found[2];
    if (a && b) {
        collideRodsInto(*a, *b, info, found[0], found[1]);
        // Each rod's nodes and edges against the other's triangles (the reactions are the same contacts).
        for (int side = 0; side < 2; ++side) {
            const RodBody& nodes = side == 0 ? *a : *b;
            for (const PendingContact& p : found[side]) {
                if (p.otherNode >= 0 || p.edgeOnOther) continue;
                // From the other rod's triangle to this rod's node or edge point.
                cga::Vec3 onOther, normal;
                double gap;
                if (p.edgeCrossing) {
                    const EdgeCrossing x = edgeCrossing(nodes, p);
                    onOther = x.onFace, normal = x.normal, gap = x.height - nodes.contactRadius();
                } else {
                    const SurfaceTriangle& tri = p.otherRod->sphereTree().triangles()[static_cast<size_t>(p.otherTriangle)];
                    const SurfacePoint sp = closestOnTriangle(p.otherRod->rod(), tri, nodes.rod().position(p.node));
                    onOther = sp.point, normal = sp.normal, gap = sp.distance - nodes.contactRadius();
                }
                const btScalar d = btScalar(gap);
                if (d > within) continue;
                const btVector3 onTriangle = toBt(onOther), n = toBt(normal);
                if (side == 0)
                    result.addContactPoint(n, onTriangle, d);  // A's node against B's triangle
                else
                    result.addContactPoint(-n, onTriangle + n * d, d);  // B's node against A's triangle
            }
        }
    } else if (a || b) {
        RodBody& rod = a ? *a : *b;
        collideInto(rod, a ? body1 : body0, info, found[0]);
        for (const PendingContact& p : found[0]) {
            const WorldContact w = worldContact(rod, p);
            if (w.distance > within) continue;
            if (a)
                result.addContactPoint(w.normal, w.point, w.distance);  // B the object
            else
                result.addContactPoint(-w.normal, w.point + w.normal * w.distance, w.distance);  // B the rod
        }
    }
    m_querying = false;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
