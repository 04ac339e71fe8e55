// An FCL mesh's vertices and edges against a rod's surface triangles (FclEnvironment::collide's
// last pass for a BVHModel), as the Bullet side does for a box's corners and edges
// (plugin/bullet/src/rod_collision_features.cpp): a mesh's edge, or a thin fin of triangles
// narrower than the rod's node spacing, passes between the nodes' contact spheres. A mesh vertex
// over a rod triangle's interior, and a mesh edge where it enters and leaves a rod triangle's
// footprint, press that triangle by their barycentric weights, into its face, where they come
// nearer than the triangle's own nodes do. The mesh's faces are the nodes' (a face lying flat
// under the nodes adds nothing).
#include <algorithm>
#include <map>
#include <cmath>
#include <utility>
#include <vector>

#include "fcl_pass.h"

namespace cgarods {

using namespace fcl_detail;

namespace {

using Mesh = fcl::BVHModel<fcl::OBBRSSd>;

// The mesh triangles whose bounding volumes (the mesh's own BVH, in its frame) meet the world
// box [lo, hi]: f(index into tri_indices) for each, O(nearby).
template <class F>
void meshTrianglesNear(const Mesh& mesh, const fcl::Transform3d& toLocal, const cga::Vec3& lo, const cga::Vec3& hi, F&& f) {
    fcl::OBBRSSd query;  // the world box in the mesh's frame (OBBRSS overlap tests the OBBs)
    query.obb.axis = toLocal.linear();
    query.obb.To = toLocal * (0.5 * (eigen(lo) + eigen(hi)));
    query.obb.extent = 0.5 * (eigen(hi) - eigen(lo));
    std::vector<int> stack{0};
    while (!stack.empty()) {
        const fcl::BVNode<fcl::OBBRSSd>& node = mesh.getBV(stack.back());
        stack.pop_back();
        if (!node.bv.overlap(query)) continue;
        if (node.isLeaf()) {
            f(node.primitiveId());
        } else {
            stack.push_back(node.leftChild());
            stack.push_back(node.rightChild());
        }
    }
}

}  // namespace

// The rod triangles near a feature of the object and the contacts it makes with them, as the
// Bullet side's FeatureProbe.
struct FclEnvironment::FeatureProbe {
    explicit FeatureProbe(Pass& p) : pass(p) {}
    Pass& pass;
    // Features are probed up to a tenth of the section (at least 2 mm) behind the face: one is
    // found as it comes (the look-ahead), and a deep overlap is the nodes' to resolve.
    double deepest = std::max(0.1 * pass.rod.section, 2e-3);

    // Whether any rod triangle's leaf reaches into [lo, hi] grown by the probe's reach.
    bool near(const cga::Vec3& lo, const cga::Vec3& hi) const {
        bool any = false;
        forTrianglesNear(lo, hi, [&](int, const SurfaceTriangle&, const Triangle&, const Eigen::Vector3d&) { any = true; });
        return any;
    }

    // f(t, tri, x, face) for each rod surface triangle whose leaf reaches into [lo, hi] grown by
    // the probe's reach: its index, nodes, corners and unit outward normal.
    template <class F>
    void forTrianglesNear(const cga::Vec3& lo, const cga::Vec3& hi, F&& f) const {
        const SphereTree& tree = pass.rod.tree;
        const double s = deepest + pass.ahead + pass.r;
        const cga::Vec3 reach{s, s, s};
        tree.query([&](const cga::Vec3& centre, double radius) { return sphereTouchesBox(centre, radius, lo - reach, hi + reach); },
                   [&](const SphereTree::Node& leaf) {
                       for (int t = leaf.first; t < leaf.first + leaf.count; ++t) {
                           const SurfaceTriangle& tri = tree.triangles()[static_cast<size_t>(t)];
                           const Triangle x = {eigen(pass.rod.rod.position(tri[0])), eigen(pass.rod.rod.position(tri[1])),
                                               eigen(pass.rod.rod.position(tri[2]))};
                           Eigen::Vector3d face = (x[1] - x[0]).cross(x[2] - x[0]);
                           if (!(face.squaredNorm() > 0)) continue;
                           f(t, tri, x, Eigen::Vector3d(face.normalized()));
                       }
                   });
    }

    // A contact of the object's world point over triangle t, pushing into its face, where the
    // point comes nearer than the triangle's nodes do (their gaps interpolated there less a
    // quarter of the skin: a face lying flat on the nodes is theirs), behind the face (inside the
    // rod, up to `deepest`) or within the look-ahead in front.
    void addContact(int t, const SurfaceTriangle& tri, const Triangle& x, const Eigen::Vector3d& face, const Eigen::Vector3d& point) {
        const double r = pass.r, ahead = pass.ahead;
        const OnTriangle on = closestOnTriangle(point, x);
        const double height = face.dot(point - x[0]);
        if (height > ahead + r || height < -deepest) return;
        double nodesGap = 0;
        for (size_t k = 0; k < 3; ++k) nodesGap += on.weights[k] * std::min(ahead, pass.gaps[static_cast<size_t>(tri[k])]);
        if (!(height - r < nodesGap - 0.25 * r)) return;
        ObstacleContact c = pass.contact(tri[0], point, -face);
        c.triangle = t;
        for (size_t w = 0; w < 3; ++w) c.weights[w] = std::clamp(on.weights[w], 0.0, 1.0);
        const double sum = c.weights[0] + c.weights[1] + c.weights[2];
        if (!(sum > 0) || !std::isfinite(sum)) return;  // a degenerate triangle
        for (double& w : c.weights) w /= sum;
        if (height - r <= 0 && !pass.rod.awake) pass.out.wake = true;  // a moving object touched it
        pass.out.contacts.push_back(c);
    }

    // Whether a mesh feature can press a rod face: some mesh triangle at it lies across the face
    // (its unit normal within 75 degrees of the face's normal, either way: a mesh's winding is
    // the app's), not along it, as on the Bullet side (rod_collision_features.cpp). A curved
    // sheet's vertex or ridge under a rod resting on it lies behind the rod's end and side faces
    // but presses only its bottom.
    static bool facing(const std::vector<Eigen::Vector3d>& normals, const Eigen::Vector3d& face) {
        for (const Eigen::Vector3d& n : normals)
            if (std::abs(n.dot(face)) > 0.25) return true;
        return false;
    }

    // A mesh vertex over a rod triangle's interior.
    void vertex(const Eigen::Vector3d& v, const std::vector<Eigen::Vector3d>& normals) {
        const cga::Vec3 p = vec3(v);
        forTrianglesNear(p, p, [&](int t, const SurfaceTriangle& tri, const Triangle& x, const Eigen::Vector3d& face) {
            if (!facing(normals, face)) return;
            const OnTriangle on = closestOnTriangle(v - face * face.dot(v - x[0]), x);
            for (double w : on.weights)
                if (!(w > 1e-6)) return;
            addContact(t, tri, x, face, v);
        });
    }

    // A mesh edge where it crosses a rod triangle's footprint (its prism along the face normal):
    // the points where it enters and leaves it; its ends inside are vertices. The height along
    // the edge is linear, so its deepest point over the triangle is one of the two.
    void edge(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::vector<Eigen::Vector3d>& normals) {
        const cga::Vec3 lo = vec3(a.cwiseMin(b)), hi = vec3(a.cwiseMax(b));
        forTrianglesNear(lo, hi, [&](int t, const SurfaceTriangle& tri, const Triangle& x, const Eigen::Vector3d& face) {
            if (!facing(normals, face)) return;
            double t0 = 0, t1 = 1;  // clipped to inside every side plane of the triangle
            for (int k = 0; k < 3 && t0 <= t1; ++k) {
                const Eigen::Vector3d inward = face.cross(x[static_cast<size_t>((k + 1) % 3)] - x[static_cast<size_t>(k)]);
                const double da = inward.dot(a - x[static_cast<size_t>(k)]), db = inward.dot(b - x[static_cast<size_t>(k)]);
                if (da < 0 && db < 0) t1 = -1;
                else if (da < 0) t0 = std::max(t0, da / (da - db));
                else if (db < 0) t1 = std::min(t1, da / (da - db));
            }
            if (!(t0 <= t1)) return;
            for (double tc : {t0, t1})
                if (tc > 1e-9 && tc < 1 - 1e-9) addContact(t, tri, x, face, a + (b - a) * tc);  // not an end
        });
    }
};

// The mesh triangles near the rod (the mesh's BVH against the rod's AABB, then each triangle's
// bounding box against the rod's triangle leaves), each of their vertices and edges once
// (neighbouring triangles share them: by vertex index and by sorted pair of indices), with the
// unit normals of the triangles at it.
void FclEnvironment::meshFeatureContacts(Pass& pass) {
    const auto* mesh = dynamic_cast<const Mesh*>(pass.object.collisionGeometry().get());
    if (!mesh || mesh->getModelType() != fcl::BVH_MODEL_TRIANGLES || mesh->getNumBVs() == 0) return;
    FeatureProbe probe(pass);
    const double s = probe.deepest + pass.ahead + pass.r;
    const cga::Vec3 grow{s, s, s};
    std::map<int, std::vector<Eigen::Vector3d>> vertices;
    std::map<std::pair<int, int>, std::vector<Eigen::Vector3d>> edges;
    meshTrianglesNear(*mesh, pass.toLocal, pass.rod.aabbMin - grow, pass.rod.aabbMax + grow, [&](int k) {
        const fcl::Triangle& tri = mesh->tri_indices[k];
        Eigen::Vector3d x[3];
        for (int j = 0; j < 3; ++j) x[j] = pass.pose * mesh->vertices[tri[j]];
        const Eigen::Vector3d lo = x[0].cwiseMin(x[1]).cwiseMin(x[2]), hi = x[0].cwiseMax(x[1]).cwiseMax(x[2]);
        const Eigen::Vector3d n = (x[1] - x[0]).cross(x[2] - x[0]);
        if (!(n.squaredNorm() > 0) || !probe.near(vec3(lo), vec3(hi))) return;  // degenerate: no face to press with
        for (int j = 0; j < 3; ++j) {
            const int a = static_cast<int>(tri[j]), b = static_cast<int>(tri[(j + 1) % 3]);
            vertices[a].push_back(n.normalized());
            edges[{std::min(a, b), std::max(a, b)}].push_back(n.normalized());
        }
    });
    for (const auto& [v, normals] : vertices) probe.vertex(pass.pose * mesh->vertices[v], normals);
    for (const auto& [e, normals] : edges) probe.edge(pass.pose * mesh->vertices[e.first], pass.pose * mesh->vertices[e.second], normals);
}

}  // namespace cgarods
