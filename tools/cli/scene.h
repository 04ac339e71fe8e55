// Scenes as JSON: a Bullet world with rigid bodies, FCL obstacles and rods, its camera and its
// recording, read and checked in full before anything is built (nothing runs on bad input).
//
// Every error names the JSON path of the bad value: "rods[1].material.E: must be > 0, got -1",
// "bodies[0].shape.type: unknown 'cube' (box, sphere, capsule, cylinder, cone, plane)",
// "world.gravty: unknown key". The format is documented in demos/README.md.
//
// FrameExport writes a run back out as JSON lines (its rods' nodes and its bodies' poses, frame
// by frame), in the same format's terms, for Blender or a script (demos/README.md, "Export").
#pragma once

#include <btBulletDynamicsCommon.h>

#include <fstream>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cgarods/bullet/penetration.h"
#include "cgarods/bullet/rod_world.h"

namespace cgarods::scene {

/// A scene file that cannot be used; what() starts with the JSON path (or the file).
class SceneError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Where the camera looks from (world, m), at what, with which vertical field of view.
struct Camera {
    cga::Vec3 position{2, -2, 1.5}, target{0, 0, 0.3};
    double fovDegrees = 45;
    int followRod = -1;  ///< the camera's target follows this rod's centre (-1: fixed)
    int followCosserat = -1;  ///< or this Cosserat rod's
};

/// What a run records (when it records).
struct Recording {
    std::string file;  ///< empty: nothing unless the command line asks
    int width = 640, height = 480;
    double fps = 30;
    bool strainColours = false;  ///< rods coloured by the stretch of their surface (blue 0, red 5%)
};

/// A built scene: the world and everything in it.
class Scene {
public:
    /// Reads, checks and builds a scene file (paths inside it are relative to its folder).
    /// Throws SceneError naming the bad JSON path, or the file if it cannot be read or parsed.
    static std::unique_ptr<Scene> load(const std::string& path);
    /// The same from text (`baseDir` for the paths inside it); `name` for messages.
    static std::unique_ptr<Scene> parse(const std::string& text, const std::string& baseDir, const std::string& name);
    ~Scene();

    /// One frame of the scene's step (stepSimulation(step, maxSubsteps, fixedStep)), with its
    /// kinematic motions advanced first.
    void advance();
    double step() const { return m_step; }
    double fixedStep() const { return m_fixedStep; }
    int maxSubsteps() const { return m_maxSubsteps; }
    double time() const { return m_time; }

    RodDynamicsWorld& world() { return *m_world; }
    const std::vector<std::unique_ptr<RodBody>>& rods() const { return m_rods; }
    /// Each rod's name: the scene's, or "rod<index>" for an unnamed one (unique).
    const std::vector<std::string>& rodNames() const { return m_rodNames; }
    /// The Cosserat rods ("model": "cosserat") and their names, as the rods'.
    const std::vector<std::unique_ptr<CosseratBody>>& cosserats() const { return m_cosserats; }
    const std::vector<std::string>& cosseratNames() const { return m_cosseratNames; }
    const std::vector<std::unique_ptr<btRigidBody>>& bodies() const { return m_bodies; }
    /// Each body's name: the scene's, or "body<index>" for an unnamed one (unique).
    const std::vector<std::string>& bodyNames() const { return m_bodyNames; }
    int obstacleCount() const;
    const Camera& camera() const { return m_camera; }
    const Recording& recording() const { return m_recording; }
    const std::string& description() const { return m_description; }

    /// The FCL obstacles' surfaces as world triangles (three vertices each), for drawing.
    std::vector<cga::Vec3> obstacleTriangles() const;
    /// The centre of a rod's nodes (the camera's target when it follows the rod).
    cga::Vec3 rodCentre(int rod) const;
    cga::Vec3 cosseratCentre(int rod) const;

    /// Total kinetic energy of rods and rigid bodies, and the rods' elastic energy, J.
    double kineticEnergy() const;
    double elasticEnergy() const;
    /// The deepest overlap of rods with what they touch now, measured from the geometry
    /// (cgarods/bullet/penetration.h), and where, in words ("rod 'rod' surface across body 'middle' at
    /// (x y z)").
    Penetration penetration() const;
    std::string describe(const Penetration& p) const;
    /// The first rod error, or empty.
    std::string rodError() const;

    struct Impl;

private:
    Scene();
    friend struct Impl;
    std::unique_ptr<btDefaultCollisionConfiguration> m_config;
    std::unique_ptr<btCollisionDispatcher> m_dispatcher;
    std::unique_ptr<btDbvtBroadphase> m_broadphase;
    std::unique_ptr<btSequentialImpulseConstraintSolver> m_solver;
    std::unique_ptr<RodDynamicsWorld> m_world;
    std::vector<std::unique_ptr<btCollisionShape>> m_shapes;
    std::vector<std::unique_ptr<btTriangleMesh>> m_meshes;
    std::vector<std::unique_ptr<btDefaultMotionState>> m_motions;
    std::vector<std::unique_ptr<btRigidBody>> m_bodies;
    std::vector<std::string> m_bodyNames;
    std::vector<std::unique_ptr<RodBody>> m_rods;
    std::vector<std::string> m_rodNames;
    std::vector<std::unique_ptr<CosseratBody>> m_cosserats;
    std::vector<std::string> m_cosseratNames;
    std::shared_ptr<void> m_fcl;  // the FCL environment and its objects, when any
    int m_obstacles = 0;
    std::vector<std::function<void(double)>> m_motors;  // kinematic motions, by time
    Camera m_camera;
    Recording m_recording;
    std::string m_description;
    double m_step = 1.0 / 60, m_fixedStep = 1.0 / 240, m_time = 0;
    int m_maxSubsteps = 8;
};

/// An export that cannot go on; what() names the file and the value or the write that failed.
class ExportError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A run as JSON lines (demos/README.md, "Export"): a header line with each rod's name and
/// surface triangles (indices into its nodes) and each rigid body's name and shape in the scene
/// format's terms, as Bullet has it; then a line per frame with the time, each rod's node
/// positions and each body's position and rotation (world, m; unit quaternions, w first).
class FrameExport {
public:
    /// Opens `file` and writes the header. Throws ExportError naming the file when it cannot be
    /// written, or naming the body whose shape the format has no words for.
    FrameExport(const std::string& file, const Scene& scene);
    /// A frame line at the scene's time. Throws ExportError, writing nothing, on a number that is
    /// not finite (naming the rod's node or the body), and on a write that failed.
    void frame(const Scene& scene);
    /// Flushes and closes the file. Throws ExportError naming the file if a write failed.
    void close();
    const std::string& file() const { return m_file; }
    int frames() const { return m_frames; }

private:
    std::string m_file;
    std::ofstream m_out;
    std::vector<btQuaternion> m_rotations;  // the last frame's, to keep each one's sign continuous
    std::vector<std::vector<cga::Rotor>> m_nodeRotations;  // the Cosserat rods' nodes', the same way
    int m_frames = 0;
    int m_errno = 0;  // of the first write that failed
};

}  // namespace cgarods::scene
