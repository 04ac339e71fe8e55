// How deep Cosserat rods overlap what they may touch, from the geometry alone (penetration.h):
// each segment's true surface, a capsule of the section's radius along its chord, against each
// object's shape by Bullet's GJK/EPA (convex shapes and the triangles of meshes and
// heightfields; a plane by the capsule's ends). It does not use the rod's contact spheres or
// what its contacts found: a figure a user would measure from the frames.
#include <BulletCollision/CollisionShapes/btTriangleShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btPointCollector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <algorithm>
#include <cmath>

#include "cgarods/bullet/cosserat_body.h"
#include "cgarods/bullet/penetration.h"
#include "cgarods/bullet/rod_body.h"
#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

struct Deepest {
    double depth = -INFINITY;
    btVector3 point{0, 0, 0};
    void keep(double d, const btVector3& p) {
        if (d > depth) depth = d, point = p;
    }
};

// GJK/EPA between the capsule and a convex shape: how deep they overlap (< 0: their distance).
void convexDepth(const btConvexShape& capsule, const btTransform& T, const btConvexShape& shape, const btTransform& S, Deepest& out) {
    btVoronoiSimplexSolver simplex;
    btGjkEpaPenetrationDepthSolver epa;
    btGjkPairDetector gjk(&capsule, &shape, &simplex, &epa);
    btGjkPairDetector::ClosestPointInput input;
    input.m_transformA = T;
    input.m_transformB = S;
    btPointCollector result;
    gjk.getClosestPoints(input, result, nullptr);
    if (result.m_hasResult) out.keep(-double(result.m_distance), result.m_pointInWorld);
}

struct Triangles : btTriangleCallback {
    const btConvexShape* capsule;
    btTransform T, S;
    Deepest* out;
    void processTriangle(btVector3* v, int, int) override {
        btTriangleShape triangle(v[0], v[1], v[2]);
        triangle.setMargin(0);
        convexDepth(*capsule, T, triangle, S, *out);
    }
};

void shapeDepth(const btCapsuleShapeX& capsule, const btTransform& T, double halfLength, const btCollisionShape* shape,
                const btTransform& S, Deepest& out) {
    if (shape->getShapeType() == STATIC_PLANE_PROXYTYPE) {
        const auto* plane = static_cast<const btStaticPlaneShape*>(shape);
        const btVector3 n = S.getBasis() * plane->getPlaneNormal();
        const btScalar d = plane->getPlaneConstant() + n.dot(S.getOrigin());
        for (double side : {-1.0, 1.0}) {
            const btVector3 end = T * btVector3(btScalar(side * halfLength), 0, 0);
            out.keep(double(capsule.getRadius() - (n.dot(end) - d)), end);
        }
    } else if (shape->isCompound()) {
        const auto* compound = static_cast<const btCompoundShape*>(shape);
        for (int k = 0; k < compound->getNumChildShapes(); ++k)
            shapeDepth(capsule, T, halfLength, compound->getChildShape(k), S * compound->getChildTransform(k), out);
    } else if (shape->isConvex()) {
        convexDepth(capsule, T, *static_cast<const btConvexShape*>(shape), S, out);
    } else if (shape->isConcave()) {
        btVector3 lo, hi;
        capsule.getAabb(S.inverse() * T, lo, hi);
        Triangles t;
        t.capsule = &capsule;
        t.T = T;
        t.S = S;
        t.out = &out;
        static_cast<const btConcaveShape*>(shape)->processAllTriangles(&t, lo, hi);
    }
}

// Whether the rod may touch the object (as CosseratSystem::collide decides).
bool mayTouch(const CosseratBody& rod, const btCollisionObject* o) {
    if (o == &rod || CosseratBody::upcast(o) || RodBody::upcast(o) || !o->hasContactResponse()) return false;
    const btBroadphaseProxy *pa = rod.getBroadphaseHandle(), *pb = o->getBroadphaseHandle();
    if (!pa || !pb || !(pa->m_collisionFilterGroup & pb->m_collisionFilterMask) || !(pb->m_collisionFilterGroup & pa->m_collisionFilterMask))
        return false;
    return std::none_of(rod.attachments().begin(), rod.attachments().end(), [&](const CosseratAttachment& a) { return a.body == o; });
}

}  // namespace

Penetration measurePenetration(const btCollisionWorld& world, const CosseratBody& rod) {
    Penetration best;
    const std::vector<cga::Vec3> x = rod.rod().positions();
    const double r = rod.contactRadius();
    const btCollisionObjectArray& objects = world.getCollisionObjectArray();
    for (size_t s = 0; s + 1 < x.size(); ++s) {
        const btVector3 a = toBt(x[s]), b = toBt(x[s + 1]);
        const btVector3 d = b - a;
        if (!(d.length() > 0)) continue;
        const btCapsuleShapeX capsule{btScalar(r), d.length()};
        const btTransform T(shortestArcQuat(btVector3(1, 0, 0), d.normalized()), btScalar(0.5) * (a + b));
        btVector3 lo, hi;
        capsule.getAabb(T, lo, hi);
        for (int k = 0; k < objects.size(); ++k) {
            const btCollisionObject* o = objects[k];
            if (!mayTouch(rod, o)) continue;
            btVector3 olo, ohi;
            o->getCollisionShape()->getAabb(o->getWorldTransform(), olo, ohi);
            if (!TestAabbAgainstAabb2(lo, hi, olo, ohi)) continue;
            Deepest deepest;
            shapeDepth(capsule, T, 0.5 * double(d.length()), o->getCollisionShape(), o->getWorldTransform(), deepest);
            if (deepest.depth > best.depth) {
                best.depth = deepest.depth;
                best.cosserat = &rod;
                best.object = o;
                best.point = deepest.point;
                best.kind = "Cosserat rod segment inside body";
            }
        }
    }
    return best;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
