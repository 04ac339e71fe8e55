// What the FCL environment's passes share (fcl_environment.cpp: nodes, triangles, corners;
// fcl_mesh_features.cpp: a mesh's vertices and edges): one candidate object against one rod, and
// the small conversions and projections they all use. Private to cgarods::fcl.
#pragma once

#include <array>
#include <vector>

#include "cgarods/fcl/environment.h"
#include "cgarods/rod/sphere_tree.h"

namespace cgarods {
namespace fcl_detail {

inline Eigen::Vector3d eigen(const cga::Vec3& v) { return {v.x, v.y, v.z}; }
inline cga::Vec3 vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

using Triangle = std::array<Eigen::Vector3d, 3>;

// The point of triangle q nearest to p and its barycentric weights, by FCL's own projection
// (fcl::detail::Project, Voronoi regions of the edges). Weights all zero for a degenerate triangle.
struct OnTriangle {
    Eigen::Vector3d point;
    std::array<double, 3> weights;
};

inline OnTriangle closestOnTriangle(const Eigen::Vector3d& p, const Triangle& q) {
    const auto projected = fcl::detail::Projectd::projectTriangle(q[0], q[1], q[2], p);
    const std::array<double, 3> w{projected.parameterization[0], projected.parameterization[1], projected.parameterization[2]};
    return {w[0] * q[0] + w[1] * q[1] + w[2] * q[2], w};
}

// A rod triangle's nearest points with an object, in the object's frame: the point on the
// object, the point on the triangle, the unit normal from the object towards the triangle and
// the distance (negative: the depth).
struct TriangleHit {
    Eigen::Vector3d onObject, onTriangle, normal;
    double distance;
};

// The rod triangle q (in the object's frame) against a convex object: its hits, nearest per
// normal, within `ahead` (touching: distance < 0, the depth). None against planes, meshes and
// octrees (their features are probed instead).
void triangleHits(const fcl::detail::GJKSolver_indep<double>& solver, const fcl::CollisionObjectd& object,
                  const Triangle& q, double ahead, std::vector<TriangleHit>& hits);

// A polyhedron's corners in its own frame (a box's eight, a convex shape's vertices), or none.
std::vector<Eigen::Vector3d> cornersOf(const fcl::CollisionObjectd& object);

}  // namespace fcl_detail

// One candidate object against one rod: what the node, triangle, corner and mesh passes share.
struct FclEnvironment::Pass {
    const ObstacleQuery& rod;
    const fcl::CollisionObjectd& object;
    const Obstacle& o;
    double r, ahead;                      // the contact radius; the look-ahead beyond it, m
    cga::Vec3 boxLo, boxHi;               // the object's AABB grown by both
    fcl::Transform3d pose, toLocal;
    std::vector<double>& gaps;            // each node's least gap (distance less the skin)
    ObstacleResult& out;

    // A contact of the object's world point p and normal n (towards the rod), moving with it.
    ObstacleContact contact(int node, const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
        ObstacleContact c;
        c.obstacle = &o;
        c.node = node;
        c.point = fcl_detail::vec3(p);
        c.normal = fcl_detail::vec3(n);
        c.velocity = fcl_detail::vec3(o.linear + o.angular.cross(p - object.getTranslation()));
        c.friction = o.friction;
        return c;
    }
};

}  // namespace cgarods
