// Contacts between two rods, or a rod and itself (see rod_world.h): the two sphere trees descended
// together (leaf spheres compared by the CGA sphere-sphere distance), then, leaf against leaf,
// both ways:
//   - each surface node of one rod against each surface triangle of the other (the node inside
//     the other rod or within reach of its surface);
//   - each surface edge of one rod against each surface triangle of the other, face against
//     face: where an edge runs over a triangle between its own nodes (rods crossing, an edge or a
//     corner of one pressed into the other's face), the points where it enters and leaves the
//     triangle's prism. Nodes against triangles and edges against edges (here edges against the
//     prisms' walls, which are the other rod's edges) are the complete set of features two
//     triangle surfaces touch by (Bridson, Fedkiw, Anderson 2002).
// A contact is against the other rod's surface there, moving with it; the other rod takes the
// reaction on the same points (rod_couplings.cpp), so that both rods feel it.
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <utility>

#include "cgarods/bullet/rod_world.h"
#include "contact_rules.h"
#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

namespace {

// A node of one rod within reach of (or less than a quarter section inside) a triangle of the
// other.
struct NodeHit {
    int node, triangle;
    double gap;
    cga::Vec3 normal;
};

// A point of a surface edge of one rod over a triangle of the other: the edge is corners `edge`
// and `edge` + 1 of the edge rod's `triangle`, the point at `t` along it; `atNode` when that is
// the edge's end (the node's own contact covers it).
struct EdgeHit {
    int triangle, edge;
    double t;
    int face;
    std::array<double, 3> faceWeights;
    double gap;
    cga::Vec3 normal;
    bool atNode;
};

// The part [t0, t1] of the segment p0 + t (p1 - p0), t in [0, 1], inside the prism over
// triangle q along its unit normal n: the three walls through its edges, parallel to n. False
// when the segment misses the prism.
bool clipToPrism(const cga::Vec3& p0, const cga::Vec3& p1, const std::array<cga::Vec3, 3>& q, const cga::Vec3& n,
                 double& t0, double& t1) {
    t0 = 0;
    t1 = 1;
    for (size_t k = 0; k < 3; ++k) {
        const cga::Vec3 inward = cga::cross(n, q[(k + 1) % 3] - q[k]);  // towards the third corner
        const double f0 = cga::dot(inward, p0 - q[k]), f1 = cga::dot(inward, p1 - q[k]);
        if (f0 < 0 && f1 < 0) return false;
        if (f0 < 0)
            t0 = std::max(t0, f0 / (f0 - f1));
        else if (f1 < 0)
            t1 = std::min(t1, f0 / (f0 - f1));
    }
    return t0 <= t1;
}

// Barycentric weights of the projection of x on the plane of triangle q (normal n), clamped to
// the triangle (x is on or inside its prism, up to round-off).
std::array<double, 3> prismWeights(const cga::Vec3& x, const std::array<cga::Vec3, 3>& q, const cga::Vec3& n) {
    const double whole = cga::dot(n, cga::cross(q[1] - q[0], q[2] - q[0]));
    std::array<double, 3> w{};
    double sum = 0;
    for (size_t k = 0; k < 3; ++k) {
        w[k] = std::max(0.0, cga::dot(n, cga::cross(q[(k + 1) % 3] - x, q[(k + 2) % 3] - x)) / whole);
        sum += w[k];
    }
    for (double& v : w) v = sum > 0 ? v / sum : 1.0 / 3.0;
    return w;
}

// The rod's surface triangle t's corners and its unit outward normal; false when degenerate.
bool faceOf(const RodBody& rod, int t, std::array<cga::Vec3, 3>& q, cga::Vec3& n) {
    const SurfaceTriangle& tri = rod.sphereTree().triangles()[static_cast<size_t>(t)];
    for (size_t k = 0; k < 3; ++k) q[k] = rod.rod().position(tri[k]);
    n = cga::cross(q[1] - q[0], q[2] - q[0]);
    const double len = cga::norm(n);
    if (!(len > 0)) return false;
    n = (1.0 / len) * n;
    return true;
}

// Every surface triangle of a rod as faceOf gives it, found once per detection: a leaf pair
// reads each triangle's face many times (every edge and node of the other leaf).
struct Face {
    std::array<cga::Vec3, 3> q;
    cga::Vec3 n;
    bool ok;
};
std::vector<Face> facesOf(const RodBody& rod) {
    std::vector<Face> faces(rod.sphereTree().triangles().size());
    for (size_t t = 0; t < faces.size(); ++t) faces[t].ok = faceOf(rod, static_cast<int>(t), faces[t].q, faces[t].n);
    return faces;
}

// Is the point x farther than `reach` from every point of leaf's sphere? (Then from every
// triangle in it: a cheap test before the triangles, exact in what it skips.)
bool beyondLeaf(const cga::Vec3& x, const SphereTree::Node& leaf, double reach) {
    const cga::Vec3 d = x - leaf.centre;
    const double r = leaf.radius + reach;
    return cga::dot(d, d) > r * r;
}

// The same for every point of the segment p0 p1.
bool segmentBeyondLeaf(const cga::Vec3& p0, const cga::Vec3& p1, const SphereTree::Node& leaf, double reach) {
    const cga::Vec3 e = p1 - p0;
    const double e2 = cga::dot(e, e);
    const double t = e2 > 0 ? std::clamp(cga::dot(leaf.centre - p0, e) / e2, 0.0, 1.0) : 0.0;
    return beyondLeaf(p0 + t * e, leaf, reach);
}

// One leaf pair, one way: what of `nodesRod`'s leaf touches `trisRod`'s leaf.
struct LeafPass {
    const RodBody& nodesRod;
    const RodBody& trisRod;
    const std::vector<Face>& faces;  // trisRod's
    bool self;
    double ahead, behindLimit, exclusion2;

    // Whether, on a rod against itself, triangle `tri` is too near node i at rest to collide.
    bool excluded(int i, const SurfaceTriangle& tri) const {
        if (!self) return false;
        for (int j : tri) {
            const cga::Vec3 d = nodesRod.rod().restPosition(i) - nodesRod.rod().restPosition(j);
            if (cga::dot(d, d) < exclusion2) return true;
        }
        return false;
    }

    // Node i of nodesRod against trisRod's leaf; each (node, leaf) once (nodesAgainstLeaves): a
    // node is a corner of several triangles and so of several leaves, whose pairs with the leaf
    // would each find the same hits.
    void node(int i, const SphereTree::Node& trisLeaf, std::vector<NodeHit>& out) const {
        const SphereTree& tt = trisRod.sphereTree();
        // Skipped without a closest point, exactly where the test below would drop the node: the
        // closest point of a triangle is at least as far as its plane.
        const double reach = ahead + nodesRod.contactRadius(), slack = 1e-9;
        const cga::Vec3& x = nodesRod.rod().position(i);
        if (beyondLeaf(x, trisLeaf, std::max(reach, behindLimit) + slack)) return;
        for (int t = trisLeaf.first; t < trisLeaf.first + trisLeaf.count; ++t) {
            const SurfaceTriangle& tri = tt.triangles()[static_cast<size_t>(t)];
            const Face& face = faces[static_cast<size_t>(t)];
            if (face.ok) {
                const double height = cga::dot(face.n, x - face.q[0]);
                if (height > reach + slack || height < -behindLimit - slack) continue;
            }
            if (excluded(i, tri)) continue;
            const SurfacePoint sp = closestOnTriangle(trisRod.rod(), tri, x);
            // Behind a triangle a node is inside the other rod or beside it (at an edge of a
            // section, which the other faces tell apart): only a node that projects into the
            // triangle's interior and is less than a quarter of the other rod's section deep
            // counts as inside.
            if (sp.distance < 0 &&
                (sp.distance < -behindLimit || !(std::min({sp.weights[0], sp.weights[1], sp.weights[2]}) > 1e-9)))
                continue;
            const double gap = sp.distance - nodesRod.contactRadius();
            if (gap < ahead) out.push_back({i, t, gap, sp.normal});
        }
    }

    // Every node of each leaf pair's nodes leaf against its triangles leaf, each (node, leaf)
    // once: the pairs grouped by triangles leaf, the nodes marked per group.
    void nodesAgainstLeaves(std::vector<std::pair<const SphereTree::Node*, const SphereTree::Node*>>& pairs,
                            std::vector<NodeHit>& out) const {
        std::sort(pairs.begin(), pairs.end(), [](const auto& x, const auto& y) {
            return std::less<const SphereTree::Node*>()(x.second, y.second) ||
                   (x.second == y.second && std::less<const SphereTree::Node*>()(x.first, y.first));
        });
        const SphereTree& nt = nodesRod.sphereTree();
        std::vector<const SphereTree::Node*> seenFor(static_cast<size_t>(nodesRod.rod().nodeCount()), nullptr);
        for (const auto& [nodesLeaf, trisLeaf] : pairs)
            for (int s = nodesLeaf->first; s < nodesLeaf->first + nodesLeaf->count; ++s)
                for (int i : nt.triangles()[static_cast<size_t>(s)]) {
                    if (seenFor[static_cast<size_t>(i)] == trisLeaf) continue;
                    seenFor[static_cast<size_t>(i)] = trisLeaf;
                    node(i, *trisLeaf, out);
                }
    }

    // Each surface edge once (from the triangle where it runs from the lower node to the higher:
    // the other triangle on it runs the other way).
    void edges(const SphereTree::Node& edgesLeaf, const SphereTree::Node& trisLeaf, std::vector<EdgeHit>& out) const {
        const SphereTree& et = nodesRod.sphereTree();
        // An edge's point counts only over a triangle, within reach above it or behindLimit
        // below: so within that of the leaf's sphere.
        const double above = ahead + nodesRod.contactRadius();
        const double reach = std::max(above, behindLimit) + 1e-9;
        for (int s = edgesLeaf.first; s < edgesLeaf.first + edgesLeaf.count; ++s) {
            const SurfaceTriangle& edgeTri = et.triangles()[static_cast<size_t>(s)];
            for (int e = 0; e < 3; ++e) {
                const int i = edgeTri[static_cast<size_t>(e)], j = edgeTri[static_cast<size_t>((e + 1) % 3)];
                if (i > j) continue;
                const cga::Vec3 &p0 = nodesRod.rod().position(i), &p1 = nodesRod.rod().position(j);
                if (segmentBeyondLeaf(p0, p1, trisLeaf, reach)) continue;
                for (int t = trisLeaf.first; t < trisLeaf.first + trisLeaf.count; ++t) {
                    const SurfaceTriangle& tri = trisRod.sphereTree().triangles()[static_cast<size_t>(t)];
                    const Face& face = faces[static_cast<size_t>(t)];
                    if (!face.ok) continue;
                    const std::array<cga::Vec3, 3>& q = face.q;
                    const cga::Vec3& n = face.n;
                    // Both ends beyond reach above the plane, or both too deep below it: so is
                    // every point between them, which the test below would drop (slack for the
                    // round-off of the interpolated point).
                    const double h0 = cga::dot(n, p0 - q[0]), h1 = cga::dot(n, p1 - q[0]);
                    if (std::min(h0, h1) > above + 1e-9 || std::max(h0, h1) < -behindLimit - 1e-9) continue;
                    if (excluded(i, tri) || excluded(j, tri)) continue;
                    double t0, t1;
                    if (!clipToPrism(p0, p1, q, n, t0, t1)) continue;
                    for (const double at : {t0, t1}) {
                        const cga::Vec3 x = p0 + at * (p1 - p0);
                        const double height = cga::dot(n, x - q[0]);
                        const double gap = height - nodesRod.contactRadius();
                        if (height < -behindLimit || !(gap < ahead)) continue;
                        const bool atNode = at < 1e-6 || at > 1 - 1e-6;
                        out.push_back({s, e, at, t, prismWeights(x, q, n), gap, n, atNode});
                        if (t1 - t0 < 1e-9) break;
                    }
                }
            }
        }
    }
};

// Per node: the nearest triangle of each distinct normal (neighbouring triangles report the same
// face or edge), at most four.
void keepNodeHits(std::vector<NodeHit>& h, std::vector<NodeHit>& kept) {
    std::sort(h.begin(), h.end(), [](const NodeHit& x, const NodeHit& y) {
        return x.node < y.node || (x.node == y.node && (x.gap < y.gap || (x.gap == y.gap && x.triangle < y.triangle)));
    });
    size_t begin = 0;
    while (begin < h.size()) {
        size_t end = begin;
        while (end < h.size() && h[end].node == h[begin].node) ++end;
        const size_t first = kept.size();
        for (size_t k = begin; k < end && kept.size() - first < 4; ++k) {
            bool same = false;
            for (size_t m = first; m < kept.size(); ++m) same = same || cga::dot(kept[m].normal, h[k].normal) > 0.95;
            if (!same) kept.push_back(h[k]);
        }
        begin = end;
    }
}

// Edge points that the edge's own nodes cover: an edge point is kept only where it comes nearer
// the face than its nodes do (their gaps, at most the look-ahead, interpolated there) by more than
// a quarter of the skin, as a body's corner or edge is against a rod (rod_collision_features.cpp):
// a rod lying flat on another is its nodes', an edge across the other's face between nodes is
// its own. (Without this every edge of a resting face pressed too: twice the rod steps.)
void dropCoveredEdgeHits(std::vector<EdgeHit>& edges, const std::vector<NodeHit>& nodes, const RodBody& edgeRod, double ahead) {
    if (edges.empty()) return;
    std::vector<double> gaps(static_cast<size_t>(edgeRod.rod().nodeCount()), ahead);
    for (const NodeHit& h : nodes) gaps[static_cast<size_t>(h.node)] = std::min(gaps[static_cast<size_t>(h.node)], h.gap);
    const double tolerance = 0.25 * edgeRod.contactRadius();
    const auto& triangles = edgeRod.sphereTree().triangles();
    edges.erase(std::remove_if(edges.begin(), edges.end(),
                               [&](const EdgeHit& h) {
                                   const SurfaceTriangle& tri = triangles[static_cast<size_t>(h.triangle)];
                                   const double g0 = gaps[static_cast<size_t>(tri[static_cast<size_t>(h.edge)])];
                                   const double g1 = gaps[static_cast<size_t>(tri[static_cast<size_t>((h.edge + 1) % 3)])];
                                   return !(h.gap < (1 - h.t) * g0 + h.t * g1 - tolerance);
                               }),
                edges.end());
}

// Per edge and distinct face normal (a face is several coplanar triangles, whose shared walls
// the edge crosses too): where the edge enters the face and where it leaves it, unless that is
// its node. At most four normals an edge.
void keepEdgeHits(std::vector<EdgeHit>& h, std::vector<EdgeHit>& kept) {
    std::sort(h.begin(), h.end(), [](const EdgeHit& x, const EdgeHit& y) {
        return x.triangle < y.triangle || (x.triangle == y.triangle && (x.edge < y.edge || (x.edge == y.edge && x.t < y.t)));
    });
    size_t begin = 0;
    while (begin < h.size()) {
        size_t end = begin;
        while (end < h.size() && h[end].triangle == h[begin].triangle && h[end].edge == h[begin].edge) ++end;
        std::array<cga::Vec3, 4> normals;
        size_t clusters = 0;
        for (size_t k = begin; k < end; ++k) {  // sorted by t: each normal's first is its entry
            bool seen = false;
            for (size_t m = 0; m < clusters; ++m) seen = seen || cga::dot(normals[m], h[k].normal) > 0.95;
            if (seen || clusters == normals.size()) continue;
            normals[clusters++] = h[k].normal;
            size_t last = k;
            for (size_t m = k + 1; m < end; ++m)
                if (cga::dot(h[m].normal, h[k].normal) > 0.95) last = m;
            if (!h[k].atNode) kept.push_back(h[k]);
            if (last != k && !h[last].atNode && h[last].t - h[k].t > 1e-9) kept.push_back(h[last]);
        }
        begin = end;
    }
}

}  // namespace

namespace detail {

EdgeCrossing edgeCrossing(const RodBody& rod, const PendingContact& p) {
    const RodBody& edgeRod = p.edgeOnOther ? *p.otherRod : rod;
    const RodBody& faceRod = p.edgeOnOther ? rod : *p.otherRod;
    const int edgeTriangle = p.edgeOnOther ? p.otherTriangle : p.triangle;
    const int faceTriangle = p.edgeOnOther ? p.triangle : p.otherTriangle;
    const std::array<double, 3>& edgeWeights = p.edgeOnOther ? p.otherWeights : p.weights;
    const std::array<double, 3>& faceWeights = p.edgeOnOther ? p.weights : p.otherWeights;
    auto at = [](const RodBody& r, int t, const std::array<double, 3>& w) {
        const SurfaceTriangle& tri = r.sphereTree().triangles()[static_cast<size_t>(t)];
        cga::Vec3 x{0, 0, 0};
        for (size_t k = 0; k < 3; ++k) x = x + w[k] * r.rod().position(tri[k]);
        return x;
    };
    EdgeCrossing c;
    c.onEdge = at(edgeRod, edgeTriangle, edgeWeights);
    c.onFace = at(faceRod, faceTriangle, faceWeights);
    std::array<cga::Vec3, 3> q;
    if (!faceOf(faceRod, faceTriangle, q, c.normal)) c.normal = cga::Vec3{0, 0, 1};
    c.height = cga::dot(c.normal, c.onEdge - c.onFace);
    return c;
}

}  // namespace detail

void RodSystem::collideRods(RodBody& a, RodBody& b, const btDispatcherInfo& info) {
    // As collide(): the pair's contacts of an earlier detection in the same substep are replaced.
    auto& pa = m_cache->of(a).pending;
    auto& pb = m_cache->of(b).pending;
    if (&a != &b) {
        if (!m_cache->of(a).firstDetection(&b))
            pa.erase(std::remove_if(pa.begin(), pa.end(), [&](const PendingContact& p) { return p.otherRod == &b; }), pa.end());
        if (!m_cache->of(b).firstDetection(&a))
            pb.erase(std::remove_if(pb.begin(), pb.end(), [&](const PendingContact& p) { return p.otherRod == &a; }), pb.end());
    }
    collideRodsInto(a, b, info, pa, pb);
}

void RodSystem::collideRodsInto(RodBody& a, RodBody& b, const btDispatcherInfo& info, std::vector<PendingContact>& outA,
                                std::vector<PendingContact>& outB) {
    BT_PROFILE("cgarods: rod-rod collision");
    const double ahead = lookahead(a, &b, info.m_timeStep);
    const bool self = &a == &b;
    const double exclusion2 = a.selfContactExclusion() * a.selfContactExclusion();
    // Side 0: a's nodes and edges against b's triangles; side 1: b's against a's.
    const std::vector<Face> facesA = facesOf(a);
    const std::vector<Face> facesB = self ? std::vector<Face>{} : facesOf(b);
    const std::vector<Face>& onB = self ? facesA : facesB;
    const LeafPass pass[2] = {{a, b, onB, self, ahead, 0.25 * b.section(), exclusion2},
                              {b, a, facesA, self, ahead, 0.25 * a.section(), exclusion2}};
    std::vector<NodeHit> nodeHits[2];
    std::vector<EdgeHit> edgeHits[2];
    // Per side, (nodes leaf, triangles leaf) pairs: the nodes after the descent, each once a leaf.
    std::vector<std::pair<const SphereTree::Node*, const SphereTree::Node*>> leafPairs[2];
    SphereTree::queryPair(a.sphereTree(), b.sphereTree(), ahead, [&](const SphereTree::Node& la, const SphereTree::Node& lb) {
        leafPairs[0].push_back({&la, &lb});
        pass[0].edges(la, lb, edgeHits[0]);
        // On a rod against itself each unordered leaf pair comes once: both ways into side 0.
        const int side = self ? 0 : 1;
        if (self && &la == &lb) return;
        leafPairs[side].push_back({&lb, &la});
        pass[side].edges(lb, la, edgeHits[side]);
    });
    for (int side = 0; side < (self ? 1 : 2); ++side) pass[side].nodesAgainstLeaves(leafPairs[side], nodeHits[side]);
    RodBody* rods[2] = {&a, &b};
    std::vector<PendingContact>* outs[2] = {&outA, &outB};
    const btVector3 zero(0, 0, 0);
    for (int side = 0; side < (self ? 1 : 2); ++side) {
        RodBody& mine = *rods[side];
        RodBody& other = *rods[1 - side];
        std::vector<NodeHit> nodes;
        keepNodeHits(nodeHits[side], nodes);
        for (const NodeHit& h : nodes) {
            outs[side]->push_back({&other, h.node, zero, zero, &other, h.triangle, -1});
            // Its reaction on the triangle, so that both rods feel the contact.
            PendingContact reaction{&mine, other.sphereTree().triangles()[static_cast<size_t>(h.triangle)][0], zero, zero,
                                    &mine, h.triangle, h.node};
            reaction.triangle = h.triangle;
            outs[1 - side]->push_back(reaction);
        }
        std::vector<EdgeHit> edges;
        dropCoveredEdgeHits(edgeHits[side], nodeHits[side], mine, ahead);
        keepEdgeHits(edgeHits[side], edges);
        for (const EdgeHit& h : edges) {
            const SurfaceTriangle& edgeTri = mine.sphereTree().triangles()[static_cast<size_t>(h.triangle)];
            const SurfaceTriangle& faceTri = other.sphereTree().triangles()[static_cast<size_t>(h.face)];
            std::array<double, 3> edgeWeights{0, 0, 0};
            edgeWeights[static_cast<size_t>(h.edge)] = 1 - h.t;
            edgeWeights[static_cast<size_t>((h.edge + 1) % 3)] = h.t;
            PendingContact onEdge{&other, edgeTri[0], zero, zero, &other, h.face, -1};
            onEdge.triangle = h.triangle;
            onEdge.weights = edgeWeights;
            onEdge.edgeCrossing = true;
            onEdge.otherWeights = h.faceWeights;
            outs[side]->push_back(onEdge);
            PendingContact onFace{&mine, faceTri[0], zero, zero, &mine, h.triangle, -1};
            onFace.triangle = h.face;
            onFace.weights = h.faceWeights;
            onFace.edgeCrossing = onFace.edgeOnOther = true;
            onFace.otherWeights = edgeWeights;
            outs[1 - side]->push_back(onFace);
        }
    }
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
