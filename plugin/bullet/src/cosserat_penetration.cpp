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
#include <vector>

#include "cgarods/bullet/cosserat_body.h"
#include "cgarods/bullet/penetration.h"
#include "cgarods/bullet/rod_body.h"
#include "convert.h"
#include "cosserat_spheres.h"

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
    if (!detail::filtersPass(&rod, o)) return false;
    return std::none_of(rod.attachments().begin(), rod.attachments().end(), [&](const CosseratAttachment& a) { return a.body == o; });
}

// A segment's capsule along its chord: the shape, its transform and AABB.
struct SegmentCapsule {
    btCapsuleShapeX shape;
    btTransform T;
    btVector3 lo, hi;
    double halfLength;
    SegmentCapsule(const cga::Vec3& a, const cga::Vec3& b, double r)
        : shape(btScalar(r), btScalar(cga::norm(b - a))), halfLength(0.5 * cga::norm(b - a)) {
        const btVector3 d = toBt(b - a);
        T = btTransform(d.length() > 0 ? shortestArcQuat(btVector3(1, 0, 0), d.normalized()) : btQuaternion::getIdentity(),
                        toBt(0.5 * (a + b)));
        shape.getAabb(T, lo, hi);
    }
};

std::vector<SegmentCapsule> capsules(const CosseratBody& rod) {
    const std::vector<cga::Vec3> x = rod.rod().positions();
    std::vector<SegmentCapsule> out;
    out.reserve(x.size());
    for (size_t s = 0; s + 1 < x.size(); ++s) out.emplace_back(x[s], x[s + 1], rod.contactRadius());
    return out;
}

// Another Cosserat rod: every pair of segments whose boxes meet, capsule against capsule.
void rodDepth(const std::vector<SegmentCapsule>& a, const CosseratBody& other, Deepest& out) {
    const std::vector<SegmentCapsule> b = capsules(other);
    for (const SegmentCapsule& p : a)
        for (const SegmentCapsule& q : b)
            if (TestAabbAgainstAabb2(p.lo, p.hi, q.lo, q.hi)) convexDepth(p.shape, p.T, q.shape, q.T, out);
}

}  // namespace

Penetration measurePenetration(const btCollisionWorld& world, const CosseratBody& rod) {
    Penetration best;
    const std::vector<SegmentCapsule> segments = capsules(rod);
    const btCollisionObjectArray& objects = world.getCollisionObjectArray();
    auto keep = [&](const Deepest& deepest, const btCollisionObject* o, const char* kind) {
        if (!(deepest.depth > best.depth)) return;
        best.depth = deepest.depth;
        best.cosserat = &rod;
        best.object = o;
        best.point = deepest.point;
        best.kind = kind;
    };
    for (int k = 0; k < objects.size(); ++k) {
        const btCollisionObject* o = objects[k];
        if (const CosseratBody* other = CosseratBody::upcast(o)) {
            if (other == &rod || !detail::filtersPass(&rod, other)) continue;
            btVector3 alo, ahi, blo, bhi;
            rod.getCollisionShape()->getAabb(rod.getWorldTransform(), alo, ahi);
            other->getCollisionShape()->getAabb(other->getWorldTransform(), blo, bhi);
            if (!TestAabbAgainstAabb2(alo, ahi, blo, bhi)) continue;  // the compounds' boxes (refit each substep)
            Deepest deepest;
            rodDepth(segments, *other, deepest);
            keep(deepest, o, "Cosserat rod inside Cosserat rod");
            continue;
        }
        if (!mayTouch(rod, o)) continue;
        btVector3 olo, ohi;
        o->getCollisionShape()->getAabb(o->getWorldTransform(), olo, ohi);
        for (const SegmentCapsule& c : segments) {
            if (!TestAabbAgainstAabb2(c.lo, c.hi, olo, ohi)) continue;
            Deepest deepest;
            shapeDepth(c.shape, c.T, c.halfLength, o->getCollisionShape(), o->getWorldTransform(), deepest);
            keep(deepest, o, "Cosserat rod segment inside body");
        }
    }
    return best;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
