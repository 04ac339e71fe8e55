// The FCL objects' overlap with a rod, from the geometry alone (FclEnvironment::deepestOverlap):
// what measurePenetration measures against Bullet's objects, with FCL's queries. Nothing here
// reads the contacts the environment found.
#include <algorithm>
#include <cmath>
#include <vector>

#include "cgarods/rod/surface_geometry.h"
#include "fcl_pass.h"

namespace cgarods {

using namespace fcl_detail;

namespace {

// Below this a probe sphere is a point: its depth in an object is the point's, to 1 nm.
constexpr double kPointRadius = 1e-9;

class OverlapMeasure {
public:
    OverlapMeasure(const RodSurfaceGeometry& rod, ObstacleOverlap& out) : m_rod(rod), m_out(out) {}

    void record(double depth, const void* key, const cga::Vec3& point, const char* kind) {
        if (!(depth > m_out.depth)) return;
        m_out = {depth, key, point, kind};
    }

    // A point of the object inside the rod: as deep as its distance to the rod's surface.
    void objectPoint(const void* key, const cga::Vec3& p) {
        if (m_rod.contains(p)) record(m_rod.distance(p), key, p, "obstacle inside rod");
    }

    // A convex shape: the rod's surface nodes inside it (FCL's collide query of a point-sized
    // sphere: its depth), its surface triangles across it (GJK/EPA of the triangle), its corners
    // inside the rod.
    void convex(const fcl::CollisionObjectd& object, const void* key) {
        const fcl::Transform3d& pose = object.getTransform();
        const fcl::Transform3d toLocal = pose.inverse();
        fcl::CollisionObjectd probe(std::make_shared<fcl::Sphered>(kPointRadius));
        for (const cga::Vec3& x : m_rod.nodes()) {
            if (!inAabb(object, x)) continue;
            probe.setTranslation(eigen(x));
            probe.computeAABB();
            fcl::CollisionResultd contacts;
            try {
                fcl::collide(&probe, &object, fcl::CollisionRequestd(1, true), contacts);
            } catch (const std::exception&) {
                continue;  // libccd's EPA can throw near contact: nothing measured there
            }
            for (size_t k = 0; k < contacts.numContacts(); ++k)
                record(contacts.getContact(k).penetration_depth - kPointRadius, key, x, "rod node inside obstacle");
        }
        const fcl::detail::GJKSolver_indep<double> solver;
        std::vector<TriangleHit> hits;
        for (const WorldTriangle& t : m_rod.triangles()) {
            if (!(inAabb(object, t[0]) || inAabb(object, t[1]) || inAabb(object, t[2]) || spansAabb(object, t))) continue;
            const Triangle q{toLocal * eigen(t[0]), toLocal * eigen(t[1]), toLocal * eigen(t[2])};
            hits.clear();
            triangleHits(solver, object, q, 0.0, hits);
            for (const TriangleHit& h : hits)
                if (h.distance < 0) record(-h.distance, key, vec3(pose * h.onObject), "rod surface across obstacle");
        }
        for (const Eigen::Vector3d& corner : cornersOf(object)) objectPoint(key, vec3(pose * corner));
    }

    // A mesh: its triangles near the rod; a node behind its nearest ones is inside (the mesh's
    // winding); its vertices and points along its edges inside the rod are the object inside it.
    void mesh(const fcl::CollisionObjectd& object, const void* key) {
        const auto* m = static_cast<const fcl::BVHModel<fcl::OBBRSSd>*>(object.collisionGeometry().get());
        const fcl::Transform3d& pose = object.getTransform();
        const double reach = std::max(0.05, 0.05 * cga::norm(m_rod.hi() - m_rod.lo()));
        const cga::Vec3 pad{reach, reach, reach}, lo = m_rod.lo() - pad, hi = m_rod.hi() + pad;
        std::vector<WorldTriangle> soup;
        for (int t = 0; t < m->num_tris; ++t) {
            WorldTriangle w;
            for (size_t k = 0; k < 3; ++k) w[k] = vec3(pose * m->vertices[m->tri_indices[t][k]]);
            bool near = true;
            for (int axis = 0; axis < 3 && near; ++axis) {
                auto c = [axis](const cga::Vec3& v) { return axis == 0 ? v.x : axis == 1 ? v.y : v.z; };
                near = std::max({c(w[0]), c(w[1]), c(w[2])}) >= c(lo) && std::min({c(w[0]), c(w[1]), c(w[2])}) <= c(hi);
            }
            if (near) soup.push_back(w);
        }
        if (soup.empty()) return;
        for (const cga::Vec3& x : m_rod.nodes()) record(depthBehind(x, soup, reach), key, x, "rod node inside obstacle");
        const double spacing = std::max(1e-3, 0.25 * m_rod.section());
        for (const WorldTriangle& t : soup)
            for (size_t e = 0; e < 3; ++e)
                forPointsAlong(t[e], t[(e + 1) % 3], spacing, true, [&](const cga::Vec3& p) { objectPoint(key, p); });
    }

private:
    static bool inAabb(const fcl::CollisionObjectd& o, const cga::Vec3& x) {
        const fcl::AABBd& b = o.getAABB();
        return x.x >= b.min_.x() && x.y >= b.min_.y() && x.z >= b.min_.z() && x.x <= b.max_.x() && x.y <= b.max_.y() &&
               x.z <= b.max_.z();
    }
    // Whether the triangle's bounds overlap the object's (a triangle across a thin object).
    static bool spansAabb(const fcl::CollisionObjectd& o, const WorldTriangle& t) {
        const fcl::AABBd& b = o.getAABB();
        for (int axis = 0; axis < 3; ++axis) {
            auto c = [axis](const cga::Vec3& v) { return axis == 0 ? v.x : axis == 1 ? v.y : v.z; };
            if (std::max({c(t[0]), c(t[1]), c(t[2])}) < b.min_[axis] || std::min({c(t[0]), c(t[1]), c(t[2])}) > b.max_[axis])
                return false;
        }
        return true;
    }

    const RodSurfaceGeometry& m_rod;
    ObstacleOverlap& m_out;
};

}  // namespace

ObstacleOverlap FclEnvironment::deepestOverlap(const RodSurfaceGeometry& rod) const {
    ObstacleOverlap out;
    if (m_live == 0) return out;
    OverlapMeasure measure(rod, out);
    for (const auto& o : m_obstacles) {
        if (!o->object) continue;  // removed
        const fcl::CollisionObjectd& object = *o->object;
        if (object.getObjectType() == fcl::OT_BVH)
            measure.mesh(object, o.get());
        else if (object.getObjectType() == fcl::OT_GEOM && object.getNodeType() != fcl::GEOM_PLANE)
            measure.convex(object, o.get());  // a half-space too: its nodes (a plane has no inside)
    }
    return out;
}

}  // namespace cgarods
