// Penetration measured from the geometry (see cgarods/bullet/penetration.h): Bullet's GJK/EPA for convex
// shapes, the plane's distance, triangles for concave shapes, the generalized winding number for
// points inside a rod. Nothing here reads the rods' contacts.
#include "cgarods/bullet/penetration.h"

#include <BulletCollision/CollisionShapes/btHeightfieldTerrainShape.h>
#include <BulletCollision/CollisionShapes/btTriangleShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpa2.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "cgarods/bullet/cosserat_body.h"
#include "cgarods/bullet/rod_body.h"
#include "cgarods/bullet/rod_world.h"
#include "cgarods/rod/surface_geometry.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

// Whether p lies in the box [lo, hi].
bool inside(const btVector3& p, const btVector3& lo, const btVector3& hi) {
    return p.x() >= lo.x() && p.y() >= lo.y() && p.z() >= lo.z() && p.x() <= hi.x() && p.y() <= hi.y() &&
           p.z() <= hi.z();
}

btVector3 toBt(const cga::Vec3& x) { return btVector3(btScalar(x.x), btScalar(x.y), btScalar(x.z)); }
cga::Vec3 toVec(const btVector3& x) { return {double(x.x()), double(x.y()), double(x.z())}; }

// The rod's surface in the world: the shared geometry (cgarods/rod/surface_geometry.h) and its
// triangles in Bullet's vectors for GJK.
struct RodSurface {
    const RodBody* rod;
    RodSurfaceGeometry geometry;
    std::vector<std::array<btVector3, 3>> triangles;
    std::vector<btVector3> nodes;  // surface nodes
    btVector3 lo, hi;              // bounds of the surface nodes

    explicit RodSurface(const RodBody& r) : rod(&r), geometry(r.rod(), r.sphereTree()) {
        for (const WorldTriangle& t : geometry.triangles()) triangles.push_back({toBt(t[0]), toBt(t[1]), toBt(t[2])});
        for (const cga::Vec3& x : geometry.nodes()) nodes.push_back(toBt(x));
        lo = toBt(geometry.lo());
        hi = toBt(geometry.hi());
    }
    bool contains(const btVector3& p) const { return geometry.contains(toVec(p)); }
    double distance(const btVector3& p) const { return geometry.distance(toVec(p)); }
};

class Measure {
public:
    explicit Measure(Penetration& out) : m_out(out) {}

    void record(double depth, const RodBody& rod, const btCollisionObject* object, const btVector3& point, const char* kind) {
        if (!(depth > m_out.depth)) return;
        m_out.depth = depth;
        m_out.rod = &rod;
        m_out.object = object;
        m_out.point = point;
        m_out.kind = kind;
    }

    // A point of a body inside the rod: as deep as its distance to the rod's surface.
    void bodyPoint(const RodSurface& s, const btCollisionObject* object, const btVector3& p) {
        if (s.contains(p)) record(s.distance(p), *s.rod, object, p, "body inside rod");
    }

    void convex(const RodSurface& s, const btCollisionObject* object, const btConvexShape* shape, const btTransform& T) {
        btVector3 lo, hi;
        shape->getAabb(T, lo, hi);
        if (!overlaps(s, lo, hi)) return;
        btGjkEpaSolver2::sResults r;
        for (const btVector3& x : s.nodes) {
            if (!inside(x, lo, hi)) continue;
            const double d = double(btGjkEpaSolver2::SignedDistance(x, 0, shape, T, r));
            if (d < 0 && d > -BT_LARGE_FLOAT) record(-d, *s.rod, object, x, "rod node inside body");
        }
        btTransform identity = btTransform::getIdentity();
        for (const auto& t : s.triangles) {
            btVector3 tlo = t[0], thi = t[0];
            for (const btVector3& v : t) tlo.setMin(v), thi.setMax(v);
            if (!boxesOverlap(tlo, thi, lo, hi)) continue;
            btTriangleShape tri(t[0], t[1], t[2]);
            tri.setMargin(0);
            if (btGjkEpaSolver2::Penetration(&tri, identity, shape, T, T.getOrigin() - t[0], r))
                record(std::abs(double(r.distance)), *s.rod, object, r.witnesses[1], "rod surface across body");
        }
        if (const auto* poly = dynamic_cast<const btPolyhedralConvexShape*>(shape))
            for (int k = 0; k < poly->getNumVertices(); ++k) {
                btVector3 v;
                poly->getVertex(k, v);
                bodyPoint(s, object, T * v);
            }
    }

    void plane(const RodSurface& s, const btCollisionObject* object, const btStaticPlaneShape* shape, const btTransform& T) {
        const btVector3 n = T.getBasis() * shape->getPlaneNormal();
        const btScalar c = shape->getPlaneConstant() + n.dot(T.getOrigin());
        for (const btVector3& x : s.nodes) {
            const double d = double(n.dot(x) - c);
            if (d < 0) record(-d, *s.rod, object, x, "rod node inside body");
        }
    }

    // Meshes and heightfields: the triangles near the rod. A node behind its nearest triangle
    // (the triangle's winding, a heightfield's up axis) is inside; the triangles' vertices and
    // points along their edges inside the rod are the body inside the rod.
    void concave(const RodSurface& s, const btCollisionObject* object, const btConcaveShape* shape, const btTransform& T) {
        const btScalar reach = btScalar(std::max(0.05, double((s.hi - s.lo).length()) * 0.05));
        const btVector3 pad(reach, reach, reach);
        const btTransform toLocal = T.inverse();
        btVector3 llo(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT), lhi = -llo;
        for (int k = 0; k < 8; ++k) {
            const btVector3 corner((k & 1 ? s.hi : s.lo).x(), (k & 2 ? s.hi : s.lo).y(), (k & 4 ? s.hi : s.lo).z());
            const btVector3 local = toLocal * corner;
            llo.setMin(local), lhi.setMax(local);
        }
        int up = -1;
        if (const auto* hf = dynamic_cast<const btHeightfieldTerrainShape*>(shape)) up = hf->getUpAxis();
        struct Collect : btTriangleCallback {
            std::vector<std::array<btVector3, 3>> triangles;
            void processTriangle(btVector3* v, int, int) override { triangles.push_back({v[0], v[1], v[2]}); }
        } collect;
        shape->processAllTriangles(&collect, llo - pad, lhi + pad);
        if (collect.triangles.empty()) return;
        // In the world, outward by their winding (a heightfield's: up).
        std::vector<WorldTriangle> soup;
        for (auto& t : collect.triangles) {
            for (btVector3& v : t) v = T * v;
            if (up >= 0 && (t[1] - t[0]).cross(t[2] - t[0]).dot(T.getBasis().getColumn(up)) < 0) std::swap(t[1], t[2]);
            soup.push_back({toVec(t[0]), toVec(t[1]), toVec(t[2])});
        }
        for (const btVector3& x : s.nodes) {
            const double depth = depthBehind(toVec(x), soup, double(reach));
            if (depth > 0) record(depth, *s.rod, object, x, "rod node inside body");
        }
        const double spacing = std::max(1e-3, 0.25 * s.geometry.section());
        for (const WorldTriangle& t : soup)
            for (size_t e = 0; e < 3; ++e)
                forPointsAlong(t[e], t[(e + 1) % 3], spacing, true, [&](const cga::Vec3& p) { bodyPoint(s, object, toBt(p)); });
    }

    void shape(const RodSurface& s, const btCollisionObject* object, const btCollisionShape* shape, const btTransform& T) {
        if (const auto* compound = dynamic_cast<const btCompoundShape*>(shape)) {
            for (int k = 0; k < compound->getNumChildShapes(); ++k)
                this->shape(s, object, compound->getChildShape(k), T * compound->getChildTransform(k));
        } else if (shape->getShapeType() == STATIC_PLANE_PROXYTYPE) {
            plane(s, object, static_cast<const btStaticPlaneShape*>(shape), T);
        } else if (shape->isConvex()) {
            convex(s, object, static_cast<const btConvexShape*>(shape), T);
        } else if (shape->isConcave()) {
            concave(s, object, static_cast<const btConcaveShape*>(shape), T);
        }
    }

    // Surface nodes of rod a, and points along its surface edges (an edge crossing b's face
    // between nodes), inside rod b.
    void rods(const RodSurface& a, const RodSurface& b) {
        for (const btVector3& x : a.nodes)
            if (b.contains(x)) record(b.distance(x), *a.rod, b.rod, x, "rod inside rod");
        const double spacing = std::max(1e-3, 0.25 * std::min(a.geometry.section(), b.geometry.section()));
        for (const auto& [p, q] : a.geometry.edges()) {
            const btVector3 bp = toBt(p), bq = toBt(q);
            btVector3 elo = bp, ehi = bp;
            elo.setMin(bq), ehi.setMax(bq);
            if (!boxesOverlap(elo, ehi, b.lo, b.hi)) continue;
            forPointsAlong(p, q, spacing, false, [&](const cga::Vec3& x) {
                if (b.geometry.contains(x)) record(b.geometry.distance(x), *a.rod, b.rod, toBt(x), "rod inside rod");
            });
        }
    }

private:
    static bool boxesOverlap(const btVector3& alo, const btVector3& ahi, const btVector3& blo, const btVector3& bhi) {
        return alo.x() <= bhi.x() && alo.y() <= bhi.y() && alo.z() <= bhi.z() && blo.x() <= ahi.x() &&
               blo.y() <= ahi.y() && blo.z() <= ahi.z();
    }
    static bool overlaps(const RodSurface& s, const btVector3& lo, const btVector3& hi) {
        return boxesOverlap(s.lo, s.hi, lo, hi);
    }

    Penetration& m_out;
};

// Whether Bullet would pair the two objects at all (filter groups and masks, ignore lists,
// contact response).
bool mayCollide(const btCollisionObject& a, const btCollisionObject& b) {
    const btBroadphaseProxy* pa = a.getBroadphaseHandle();
    const btBroadphaseProxy* pb = b.getBroadphaseHandle();
    if (!pa || !pb) return false;
    if (!(pa->m_collisionFilterGroup & pb->m_collisionFilterMask) || !(pb->m_collisionFilterGroup & pa->m_collisionFilterMask))
        return false;
    if (!a.checkCollideWith(&b) || !b.checkCollideWith(&a)) return false;
    return a.hasContactResponse() && b.hasContactResponse();
}

void measureRod(const btCollisionWorld& world, const RodBody& rod, const RodSurface& s, Penetration& out) {
    Measure m(out);
    const btCollisionObjectArray& objects = world.getCollisionObjectArray();
    for (int k = 0; k < objects.size(); ++k) {
        const btCollisionObject* o = objects[k];
        if (o == &rod || !mayCollide(rod, *o)) continue;
        if (const RodBody* other = RodBody::upcast(o)) {
            const RodSurface so(*other);
            m.rods(s, so);
            continue;
        }
        m.shape(s, o, o->getCollisionShape(), o->getWorldTransform());
    }
}

// The least distance between two rods' surfaces (GJK between their triangles), m; 0 where they
// overlap. Triangle pairs farther apart than their bounds allow are skipped.
double gapBetween(const RodSurface& a, const RodSurface& b) {
    double best = INFINITY;
    btGjkEpaSolver2::sResults r;
    for (const auto& ta : a.triangles) {
        btVector3 alo = ta[0], ahi = ta[0];
        for (const btVector3& v : ta) alo.setMin(v), ahi.setMax(v);
        for (const auto& tb : b.triangles) {
            btVector3 blo = tb[0], bhi = tb[0];
            for (const btVector3& v : tb) blo.setMin(v), bhi.setMax(v);
            double apart = 0;  // the bounds' separation, a lower bound of the distance
            for (int k = 0; k < 3; ++k) apart = std::max({apart, double(blo[k] - ahi[k]), double(alo[k] - bhi[k])});
            if (apart >= best) continue;
            btTriangleShape sa(ta[0], ta[1], ta[2]), sb(tb[0], tb[1], tb[2]);
            sa.setMargin(0);
            sb.setMargin(0);
            const btTransform identity = btTransform::getIdentity();
            if (btGjkEpaSolver2::Distance(&sa, identity, &sb, identity, tb[0] - ta[0], r))
                best = std::min(best, double(r.distance));
            else
                best = 0;
        }
    }
    return best;
}

// The least surface distance of the rod to a shape (see surfaceGap).
double gapTo(const RodSurface& s, const btCollisionShape* shape, const btTransform& T) {
    double best = INFINITY;
    if (const auto* compound = dynamic_cast<const btCompoundShape*>(shape)) {
        for (int k = 0; k < compound->getNumChildShapes(); ++k)
            best = std::min(best, gapTo(s, compound->getChildShape(k), T * compound->getChildTransform(k)));
    } else if (shape->getShapeType() == STATIC_PLANE_PROXYTYPE) {
        const auto* plane = static_cast<const btStaticPlaneShape*>(shape);
        const btVector3 n = T.getBasis() * plane->getPlaneNormal();
        const btScalar c = plane->getPlaneConstant() + n.dot(T.getOrigin());
        for (const btVector3& x : s.nodes) best = std::min(best, double(n.dot(x) - c));
    } else if (shape->isConvex()) {
        const auto* convex = static_cast<const btConvexShape*>(shape);
        btGjkEpaSolver2::sResults r;
        for (const auto& t : s.triangles) {
            btTriangleShape tri(t[0], t[1], t[2]);
            tri.setMargin(0);
            // (GJK's distance is between the shapes without their margins; Bullet collides with them.)
            if (btGjkEpaSolver2::Distance(&tri, btTransform::getIdentity(), convex, T, T.getOrigin() - t[0], r))
                best = std::min(best, double(r.distance) - double(convex->getMargin()));
            else if (btGjkEpaSolver2::Penetration(&tri, btTransform::getIdentity(), convex, T, T.getOrigin() - t[0], r))
                best = std::min(best, -std::abs(double(r.distance)));
        }
    } else if (shape->isConcave()) {
        struct Collect : btTriangleCallback {
            std::vector<std::array<btVector3, 3>> triangles;
            void processTriangle(btVector3* v, int, int) override { triangles.push_back({v[0], v[1], v[2]}); }
        } collect;
        const btTransform toLocal = T.inverse();
        btVector3 lo(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT), hi = -lo;
        for (int k = 0; k < 8; ++k) {
            const btVector3 corner((k & 1 ? s.hi : s.lo).x(), (k & 2 ? s.hi : s.lo).y(), (k & 4 ? s.hi : s.lo).z());
            lo.setMin(toLocal * corner), hi.setMax(toLocal * corner);
        }
        const btVector3 pad(btScalar(0.05), btScalar(0.05), btScalar(0.05));
        static_cast<const btConcaveShape*>(shape)->processAllTriangles(&collect, lo - pad, hi + pad);
        btVoronoiSimplexSolver solver;
        btSubSimplexClosestResult r;
        for (const btVector3& x : s.nodes)
            for (const auto& t : collect.triangles) {
                solver.closestPtPointTriangle(x, T * t[0], T * t[1], T * t[2], r);
                best = std::min(best, double((x - r.m_closestPointOnSimplex).length()));
            }
    }
    return best;
}

}  // namespace

double surfaceGap(const RodBody& rod, const btCollisionObject& object) {
    if (const RodBody* other = RodBody::upcast(&object)) return gapBetween(RodSurface(rod), RodSurface(*other));
    return gapTo(RodSurface(rod), object.getCollisionShape(), object.getWorldTransform());
}

namespace {

const RodSystem* systemOf(const btCollisionWorld& world) {
    const auto* rw = dynamic_cast<const RodDynamicsWorld*>(&world);
    return rw ? &rw->rodSystem() : nullptr;
}

Penetration measureOne(const btCollisionWorld& world, const RodSystem* rods, const RodBody& rod) {
    Penetration out;
    if (rod.rod().failed()) return out;
    const RodSurface surface(rod);
    measureRod(world, rod, surface, out);
    if (rods)
        for (const RodObstacles* obstacles : rods->obstacles()) {
            const ObstacleOverlap o = obstacles->deepestOverlap(surface.geometry);
            if (!(o.depth > out.depth)) continue;
            out.depth = o.depth;
            out.rod = &rod;
            out.object = nullptr;
            out.obstacle = o.obstacle;
            out.point = btVector3(btScalar(o.point.x), btScalar(o.point.y), btScalar(o.point.z));
            out.kind = o.kind;
        }
    return out;
}

Penetration measureAll(const btCollisionWorld& world, const RodSystem* rods) {
    Penetration out;
    const btCollisionObjectArray& objects = world.getCollisionObjectArray();
    for (int k = 0; k < objects.size(); ++k)
        if (const RodBody* rod = RodBody::upcast(objects[k])) {
            const Penetration p = measureOne(world, rods, *rod);
            if (p.depth > out.depth) out = p;
        } else if (const CosseratBody* cable = CosseratBody::upcast(objects[k])) {
            const Penetration p = measurePenetration(world, *cable);
            if (p.depth > out.depth) out = p;
        }
    return out;
}

}  // namespace

Penetration measurePenetration(const btCollisionWorld& world, const RodBody& rod) {
    return measureOne(world, systemOf(world), rod);
}

Penetration measurePenetration(const btCollisionWorld& world) { return measureAll(world, systemOf(world)); }

Penetration measurePenetration(const btCollisionWorld& world, const RodSystem& rods) { return measureAll(world, &rods); }

Penetration measurePenetration(const btCollisionWorld& world, const RodSystem& rods, const RodBody& rod) {
    return measureOne(world, &rods, rod);
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
