// A rod's closed surface as it is now, for measuring overlaps from the geometry alone (Bullet's
// measurePenetration, FclEnvironment::penetration): whether a point is inside it and how far it
// is from it, whether a point lies behind a mesh's nearest face, and points along edges. It does
// not read any contact. Plain vector geometry, shared by both back-ends: the measure is the
// user's check on the CGA contacts, so it uses none of their code.
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include "cga/types.h"
#include "cgarods/rod/sphere_tree.h"

namespace cgarods {

class Rod;

/// A triangle in the world, its corners counter-clockwise about its outward normal.
using WorldTriangle = std::array<cga::Vec3, 3>;

/// The point of triangle t nearest to p (Ericson, Real-Time Collision Detection, 5.1.5).
cga::Vec3 nearestOnTriangle(const cga::Vec3& p, const WorldTriangle& t);

/// How deep x lies behind a triangle soup (a mesh's or heightfield's triangles near it, outward
/// by their winding): its distance to the soup when x is behind every triangle at that nearest
/// distance (beside a fin's top edge x is behind the top face but in front of the side face), 0
/// when it is in front or not within `reach`.
double depthBehind(const cga::Vec3& x, const std::vector<WorldTriangle>& soup, double reach);

/// Points along segment [a, b] at most `spacing` apart: a itself when `withStart`, never b (the
/// next edge's start, or a node measured on its own). At most 1000 a segment.
template <class F>
void forPointsAlong(const cga::Vec3& a, const cga::Vec3& b, double spacing, bool withStart, F&& f);

/// A rod's surface where its nodes are now.
class RodSurfaceGeometry {
public:
    RodSurfaceGeometry(const Rod& rod, const SphereTree& tree);

    const std::vector<WorldTriangle>& triangles() const { return m_triangles; }
    const std::vector<cga::Vec3>& nodes() const { return m_nodes; }  ///< the surface nodes
    /// Each surface edge once.
    const std::vector<std::array<cga::Vec3, 2>>& edges() const { return m_edges; }
    const cga::Vec3& lo() const { return m_lo; }  ///< bounds of the surface nodes
    const cga::Vec3& hi() const { return m_hi; }
    bool inBounds(const cga::Vec3& p) const;
    /// Inside the closed surface: its generalized winding number (Jacobson et al. 2013; solid
    /// angles by Van Oosterom and Strackee) is +-1 inside, 0 outside, whichever way it turns.
    bool contains(const cga::Vec3& p) const;
    /// The distance from p to the surface, m.
    double distance(const cga::Vec3& p) const;
    /// The least extent of the bounds: the section of a straight rod, m.
    double section() const;

private:
    std::vector<WorldTriangle> m_triangles;
    std::vector<cga::Vec3> m_nodes;
    std::vector<std::array<cga::Vec3, 2>> m_edges;
    cga::Vec3 m_lo, m_hi;
};

template <class F>
void forPointsAlong(const cga::Vec3& a, const cga::Vec3& b, double spacing, bool withStart, F&& f) {
    const double dx = b.x - a.x, dy = b.y - a.y, dz = b.z - a.z;
    const double length = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double n = spacing > 0 ? length / spacing : 1.0;
    const int samples = n < 999 ? 1 + static_cast<int>(n) : 1000;
    for (int k = withStart ? 0 : 1; k < samples; ++k) {
        const double s = double(k) / samples;
        f(cga::Vec3{a.x + s * dx, a.y + s * dy, a.z + s * dz});
    }
}

}  // namespace cgarods
