// Rods against FCL geometry: for apps that keep their static or kinematic world in FCL
// (robotics-style environments, meshes). Target cgarods::fcl; built with CGAROD_WITH_FCL=ON. It
// depends on the rod core and FCL only, not on Bullet: it sees rods through the obstacle seam of
// cgarods/rod/obstacles.h, and the Bullet adapter's RodSystem is the ObstacleHost it registers with.
//
//     cgarods::FclEnvironment env(world.rodSystem());   // or action.rodSystem()
//     auto box = std::make_shared<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(1, 1, 0.2), pose);
//     env.add(box);                                      // static
//     int door = env.add(doorObject, /*kinematic=*/true); // the app moves it between steps:
//     env.setTransform(door, newPose);                    // rods feel its velocity
//
// The environment keeps its objects in FCL's dynamic AABB tree. Every substep each rod's AABB is
// tested against the tree; for each candidate the rod's sphere tree is descended against the
// candidate's AABB, and each candidate surface node's contact sphere is asked of FCL's distance
// query (nearest points; signed distance) or, when it touches, of FCL's collide query (depth,
// normal, point). Each candidate surface triangle is asked too, as against Bullet's shapes (see
// rod_body.h), so that an edge, corner or bulge of the object between the nodes presses on the
// triangle: FCL's own GJK (nearest points) and EPA (depth and normal) for the shapes, with the
// triangle as a TriangleP (FCL 0.7's distance and collide queries take no TriangleP), a closed
// form for the sphere. A triangle's hit is kept only where the triangle is nearer than its
// corners' nodes by more than a quarter of the skin. A box's or convex shape's corners that poke
// into the rod's surface press the triangles they are under. A mesh's vertices over a rod
// triangle and its edges where they cross a rod triangle's footprint press that triangle, where
// they come nearer than its nodes by a quarter of the skin (its faces are the nodes').
// Planes and half-spaces have nodes' contacts only, as on the Bullet side; so do octrees. The
// contacts go through the same response as the rods' Bullet contacts, with the same look-ahead.
// An environment with no objects runs no FCL code at all; a sleeping rod is tested against the
// kinematic objects only, which wake it when they touch it.
//
// A kinematic object's velocity is its change of pose between two setTransform calls over the
// simulated time between them (as Bullet does for its kinematic bodies): the pose jumps when set,
// and the contacts see that velocity until the next call.
#pragma once

#include <fcl/fcl.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "cgarods/rod/obstacles.h"

namespace cgarods {

/// A triangle mesh: vertices (m) and counter-clockwise triangles (0-based).
struct TriangleMesh {
    std::vector<cga::Vec3> vertices;
    std::vector<std::array<int, 3>> triangles;
};

/// Loads a Wavefront OBJ file's triangles (every shape in it; polygons are triangulated), scaled
/// by `scale`, with tinyobjloader. Throws std::runtime_error naming the file and what is wrong: a
/// missing or unreadable file, a parse error, no triangles, a non-finite vertex, an index out of
/// range, a degenerate triangle.
TriangleMesh loadObj(const std::string& path, double scale = 1.0);

/// The mesh as FCL geometry (a BVHModel of OBBRSS bounding volumes). Throws
/// std::invalid_argument on an empty mesh or a bad index.
std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> fclMesh(const TriangleMesh& mesh);

class FclEnvironment : public RodObstacles {
public:
    /// Collides the rods of `host` (a RodSystem: world.rodSystem()) with this environment from
    /// now on (until destroyed).
    explicit FclEnvironment(ObstacleHost& host);
    ~FclEnvironment() override;
    FclEnvironment(const FclEnvironment&) = delete;
    FclEnvironment& operator=(const FclEnvironment&) = delete;

    /// Adds an object: box, sphere, cylinder, capsule, cone, convex, BVHModel mesh... Static
    /// unless kinematic. friction: its Coulomb coefficient, >= 0 (combined with the rod's
    /// getFriction() by product, as Bullet does). Returns its index. Throws
    /// std::invalid_argument on a null object or a bad friction.
    int add(std::shared_ptr<fcl::CollisionObjectd> object, bool kinematic = false, double friction = 0.5);
    /// Moves a kinematic object (throws std::invalid_argument for a static one or a bad index).
    void setTransform(int index, const fcl::Transform3d& pose);
    /// Removes an object (its index stays taken; rods forget their contacts with it).
    void remove(int index);
    int size() const { return static_cast<int>(m_obstacles.size()); }
    const fcl::CollisionObjectd& object(int index) const;
    /// The object's velocity as the rods see it: linear (m/s) and angular (rad/s).
    std::pair<Eigen::Vector3d, Eigen::Vector3d> velocity(int index) const;
    /// The key of an object in RodContact::obstacle.
    const void* key(int index) const;

    void beginSubstep(double dt) override;
    void collide(const ObstacleQuery& rod, double dt, ObstacleResult& out) override;
    /// The rod's deepest overlap with the objects, from the geometry alone (fcl_penetration.cpp):
    /// its surface nodes inside an object (FCL's collide query of a point-sized sphere; a mesh:
    /// behind its nearest triangles), its surface triangles across a convex object (FCL's GJK
    /// and EPA), a polyhedron's corners and a mesh's vertices and points along its edges inside
    /// the rod's closed surface. measurePenetration (cgarods/bullet/penetration.h) asks it.
    ObstacleOverlap deepestOverlap(const RodSurfaceGeometry& rod) const override;

private:
    struct Obstacle {
        std::shared_ptr<fcl::CollisionObjectd> object;
        bool kinematic = false;
        double friction = 0.5;
        fcl::Transform3d lastPose = fcl::Transform3d::Identity();
        double sinceLastPose = 0, interval = 0;  // simulated time since the last pose, and between the last two
        Eigen::Vector3d linear = Eigen::Vector3d::Zero(), angular = Eigen::Vector3d::Zero();
    };
    struct Pass;
    struct FeatureProbe;
    Obstacle& checked(int index, const char* fn);
    static void nodeContacts(Pass& pass);
    static void triangleContacts(Pass& pass);
    static void cornerContacts(Pass& pass);
    static void meshFeatureContacts(Pass& pass);

    ObstacleHost& m_host;
    std::vector<std::unique_ptr<Obstacle>> m_obstacles;
    std::unique_ptr<fcl::DynamicAABBTreeCollisionManagerd> m_manager;
    int m_live = 0;
    bool m_setUp = false;
};

}  // namespace cgarods
