// A bounding-sphere hierarchy of CGA spheres over a rod's surface (paper, section 4.2): the
// leaves bound a few surface triangles each, an inner sphere bounds its two children. Built once
// from the rest shape (the topology never changes); refit from the nodes' present positions in
// linear time, bottom-up. Overlap is tested by the CGA sphere inner product (eq. 19 for spheres):
// two spheres S1, S2 overlap when the distance of their surfaces from S1 . S2 is below a margin.
#pragma once

#include <array>
#include <vector>

#include "cga/elements.h"
#include "cgarods/rod/mesh.h"

namespace cgarods {

/// A surface triangle: three node indices, outward (right hand) normal.
using SurfaceTriangle = std::array<int, 3>;

/// Does the sphere (c, r) reach into the box [lo, hi]?
inline bool sphereTouchesBox(const cga::Vec3& c, double r, const cga::Vec3& lo, const cga::Vec3& hi) {
    const double dx = c.x - (c.x < lo.x ? lo.x : c.x > hi.x ? hi.x : c.x);
    const double dy = c.y - (c.y < lo.y ? lo.y : c.y > hi.y ? hi.y : c.y);
    const double dz = c.z - (c.z < lo.z ? lo.z : c.z > hi.z ? hi.z : c.z);
    return dx * dx + dy * dy + dz * dz <= r * r;
}

/// The surface triangles of a mesh: its boundary faces, each quadratic face split into four at
/// its midside nodes.
std::vector<SurfaceTriangle> surfaceTriangles(const TetMesh& mesh);

class SphereTree {
public:
    /// A tree node: its sphere, its children (inner) or its triangles (leaf: first, count).
    struct Node {
        cga::Sphere sphere;
        cga::Vec3 centre{0, 0, 0};
        double radius = 0;
        int left = -1, right = -1;  // inner nodes; both > this node's index
        int first = 0, count = 0;   // leaves: triangles [first, first + count) in triangles()
        bool leaf() const { return left < 0; }
    };

    SphereTree() = default;
    /// Builds over `triangles` with `positions` (top-down, median split of the triangles'
    /// centroids along the widest axis, at most `leafSize` triangles a leaf) and refits.
    SphereTree(std::vector<SurfaceTriangle> triangles, const std::vector<cga::Vec3>& positions, int leafSize = 2);

    /// Refits every sphere to `positions`, each leaf grown by `padding` (m, >= 0): O(nodes).
    void refit(const std::vector<cga::Vec3>& positions, double padding);

    bool empty() const { return m_nodes.empty(); }
    const Node& root() const { return m_nodes.front(); }
    const std::vector<Node>& nodes() const { return m_nodes; }
    /// The triangles in leaf order.
    const std::vector<SurfaceTriangle>& triangles() const { return m_triangles; }
    /// Every node that some triangle uses, sorted.
    const std::vector<int>& surfaceNodes() const { return m_surfaceNodes; }

    /// Calls leaf(node) for every leaf whose sphere `overlaps(centre, radius)` says may touch,
    /// descending only into inner spheres it accepts.
    template <class Overlaps, class Leaf>
    void query(const Overlaps& overlaps, const Leaf& leaf) const {
        if (m_nodes.empty()) return;
        int stack[64];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& n = m_nodes[static_cast<size_t>(stack[--top])];
            if (!overlaps(n.centre, n.radius)) continue;
            if (n.leaf()) {
                leaf(n);
            } else {
                stack[top++] = n.left;
                stack[top++] = n.right;
            }
        }
    }

    /// The surface nodes whose spheres of `radius` at `positions` reach into the box [lo, hi],
    /// found through the leaves that reach into it, each once, into `out` (cleared first). One
    /// query at a time per tree (it keeps a scratch mark per node).
    void nodesTouchingBox(const cga::Vec3& lo, const cga::Vec3& hi, double radius, const std::vector<cga::Vec3>& positions,
                          std::vector<int>& out) const;

    /// Are the spheres of nodes na and nb farther apart than `margin` (>= 0)? Their squared
    /// centre distance is r_a^2 + r_b^2 - 2 S_a . S_b (the CGA inner product of the normalised
    /// spheres, eq. 19), against (r_a + r_b + margin)^2 with the radii the nodes keep: no square
    /// root, as cga::signedDistance takes three (a quarter of two rods' collision in `many_rods`).
    static bool apart(const Node& na, const Node& nb, double margin) {
        const double reach = na.radius + nb.radius + margin;
        const double d2 = na.radius * na.radius + nb.radius * nb.radius - 2.0 * cga::kernels::sphereSphereInner(na.sphere, nb.sphere);
        return d2 > reach * reach;
    }

    /// Calls leafPair(na, nb) for every pair of leaves of `a` and `b` whose spheres are closer
    /// than `margin` (>= 0; CGA sphere-sphere distance: apart), descending the larger sphere
    /// first. With a == b (self-contact) each unordered pair comes once, a leaf with itself too.
    template <class LeafPair>
    static void queryPair(const SphereTree& a, const SphereTree& b, double margin, const LeafPair& leafPair) {
        if (a.empty() || b.empty()) return;
        const bool self = &a == &b;
        // Pairs to visit; the depth of a balanced tree bounds it (a pair pushes at most three).
        std::array<std::array<int, 2>, 256> stack;
        size_t top = 0;
        stack[top++] = {0, 0};
        while (top > 0) {
            const auto [ia, ib] = stack[--top];
            const Node& na = a.m_nodes[static_cast<size_t>(ia)];
            const Node& nb = b.m_nodes[static_cast<size_t>(ib)];
            if (apart(na, nb, margin)) continue;
            if (na.leaf() && nb.leaf()) {
                leafPair(na, nb);
            } else if (self && ia == ib) {
                stack[top++] = {na.left, na.left};
                stack[top++] = {na.left, na.right};
                stack[top++] = {na.right, na.right};
            } else if (nb.leaf() || (!na.leaf() && na.radius >= nb.radius)) {
                stack[top++] = {na.left, ib};
                stack[top++] = {na.right, ib};
            } else {
                stack[top++] = {ia, nb.left};
                stack[top++] = {ia, nb.right};
            }
        }
    }

private:
    int build(std::vector<int>& order, int begin, int end, const std::vector<cga::Vec3>& centroids, int leafSize);

    std::vector<Node> m_nodes;
    std::vector<SurfaceTriangle> m_triangles;
    std::vector<int> m_surfaceNodes;
    mutable std::vector<int> m_mark;  // per node, for nodesTouchingBox
    mutable int m_markValue = 0;
};

}  // namespace cgarods
