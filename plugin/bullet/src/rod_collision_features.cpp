// An object's features against a rod's surface triangles (RodSystem::collideInto's last pass): a
// box's or hull's corners that poke into the rod's surface press the triangle they are under, and
// a box's edges press where they cross a triangle's footprint; so do a triangle mesh's or a
// heightfield's vertices and edges. GJK's least separation of a flat triangle and the body may
// slide the triangle sideways off a corner instead, and gives one point per triangle where an
// edge lies across it (or, against a mesh triangle lying flat on it, an arbitrary one).
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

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
    // `sharp`: a polyhedron's corner or edge (a mesh's surface near a vertex is its own plane).
    void addContact(int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face, const btVector3& point,
                    bool sharp) {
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
        pc.sharp = sharp;
        for (size_t w = 0; w < 3; ++w) pc.weights[w] = std::clamp(double(bc.m_barycentricCoords[w]), 0.0, 1.0);
        const double sum = pc.weights[0] + pc.weights[1] + pc.weights[2];
        if (!(sum > 0)) return;
        for (double& w : pc.weights) w /= sum;
        pass.out.push_back(pc);
    }
};

// Whether a mesh feature can press a rod face: some mesh triangle at it lies across the face
// (its unit normal within 75 degrees of the face's normal, either way: a mesh's winding is the
// app's), not along it. A curved sheet's vertex under a rod resting on it lies behind the rod's
// side faces but presses only its bottom. Null (a polyhedron's own corner or edge): always.
bool facing(const std::vector<btVector3>* normals, const btVector3& face) {
    if (!normals) return true;
    for (const btVector3& n : *normals)
        if (std::abs(double(n.dot(face))) > 0.25) return true;
    return false;
}

// A corner over a triangle's interior.
void cornerContact(FeatureProbe& probe, const btVector3& corner, const std::vector<btVector3>* normals = nullptr) {
    probe.forTrianglesNear(toVec3(corner), toVec3(corner),
                           [&](int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face) {
                               if (!facing(normals, face)) return;
                               btSubSimplexClosestResult bc;
                               probe.closest.closestPtPointTriangle(corner - face * face.dot(corner - x[0]), x[0], x[1], x[2], bc);
                               for (int k = 0; k < 3; ++k)
                                   if (!(bc.m_barycentricCoords[k] > btScalar(1e-6))) return;
                               probe.addContact(t, tri, x, face, corner, !normals);
                           });
}

// An edge where it crosses a triangle's footprint (its prism along the face normal): the points
// where it enters and leaves it (a fin's top edge across a coarse rod, a box's edge across it).
// The edge's own ends inside the footprint are corners. The height along an edge is linear, so its
// deepest point over the triangle is one of these two.
void edgeContact(FeatureProbe& probe, const btVector3& a, const btVector3& b, const std::vector<btVector3>* normals = nullptr) {
    const cga::Vec3 ca = toVec3(a), cb = toVec3(b);
    const cga::Vec3 lo{std::min(ca.x, cb.x), std::min(ca.y, cb.y), std::min(ca.z, cb.z)};
    const cga::Vec3 hi{std::max(ca.x, cb.x), std::max(ca.y, cb.y), std::max(ca.z, cb.z)};
    probe.forTrianglesNear(lo, hi, [&](int t, const SurfaceTriangle& tri, const btVector3* x, const btVector3& face) {
        if (!facing(normals, face)) return;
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
            if (tc > 1e-9 && tc < 1 - 1e-9) probe.addContact(t, tri, x, face, a + (b - a) * btScalar(tc), !normals);  // not an end
    });
}

// A concave shape's triangles (a triangle mesh's, a heightfield's) within a box of its own frame:
// each distinct vertex and each distinct edge once (neighbouring triangles share them), with the
// unit normals of the triangles at it (in the shape's frame).
class MeshFeatures : public btTriangleCallback {
public:
    std::vector<btVector3> vertices;
    std::vector<std::vector<btVector3>> vertexNormals;
    std::vector<std::pair<int, int>> edges;  // into vertices
    std::vector<std::vector<btVector3>> edgeNormals;
    void processTriangle(btVector3* triangle, int, int) override {
        btVector3 n = (triangle[1] - triangle[0]).cross(triangle[2] - triangle[0]);
        if (!(n.length2() > btScalar(0))) return;  // degenerate: no face to press with
        n.normalize();
        int index[3];
        for (int k = 0; k < 3; ++k) {
            index[k] = vertex(triangle[k]);
            vertexNormals[static_cast<size_t>(index[k])].push_back(n);
        }
        for (int k = 0; k < 3; ++k) {
            const std::pair<int, int> e{std::min(index[k], index[(k + 1) % 3]), std::max(index[k], index[(k + 1) % 3])};
            const auto [it, added] = m_edges.emplace(e, static_cast<int>(edges.size()));
            if (added) {
                edges.push_back(e);
                edgeNormals.emplace_back();
            }
            edgeNormals[static_cast<size_t>(it->second)].push_back(n);
        }
    }

private:
    int vertex(const btVector3& v) {
        const auto [it, added] = m_index.emplace(std::array<btScalar, 3>{v.x(), v.y(), v.z()}, static_cast<int>(vertices.size()));
        if (added) {
            vertices.push_back(v);
            vertexNormals.emplace_back();
        }
        return it->second;
    }
    std::map<std::array<btScalar, 3>, int> m_index;
    std::map<std::pair<int, int>, int> m_edges;
};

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
    for (int v = 0; v < poly->getNumVertices(); ++v) {
        btVector3 local;
        poly->getVertex(v, local);
        cornerContact(probe, T * local);
    }
    if (shape->getShapeType() != BOX_SHAPE_PROXYTYPE) return;
    for (int e = 0; e < poly->getNumEdges(); ++e) {
        btVector3 la, lb;
        poly->getEdge(e, la, lb);
        edgeContact(probe, T * la, T * lb);
    }
}

void RodSystem::collideMeshFeatures(const ObjectPass& pass, const btConcaveShape* shape, const btTransform& T) {
    // The rod's box, grown by the features' reach, in the shape's frame.
    FeatureProbe probe(pass);
    const btScalar reach = btScalar(probe.deepest + pass.ahead + pass.r);
    const btVector3 grow(reach, reach, reach), lo = pass.rod.aabbMin() - grow, hi = pass.rod.aabbMax() + grow;
    const btTransform toShape = T.inverse();
    btVector3 localLo(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT), localHi = -localLo;
    for (int k = 0; k < 8; ++k) {
        const btVector3 corner = toShape * btVector3(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
        localLo.setMin(corner);
        localHi.setMax(corner);
    }
    MeshFeatures features;
    shape->processAllTriangles(&features, localLo, localHi);
    auto toWorld = [&](std::vector<btVector3>& normals) {
        for (btVector3& n : normals) n = T.getBasis() * n;
        return &normals;
    };
    for (size_t v = 0; v < features.vertices.size(); ++v)
        cornerContact(probe, T * features.vertices[v], toWorld(features.vertexNormals[v]));
    for (size_t e = 0; e < features.edges.size(); ++e)
        edgeContact(probe, T * features.vertices[static_cast<size_t>(features.edges[e].first)],
                    T * features.vertices[static_cast<size_t>(features.edges[e].second)], toWorld(features.edgeNormals[e]));
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
