// Off-screen rendering of rod worlds (target cgarods::render, built with CGAROD_WITH_VIDEO=ON):
// an EGL context on Mesa's surfaceless platform (no X server, no window; llvmpipe where there is
// no GPU, the GPU where there is one) and an OpenGL 3.3 core framebuffer. Video capture of its
// frames is the next layer, cgarods/video/video.h.
//
//     cgarods::OffscreenRenderer renderer(640, 480);           // throws RenderError without EGL
//     renderer.begin(camera);
//     renderer.drawWorld(world);                                // Bullet shapes and rods
//     renderer.drawTriangles(vertices, {0.6, 0.6, 0.6});        // anything else (FCL objects)
//     const std::vector<std::uint8_t>& rgb = renderer.finish(); // rows top to bottom
//
// Nothing here is created unless asked for: a run without recording makes
// no EGL context (OffscreenRenderer::contextsCreated counts them).
#pragma once

#include <btBulletDynamicsCommon.h>

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cga/types.h"
#include "cgarods/bullet/config.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

/// EGL or OpenGL could not start or failed; what() says which call and why.
class RenderError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A look-at camera: position and target (world, m), up, vertical field of view (degrees).
struct CameraView {
    cga::Vec3 position{2, -2, 1.5}, target{0, 0, 0.3}, up{0, 0, 1};
    double fovDegrees = 45;
    /// The pixel (x right, y down; not rounded) where a world point projects, and whether it is
    /// in front of the camera, for a frame of width x height.
    bool project(const cga::Vec3& x, int width, int height, double& px, double& py) const;
};

class OffscreenRenderer {
public:
    /// An EGL context and a width x height framebuffer (16..8192 each). Throws RenderError.
    OffscreenRenderer(int width, int height);
    ~OffscreenRenderer();
    OffscreenRenderer(const OffscreenRenderer&) = delete;
    OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

    int width() const { return m_width; }
    int height() const { return m_height; }
    /// The EGL renderer's name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    const std::string& rendererName() const { return m_rendererName; }
    /// How many EGL contexts this process has made.
    static int contextsCreated();

    /// Background colour (RGB 0..1) and whether a ground grid is drawn (z = 0, 0.25 m).
    void setBackground(const std::array<float, 3>& rgb) { m_background = rgb; }
    void setGrid(bool on) { m_grid = on; }
    /// Colours rods by strain (blue 0, red at `fullScale` relative stretch of their surface).
    void setStrainColouring(bool on, double fullScale = 0.05) { m_strain = on, m_strainScale = fullScale; }

    /// Starts a frame seen by `camera`.
    void begin(const CameraView& camera);
    /// Every collision object of the world: rods (their surface, smooth shaded) and Bullet
    /// shapes (plane, box, sphere, capsule, cylinder, cone, convex hull, compound, triangle mesh,
    /// heightfield), rigid bodies in a colour by their state (static grey, dynamic tan).
    void drawWorld(const btCollisionWorld& world);
    /// Triangles (three vertices each, world, m), flat shaded.
    void drawTriangles(const std::vector<cga::Vec3>& vertices, const std::array<float, 3>& rgb);
    /// Finishes the frame and reads it back: width x height RGB, rows top to bottom. Transient.
    const std::vector<std::uint8_t>& finish();

    struct Gl;

private:
    void drawMesh(const std::vector<float>& interleaved, const std::array<float, 3>& rgb, bool perVertexColour);
    void drawShape(const btCollisionShape* shape, const btTransform& T, const std::array<float, 3>& rgb);

    int m_width, m_height;
    std::unique_ptr<Gl> m_gl;
    std::string m_rendererName;
    std::array<float, 3> m_background{0.93f, 0.94f, 0.96f};
    bool m_grid = true, m_strain = false;
    double m_strainScale = 0.05;
    CameraView m_camera;
    std::array<float, 16> m_viewProjection{};
    std::vector<std::uint8_t> m_pixels, m_rgb;
};

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
