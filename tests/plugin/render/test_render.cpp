// Off-screen rendering and video (label render): pixels where a rod's nodes project, a video read
// back by OpenCV, no EGL context unless asked for.
#include <gtest/gtest.h>

#include <opencv2/videoio.hpp>

#include <cstdlib>
#include <filesystem>

#include "../bullet/bullet_test_util.h"
#include "cgarods/render/renderer.h"
#include "cgarods/video/video.h"

namespace cgarods::test {
namespace {

namespace fs = std::filesystem;

bool isBackground(const std::vector<std::uint8_t>& rgb, int w, int x, int y, const std::array<float, 3>& bg) {
    const std::uint8_t* p = rgb.data() + 3 * (static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x));
    for (int c = 0; c < 3; ++c)
        if (std::abs(int(p[c]) - int(std::lround(255 * bg[static_cast<size_t>(c)]))) > 2) return false;
    return true;
}

// A known scene: one rod, no ground, no grid, seen from above. Every surface node that faces the
// camera projects onto rod pixels; pixels far from the rod are background.
TEST(Render, RodPixelsWhereItsNodesProject) {
    Scene scene(0.0);
    RodBody* rod = scene.rod(softRod(), at(0, 0, 0));
    OffscreenRenderer renderer(320, 240);
    std::printf("renderer: %s\n", renderer.rendererName().c_str());
    const std::array<float, 3> bg{0.1f, 0.2f, 0.3f};
    renderer.setBackground(bg);
    renderer.setGrid(false);
    CameraView view;
    view.position = {0, -0.3, 1.2};
    view.target = {0, 0, 0};
    view.fovDegrees = 40;
    renderer.begin(view);
    renderer.drawWorld(scene.world);
    const std::vector<std::uint8_t>& rgb = renderer.finish();
    ASSERT_EQ(rgb.size(), 320u * 240u * 3u);
    int onRod = 0, tested = 0;
    for (int i = 0; i < rod->rod().nodeCount(); ++i) {
        const cga::Vec3& x = rod->rod().position(i);
        if (x.z < 0.019) continue;  // the top face (z = 0.02) faces the camera
        double px, py;
        ASSERT_TRUE(view.project(x, 320, 240, px, py));
        // A pixel just inside the face, towards the rod's middle (edges are antialiasing-free but
        // a node on the silhouette may round outside).
        const int ix = static_cast<int>(std::lround(px + (px < 160 ? 1.5 : -1.5)));
        const int iy = static_cast<int>(std::lround(py + (py < 120 ? 1.5 : -1.5)));
        ++tested;
        onRod += isBackground(rgb, 320, ix, iy, bg) ? 0 : 1;
    }
    int background = 0;
    const int corners[][2] = {{2, 2}, {317, 2}, {2, 237}, {317, 237}, {160, 10}, {160, 230}};
    for (const auto& c : corners) background += isBackground(rgb, 320, c[0], c[1], bg) ? 1 : 0;
    std::printf("rod nodes on rod pixels: %d of %d; background at %d of 6 far pixels\n", onRod, tested, background);
    EXPECT_GT(tested, 20);
    EXPECT_EQ(onRod, tested);
    EXPECT_EQ(background, 6);
}

TEST(Render, RecordedVideoReadsBack) {
    const fs::path file = fs::temp_directory_path() / ("cgarods_render_" + std::to_string(::getpid()) + ".mp4");
    {
        Scene scene;
        scene.body(scene.shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)), 0, btVector3(0, 0, 0));
        scene.rod(softRod(), at(0, 0, 0.3));
        OffscreenRenderer renderer(160, 120);
        VideoRecorder video(file.string(), 160, 120, 10);
        CameraView view;
        view.position = {0.8, -0.8, 0.6};
        view.target = {0, 0, 0.1};
        for (int frame = 0; frame < 12; ++frame) {  // 10 fps of a 240 Hz simulation
            renderer.begin(view);
            renderer.drawWorld(scene.world);
            video.addFrame(renderer.finish().data(), 3);
            scene.run(0.1, 1.0 / 240);
        }
        EXPECT_EQ(video.frames(), 12);
    }
    cv::VideoCapture in(file.string());
    ASSERT_TRUE(in.isOpened());
    const int count = static_cast<int>(in.get(cv::CAP_PROP_FRAME_COUNT));
    const double fps = in.get(cv::CAP_PROP_FPS);
    std::vector<cv::Mat> frames;
    for (cv::Mat f; in.read(f);) frames.push_back(f.clone());
    std::printf("video: %d frames (%zu read), %.3g fps, %d x %d\n", count, frames.size(), fps, frames.empty() ? 0 : frames[0].cols,
                frames.empty() ? 0 : frames[0].rows);
    EXPECT_EQ(count, 12);
    EXPECT_EQ(frames.size(), 12u);
    EXPECT_NEAR(fps, 10.0, 1e-6);
    ASSERT_FALSE(frames.empty());
    EXPECT_EQ(frames[0].cols, 160);
    EXPECT_EQ(frames[0].rows, 120);
    // The rod falls: the first and last frames differ, two successive ones too.
    EXPECT_GT(cv::norm(frames.front(), frames.back(), cv::NORM_L1) / (160.0 * 120 * 3), 0.5);
    EXPECT_GT(cv::norm(frames[0], frames[1], cv::NORM_L1), 0.0);
    fs::remove(file);
}

TEST(Render, RecorderTakesAnAppsRgbaBuffersBottomUp) {
    const fs::path file = fs::temp_directory_path() / ("cgarods_rgba_" + std::to_string(::getpid()) + ".avi");
    {
        VideoRecorder video(file.string(), 32, 16, 25);
        std::vector<std::uint8_t> rgba(32 * 16 * 4, 0);
        for (int x = 0; x < 32; ++x) rgba[static_cast<size_t>(4 * x)] = 255;  // the first row red: bottom-up, the bottom row
        video.addFrame(rgba.data(), 4, true);
        EXPECT_THROW(video.addFrame(rgba.data(), 2), std::invalid_argument);
    }
    cv::VideoCapture in(file.string());
    cv::Mat f;
    ASSERT_TRUE(in.read(f));
    const cv::Vec3b bottom = f.at<cv::Vec3b>(15, 16), top = f.at<cv::Vec3b>(0, 16);
    std::printf("MJPG frame: bottom row BGR (%d %d %d), top row (%d %d %d)\n", bottom[0], bottom[1], bottom[2], top[0], top[1], top[2]);
    EXPECT_GT(bottom[2], 150);  // red at the bottom
    EXPECT_LT(top[2], 60);
    fs::remove(file);
    EXPECT_THROW(VideoRecorder("/nonexistent/dir/x.mp4", 32, 16, 25), std::runtime_error);
}

TEST(Render, NoContextUnlessAsked) {
    const int before = OffscreenRenderer::contextsCreated();
    Scene scene;
    scene.rod(softRod(), at(0, 0, 0.3));
    scene.run(0.1, 1.0 / 240);  // a world with rods, stepped, never drawn
    EXPECT_EQ(OffscreenRenderer::contextsCreated(), before);
    { OffscreenRenderer renderer(16, 16); }
    EXPECT_EQ(OffscreenRenderer::contextsCreated(), before + 1);
    EXPECT_THROW(OffscreenRenderer(8, 8), std::invalid_argument);
}

}  // namespace
}  // namespace cgarods::test
