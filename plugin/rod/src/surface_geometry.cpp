// A rod's surface in the world for the penetration measures (cgarods/rod/surface_geometry.h).
#include "cgarods/rod/surface_geometry.h"

#include <algorithm>
#include <cmath>

#include "cga/elements.h"
#include "cgarods/rod/rod.h"

namespace cgarods {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

cga::Vec3 nearestOnTriangle(const cga::Vec3& p, const WorldTriangle& t) {
    using cga::dot;
    const cga::Vec3 &a = t[0], &b = t[1], &c = t[2];
    const cga::Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const cga::Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
    const cga::Vec3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
    const double sum = va + vb + vc;
    if (!(std::abs(sum) > 0)) return a;  // degenerate: a point of it
    return a + (vb / sum) * ab + (vc / sum) * ac;
}

double depthBehind(const cga::Vec3& x, const std::vector<WorldTriangle>& soup, double reach) {
    std::vector<double> dists(soup.size());
    double best = INFINITY;
    for (size_t k = 0; k < soup.size(); ++k) {
        dists[k] = cga::norm(x - nearestOnTriangle(x, soup[k]));
        best = std::min(best, dists[k]);
    }
    if (!(best < reach)) return 0;
    const double tie = best + std::max(1e-6, 1e-4 * best);
    for (size_t k = 0; k < soup.size(); ++k) {
        if (dists[k] > tie) continue;
        const WorldTriangle& t = soup[k];
        const cga::Vec3 n = cga::cross(t[1] - t[0], t[2] - t[0]);
        if (!(cga::dot(x - nearestOnTriangle(x, t), n) < 0)) return 0;
    }
    return best;
}

RodSurfaceGeometry::RodSurfaceGeometry(const Rod& rod, const SphereTree& tree) {
    m_lo = {INFINITY, INFINITY, INFINITY};
    m_hi = {-INFINITY, -INFINITY, -INFINITY};
    for (const SurfaceTriangle& t : tree.triangles()) {
        m_triangles.push_back({rod.position(t[0]), rod.position(t[1]), rod.position(t[2])});
        // A closed surface's edge runs one way in each of its two triangles.
        for (size_t k = 0; k < 3; ++k)
            if (t[k] < t[(k + 1) % 3]) m_edges.push_back({m_triangles.back()[k], m_triangles.back()[(k + 1) % 3]});
    }
    for (int i : tree.surfaceNodes()) {
        const cga::Vec3& x = rod.position(i);
        m_nodes.push_back(x);
        m_lo = {std::min(m_lo.x, x.x), std::min(m_lo.y, x.y), std::min(m_lo.z, x.z)};
        m_hi = {std::max(m_hi.x, x.x), std::max(m_hi.y, x.y), std::max(m_hi.z, x.z)};
    }
}

bool RodSurfaceGeometry::inBounds(const cga::Vec3& p) const {
    return p.x >= m_lo.x && p.y >= m_lo.y && p.z >= m_lo.z && p.x <= m_hi.x && p.y <= m_hi.y && p.z <= m_hi.z;
}

bool RodSurfaceGeometry::contains(const cga::Vec3& p) const {
    if (!inBounds(p)) return false;
    double w = 0;
    for (const WorldTriangle& t : m_triangles) {
        const cga::Vec3 a = t[0] - p, b = t[1] - p, c = t[2] - p;
        const double la = cga::norm(a), lb = cga::norm(b), lc = cga::norm(c);
        const double num = cga::dot(a, cga::cross(b, c));
        const double den = la * lb * lc + cga::dot(a, b) * lc + cga::dot(b, c) * la + cga::dot(c, a) * lb;
        w += 2.0 * std::atan2(num, den);
    }
    return std::abs(w / (4 * kPi)) > 0.5;
}

double RodSurfaceGeometry::distance(const cga::Vec3& p) const {
    double best = INFINITY;
    for (const WorldTriangle& t : m_triangles) best = std::min(best, cga::norm(p - nearestOnTriangle(p, t)));
    return best;
}

double RodSurfaceGeometry::section() const {
    return std::min({m_hi.x - m_lo.x, m_hi.y - m_lo.y, m_hi.z - m_lo.z});
}

}  // namespace cgarods
