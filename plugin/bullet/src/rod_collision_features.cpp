// A polyhedron's features against a rod's surface triangles (RodSystem::collideInto's last pass):
// a box's or hull's corners that poke into the rod's surface press the triangle they are under,
// and a box's edges press where they cross a triangle's footprint. GJK's least separation of a
// flat triangle and the body may slide the triangle sideways off a corner instead, and gives one
// point per triangle where an edge lies across it.
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <algorithm>
#include <cmath>

#include "collision_pass.h"
#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

namespace {

// The triangles near a feature and the contacts it makes with them.
struct FeatureProbe {
    explicit FeatureProbe(const ObjectPass& p) : pass(p) {}
    const ObjectPass& pass;
    // Features are probed up to a tenth of the section (at least 2 mm) behind the face: an edge
    // or corner is found as it comes (the look-ahead), and a deep overlap (a rod spawned inside a
    // box) is the nodes' to resolve, where an edge through the rod's middle would push its faces
    // every way.
    double deepest = std::max(0.1 * pass.rod.section(), 2e-3);
    btVoronoiSimplexSolver closest;

    // f(t, tri, x, face) for each surface triangle whose leaf reaches into [lo, hi] grown by the
    // probe's reach: its index, nodes, corners and unit outward normal.
    template <class F>
    void forTrianglesNear(const cga::Vec3& lo, const cga::Vec3& hi, F&& f) {
        const SphereTree& tree = pass.rod.sphereTree();
        const Rod& state = pass.rod.rod();
        const cga::Vec3 reach{deepest + pass.ahead, deepest + pass.ahead, deepest + pass.ahead};
        tree.query([&](const cga::Vec3& centre, double radius) { return sphereTouchesBox(centre, radius, lo - reach, hi + reach); },
                   [&](const SphereTree::Node& leaf) {
                       for (int t = leaf.first; t < leaf.first + leaf.count; ++t) {
                           const SurfaceTriangle& tri = tree.triangles()[static_cast<size_t>(t)];
                           btVector3 x[3];
                           for (int k = 0; k < 3; ++k) x[k] = toBt(state.position(tri[static_cast<size_t>(k)]));
                           btVector3 face = (x[1] - x[0]).cross(x[2] - x[0]);
                           if (!(face.length2() > btScalar(0))) continue;
                           f(t, tri, x, face.normalized());
                       }
                   });
    }

    // A contact of the body's point over triangle t, pushing into its face, where the point comes
    // nearer than the triangle's nodes do (their gaps interpolated there: a box lying flat on
    // nodes is theirs), behind the face (inside the rod) or within the look-ahead in front.
    void addContact(int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face, const btVector3& point) {
        const double r = pass.r, ahead = pass.ahead;
        btSubSimplexClosestResult bc;
        closest.closestPtPointTriangle(point, x[0], x[1], x[2], bc);
        const double height = double(face.dot(point - x[0]));
        if (height > ahead + r || height < -deepest) return;
        double nodesGap = 0;
        for (size_t k = 0; k < 3; ++k)
            nodesGap += double(bc.m_barycentricCoords[k]) * std::min(ahead, pass.gaps[static_cast<size_t>(tri[k])]);
        if (!(height - r < nodesGap - 0.25 * r)) return;
        PendingContact pc{pass.object, tri[0], pass.toLocal * point, pass.toLocal.getBasis() * -face, nullptr, -1, -1};
        pc.triangle = t;
        for (size_t w = 0; w < 3; ++w) pc.weights[w] = std::clamp(double(bc.m_barycentricCoords[w]), 0.0, 1.0);
        const double sum = pc.weights[0] + pc.weights[1] + pc.weights[2];
        if (!(sum > 0)) return;
        for (double& w : pc.weights) w /= sum;
        pass.out.push_back(pc);
    }
};

// Each corner over a triangle's interior.
void cornerContacts(FeatureProbe& probe, const btPolyhedralConvexShape& poly, const btTransform& T) {
    for (int v = 0; v < poly.getNumVertices(); ++v) {
        btVector3 local;
        poly.getVertex(v, local);
        const btVector3 corner = T * local;
        probe.forTrianglesNear(toVec3(corner), toVec3(corner),
                               [&](int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face) {
                                   btSubSimplexClosestResult bc;
                                   probe.closest.closestPtPointTriangle(corner - face * face.dot(corner - x[0]), x[0], x[1],
                                                                        x[2], bc);
                                   for (int k = 0; k < 3; ++k)
                                       if (!(bc.m_barycentricCoords[k] > btScalar(1e-6))) return;
                                   probe.addContact(t, tri, x, face, corner);
                               });
    }
}

// A box's edges where they cross a triangle's footprint (its prism along the face normal): the
// points where an edge enters and leaves it (a fin's top edges across a coarse rod, a box's edge
// across it). The edge's own ends inside the footprint are the corners. The height along an edge
// is linear, so its deepest point over the triangle is one of these two.
void edgeContacts(FeatureProbe& probe, const btPolyhedralConvexShape& poly, const btTransform& T) {
    for (int e = 0; e < poly.getNumEdges(); ++e) {
        btVector3 la, lb;
        poly.getEdge(e, la, lb);
        const btVector3 a = T * la, b = T * lb;
        const cga::Vec3 ca = toVec3(a), cb = toVec3(b);
        const cga::Vec3 lo{std::min(ca.x, cb.x), std::min(ca.y, cb.y), std::min(ca.z, cb.z)};
        const cga::Vec3 hi{std::max(ca.x, cb.x), std::max(ca.y, cb.y), std::max(ca.z, cb.z)};
        probe.forTrianglesNear(lo, hi, [&](int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face) {
            // Clip the edge to the prism: inside every side plane of the triangle.
            double t0 = 0, t1 = 1;
            for (int k = 0; k < 3 && t0 <= t1; ++k) {
                const btVector3& p = x[k];
                const btVector3 inward = face.cross(x[(k + 1) % 3] - p);  // towards the inside
                const double da = double(inward.dot(a - p)), db = double(inward.dot(b - p));
                if (da < 0 && db < 0) t1 = -1;
                else if (da < 0) t0 = std::max(t0, da / (da - db));
                else if (db < 0) t1 = std::min(t1, da / (da - db));
            }
            if (!(t0 <= t1)) return;
            for (double tc : {t0, t1})
                if (tc > 1e-9 && tc < 1 - 1e-9) probe.addContact(t, tri, x, face, a + (b - a) * btScalar(tc));  // not an end
        });
    }
}

}  // namespace

void RodSystem::collideCorners(const ObjectPass& pass, const btCollisionShape* shape, const btTransform& T) {
    if (const auto* compound = dynamic_cast<const btCompoundShape*>(shape)) {
        for (int k = 0; k < compound->getNumChildShapes(); ++k)
            collideCorners(pass, compound->getChildShape(k), T * compound->getChildTransform(k));
        return;
    }
    const auto* poly = shape->getShapeType() == BOX_SHAPE_PROXYTYPE || shape->getShapeType() == CONVEX_HULL_SHAPE_PROXYTYPE
                           ? static_cast<const btPolyhedralConvexShape*>(shape)
                           : nullptr;
    if (!poly) return;
    FeatureProbe probe(pass);
    cornerContacts(probe, *poly, T);
    if (shape->getShapeType() == BOX_SHAPE_PROXYTYPE) edgeContacts(probe, *poly, T);
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
