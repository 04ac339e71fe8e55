// The rod's bounding-sphere hierarchy: build once, refit every step.
#include "cgarods/rod/sphere_tree.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cgarods {

std::vector<SurfaceTriangle> surfaceTriangles(const TetMesh& mesh) {
    std::vector<SurfaceTriangle> out;
    for (const FaceNodes& f : boundaryFaces(mesh)) {
        if (mesh.order == ElementOrder::Linear) {
            out.push_back({f[0], f[1], f[2]});
        } else {  // corners a b c, midsides ab bc ca
            out.push_back({f[0], f[3], f[5]});
            out.push_back({f[3], f[1], f[4]});
            out.push_back({f[5], f[4], f[2]});
            out.push_back({f[3], f[4], f[5]});
        }
    }
    return out;
}

SphereTree::SphereTree(std::vector<SurfaceTriangle> triangles, const std::vector<cga::Vec3>& positions, int leafSize)
    : m_triangles(std::move(triangles)) {
    if (leafSize < 1) throw std::invalid_argument("SphereTree: leafSize must be >= 1");
    for (const SurfaceTriangle& t : m_triangles)
        for (int i : t)
            if (i < 0 || static_cast<size_t>(i) >= positions.size())
                throw std::invalid_argument("SphereTree: a triangle's node is out of range");
    if (m_triangles.empty()) return;
    std::vector<cga::Vec3> centroids(m_triangles.size());
    for (size_t k = 0; k < m_triangles.size(); ++k) {
        const SurfaceTriangle& t = m_triangles[k];
        centroids[k] = (1.0 / 3.0) * (positions[static_cast<size_t>(t[0])] + positions[static_cast<size_t>(t[1])] +
                                      positions[static_cast<size_t>(t[2])]);
    }
    std::vector<int> order(m_triangles.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
    m_nodes.reserve(2 * m_triangles.size());
    build(order, 0, static_cast<int>(order.size()), centroids, leafSize);
    std::vector<SurfaceTriangle> sorted(m_triangles.size());
    for (size_t k = 0; k < order.size(); ++k) sorted[k] = m_triangles[static_cast<size_t>(order[k])];
    m_triangles = std::move(sorted);
    for (const SurfaceTriangle& t : m_triangles) m_surfaceNodes.insert(m_surfaceNodes.end(), t.begin(), t.end());
    std::sort(m_surfaceNodes.begin(), m_surfaceNodes.end());
    m_surfaceNodes.erase(std::unique(m_surfaceNodes.begin(), m_surfaceNodes.end()), m_surfaceNodes.end());
    refit(positions, 0.0);
}

// Preorder: a node's children come after it, so refitting in reverse order is bottom-up.
int SphereTree::build(std::vector<int>& order, int begin, int end, const std::vector<cga::Vec3>& centroids,
                      int leafSize) {
    const int index = static_cast<int>(m_nodes.size());
    m_nodes.emplace_back();
    if (end - begin <= leafSize) {
        m_nodes[static_cast<size_t>(index)].first = begin;
        m_nodes[static_cast<size_t>(index)].count = end - begin;
        return index;
    }
    cga::Vec3 lo = centroids[static_cast<size_t>(order[static_cast<size_t>(begin)])], hi = lo;
    for (int k = begin; k < end; ++k) {
        const cga::Vec3& c = centroids[static_cast<size_t>(order[static_cast<size_t>(k)])];
        lo = {std::min(lo.x, c.x), std::min(lo.y, c.y), std::min(lo.z, c.z)};
        hi = {std::max(hi.x, c.x), std::max(hi.y, c.y), std::max(hi.z, c.z)};
    }
    const cga::Vec3 extent = hi - lo;
    const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : extent.y >= extent.z ? 1 : 2;
    auto key = [&](int t) {
        const cga::Vec3& c = centroids[static_cast<size_t>(t)];
        return axis == 0 ? c.x : axis == 1 ? c.y : c.z;
    };
    const int mid = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                     [&](int a, int b) { return key(a) < key(b) || (key(a) == key(b) && a < b); });
    const int left = build(order, begin, mid, centroids, leafSize);
    const int right = build(order, mid, end, centroids, leafSize);
    m_nodes[static_cast<size_t>(index)].left = left;
    m_nodes[static_cast<size_t>(index)].right = right;
    return index;
}

void SphereTree::refit(const std::vector<cga::Vec3>& positions, double padding) {
    if (!(padding >= 0) || !std::isfinite(padding)) throw std::invalid_argument("SphereTree::refit: padding must be >= 0");
    for (size_t k = m_nodes.size(); k-- > 0;) {
        Node& n = m_nodes[k];
        if (n.leaf()) {
            cga::Vec3 c{0, 0, 0};
            for (int t = n.first; t < n.first + n.count; ++t)
                for (int i : m_triangles[static_cast<size_t>(t)]) c = c + positions[static_cast<size_t>(i)];
            c = (1.0 / (3.0 * n.count)) * c;
            double r2 = 0;
            for (int t = n.first; t < n.first + n.count; ++t)
                for (int i : m_triangles[static_cast<size_t>(t)]) {
                    const cga::Vec3 d = positions[static_cast<size_t>(i)] - c;
                    r2 = std::max(r2, cga::dot(d, d));
                }
            n.centre = c;
            n.radius = std::sqrt(r2) + padding;
        } else {  // the smallest sphere around both children's spheres
            const Node& a = m_nodes[static_cast<size_t>(n.left)];
            const Node& b = m_nodes[static_cast<size_t>(n.right)];
            const cga::Vec3 d = b.centre - a.centre;
            const double dist = cga::norm(d);
            if (dist + b.radius <= a.radius) {
                n.centre = a.centre, n.radius = a.radius;
            } else if (dist + a.radius <= b.radius) {
                n.centre = b.centre, n.radius = b.radius;
            } else {
                n.radius = 0.5 * (dist + a.radius + b.radius);
                n.centre = a.centre + ((n.radius - a.radius) / dist) * d;
            }
        }
        n.sphere = cga::sphere(n.centre, n.radius);
    }
}

void SphereTree::nodesTouchingBox(const cga::Vec3& lo, const cga::Vec3& hi, double radius,
                                  const std::vector<cga::Vec3>& positions, std::vector<int>& out) const {
    out.clear();
    if (m_mark.size() < positions.size()) m_mark.assign(positions.size(), 0);
    ++m_markValue;
    query([&](const cga::Vec3& c, double r) { return sphereTouchesBox(c, r, lo, hi); },
          [&](const Node& leaf) {
              for (int t = leaf.first; t < leaf.first + leaf.count; ++t)
                  for (int i : m_triangles[static_cast<size_t>(t)]) {
                      int& mark = m_mark[static_cast<size_t>(i)];
                      if (mark == m_markValue) continue;
                      mark = m_markValue;
                      if (sphereTouchesBox(positions[static_cast<size_t>(i)], radius, lo, hi)) out.push_back(i);
                  }
          });
}

}  // namespace cgarods
