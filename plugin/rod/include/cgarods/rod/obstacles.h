// The seam between rods and collision geometry that lives outside the physics engine (the FCL
// environment of cgarods/fcl/environment.h): what an obstacle back-end sees of a rod in a
// substep, what it reports back, and where it is registered. Bullet-free, so a back-end built on
// it links the rod core only; the Bullet adapter's RodSystem is an ObstacleHost and turns the
// reported contacts into its own (the same response as against Bullet's shapes).
#pragma once

#include <array>
#include <functional>
#include <vector>

#include "cga/types.h"
#include "cgarods/rod/rod.h"
#include "cgarods/rod/sphere_tree.h"
#include "cgarods/rod/surface_geometry.h"

namespace cgarods {

/// A rod as an obstacle back-end sees it for one substep's collision detection (world frame, m).
/// Transient: valid during RodObstacles::collide only.
struct ObstacleQuery {
    const Rod& rod;
    /// The sphere tree over the rod's surface, refit to the present nodes.
    const SphereTree& tree;
    double contactRadius;  ///< each surface node's contact sphere, the triangles' skin, m
    double section;        ///< the rod's smallest rest extent, m
    double pressureReach;  ///< how far beyond the spheres its held contact forces reach, m
    double maxNodeSpeed;   ///< fastest node at the last refit, m/s
    cga::Vec3 aabbMin, aabbMax;
    /// A sleeping rod (false) is tested against moving obstacles only; they wake it.
    bool awake;
    /// Replaces a node's new main contact plane (point and normal in the obstacle's frame) by the
    /// one it had the last substep when they differ only by round-off (RodBody::keepContactPlane).
    std::function<void(const void* obstacle, int node, cga::Vec3& localPoint, cga::Vec3& localNormal)> keepPlane;
};

/// A contact an obstacle back-end found (world frame, at the substep start).
struct ObstacleContact {
    const void* obstacle = nullptr;  ///< the obstacle's key (RodContact::obstacle)
    int node = -1;                   ///< the rod's node, or its triangle's first corner
    /// A point of surface triangle `triangle` (SphereTree::triangles(); its corners by `weights`)
    /// rather than the node alone (-1).
    int triangle = -1;
    std::array<double, 3> weights{1, 0, 0};
    /// On a triangle: the obstacle's point is a polyhedron's corner or a point of its edge
    /// pressing into the triangle's face, whose normal it follows as the face turns (not a
    /// mesh's vertex: the mesh's surface there is its own plane).
    bool sharp = false;
    cga::Vec3 point{0, 0, 0};     ///< on the obstacle, m
    cga::Vec3 normal{0, 0, 0};    ///< unit, from the obstacle towards the rod
    cga::Vec3 velocity{0, 0, 0};  ///< the obstacle's at the point, m/s, held over the substep
    double friction = 0;          ///< the obstacle's Coulomb coefficient, >= 0
    /// The node's first contact with this obstacle: its plane in the obstacle's frame, which the
    /// next substep's keepPlane compares with.
    bool mainPlane = false;
    cga::Vec3 localPoint{0, 0, 0}, localNormal{0, 0, 0};
};

/// What RodObstacles::collide reports for one rod.
struct ObstacleResult {
    std::vector<ObstacleContact> contacts;
    /// A moving obstacle touched a sleeping rod: wake it.
    bool wake = false;
};

/// The deepest overlap of a rod with an obstacle back-end's geometry, measured from the geometry
/// alone (not from the contacts it found), as the Bullet adapter's measurePenetration does.
struct ObstacleOverlap {
    double depth = 0;                ///< m, >= 0 (0: nothing overlaps)
    const void* obstacle = nullptr;  ///< the obstacle's key (RodContact::obstacle)
    cga::Vec3 point{0, 0, 0};        ///< world, m
    /// "rod node inside obstacle", "rod surface across obstacle", "obstacle inside rod".
    const char* kind = "";
};

/// Geometry outside the physics engine that rods collide with. Every substep, before the rods
/// step, it is told the substep began and asked for every rod's contacts (a sleeping rod's too,
/// so that a moving obstacle can wake it).
class RodObstacles {
public:
    virtual ~RodObstacles() = default;
    /// A substep of dt seconds begins.
    virtual void beginSubstep(double dt) = 0;
    /// Appends the rod's contacts with the obstacles to `out`.
    virtual void collide(const ObstacleQuery& rod, double dt, ObstacleResult& out) = 0;
    /// A rod's deepest overlap with the obstacles now, from the geometry of its surface: the
    /// user's check on the contacts (none for a back-end that cannot measure it).
    virtual ObstacleOverlap deepestOverlap(const RodSurfaceGeometry& rod) const {
        (void)rod;
        return {};
    }
};

/// Where obstacles are registered (the Bullet adapter's RodSystem is one).
class ObstacleHost {
public:
    /// Collides the rods with `obstacles` from now on (not owned; remove it before it goes).
    virtual void addObstacles(RodObstacles* obstacles) = 0;
    virtual void removeObstacles(RodObstacles* obstacles) = 0;
    /// Forgets everything that refers to an object (or an obstacle's key) leaving the world.
    virtual void objectRemoved(const void* object) = 0;

protected:
    ~ObstacleHost() = default;
};

}  // namespace cgarods
