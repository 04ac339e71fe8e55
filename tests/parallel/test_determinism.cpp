// Rods stepped in parallel give the same bits as on one thread: every node position and every
// rigid body's transform of the shared scene rod_field (the demo `cgarods run rod_field` and the
// benchmark bullet_bench --benchmark_filter=Parallel run it too) is hashed after a fixed number of
// frames, with 1, 2 and 4 threads.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include "scene_hash.h"

using cgarods::scene::Scene;

namespace {

struct FieldRun {
    std::uint64_t hash = 0;
    int groups = 0, threads = 0;
    std::string error;
};

FieldRun runFieldScene(int threads, int frames) {
    auto scene = Scene::load(std::string(CGAROD_DEMO_DIR) + "/rod_field.json");
    scene->world().rodSystem().setThreads(threads);
    FieldRun r;
    for (int f = 0; f < frames; ++f) {
        scene->advance();
        r.groups = std::max(r.groups, scene->world().rodSystem().lastGroups());
    }
    r.hash = cgarods::scene::hashState(*scene);
    r.threads = scene->world().rodSystem().threads();
    r.error = scene->rodError();
    return r;
}

}  // namespace

TEST(Parallel, RodFieldIsBitIdenticalForOneTwoAndFourThreads) {
    // 8 frames (0.13 s): both balls have landed on their pairs of rods, so the rods that share a
    // ball step together while the others step alone.
    const int frames = 8;
    const FieldRun one = runFieldScene(1, frames);
    ASSERT_TRUE(one.error.empty()) << one.error;
    EXPECT_EQ(one.threads, 1);
    // 16 rods, two pairs of them under a ball: 14 groups once the balls touch.
    EXPECT_GE(one.groups, 14);
    for (int threads : {2, 4}) {
        const FieldRun many = runFieldScene(threads, frames);
        ASSERT_TRUE(many.error.empty()) << many.error;
        EXPECT_EQ(many.threads, threads);
        EXPECT_EQ(many.hash, one.hash) << threads << " threads";
    }
}

// Cosserat rods on threads (CosseratSystem::setThreads): the 32 cables of cosserat_cables, each
// alone, and a scene where a rod lands across a clamped one (those two step one after another)
// beside a cable holding a box: every node's motor and every body's transform after the frames
// hashed, the same for 1, 2 and 4 threads.
namespace {

std::uint64_t cosseratHash(cgarods::scene::Scene& scene) {
    cgarods::scene::StateHash hash;
    hash.h = cgarods::scene::hashState(scene);
    for (const auto& rod : scene.cosserats())
        for (const cga::Motor& M : rod->rod().motors())
            for (double c : {M.s, M.e12, M.e13, M.e23, M.e1inf, M.e2inf, M.e3inf, M.e123inf}) hash.add(c);
    return hash.h;
}

std::uint64_t runCosserat(const std::string& text, int threads, int frames, std::string& error) {
    auto scene = Scene::parse(text, ".", "cosserat.json");
    scene->world().cosseratSystem().setThreads(threads);
    EXPECT_EQ(scene->world().cosseratSystem().threads(), threads);
    for (int f = 0; f < frames; ++f) scene->advance();
    error = scene->rodError();
    return cosseratHash(*scene);
}

}  // namespace

TEST(Parallel, CosseratRodsAreBitIdenticalForOneTwoAndFourThreads) {
    std::string cables;
    {
        std::ifstream in(std::string(CGAROD_DEMO_DIR) + "/cosserat_cables.json");
        cables.assign(std::istreambuf_iterator<char>(in), {});
    }
    const std::string crossing = R"({"world": {"fixed_step": 0.016666666666666666},
      "bodies": [{"name": "box", "shape": {"type": "box", "half_extents": [0.04, 0.04, 0.04]}, "mass": 0.2,
                  "position": [1.0, 0, 0.46], "velocity": [0.3, 0.1, 0]}],
      "rods": [
        {"name": "bar", "model": "cosserat", "from": [-0.5, 0, 0.5], "to": [0.5, 0, 0.5], "segments": 20,
         "section": {"type": "circle", "diameter": 0.02}, "material": {"E": 1e9, "density": 1000}, "clamps": [0, -1]},
        {"name": "dropped", "model": "cosserat", "from": [0.02, -0.4, 0.54], "to": [0.02, 0.4, 0.54], "segments": 16,
         "section": {"type": "circle", "diameter": 0.02}, "material": {"E": 1e7, "density": 1000}},
        {"name": "cable", "model": "cosserat", "from": [1.0, 0, 1.5], "to": [1.0, 0, 0.5], "segments": 20,
         "section": {"type": "circle", "diameter": 0.012}, "material": {"E": 5e6, "density": 1100, "alpha": 1},
         "clamps": [0], "attachments": [{"node": -1, "body": "box"}]}]})";
    for (const std::string& text : {cables, crossing}) {
        std::string error;
        const std::uint64_t one = runCosserat(text, 1, 40, error);
        ASSERT_TRUE(error.empty()) << error;
        for (int threads : {2, 4}) {
            EXPECT_EQ(runCosserat(text, threads, 40, error), one) << threads << " threads";
            EXPECT_TRUE(error.empty()) << error;
        }
    }
    auto scene = Scene::parse(crossing, ".", "cosserat.json");
    EXPECT_THROW(scene->world().cosseratSystem().setThreads(-1), std::invalid_argument);
}

TEST(Parallel, RefusesANegativeThreadCount) {
    auto scene = Scene::load(std::string(CGAROD_DEMO_DIR) + "/rod_field.json");
    EXPECT_THROW(scene->world().rodSystem().setThreads(-1), std::invalid_argument);
    scene->world().rodSystem().setThreads(0);  // one per hardware thread
    EXPECT_GE(scene->world().rodSystem().threads(), 1);
    scene->world().rodSystem().setThreads(1);
    EXPECT_EQ(scene->world().rodSystem().threads(), 1);
}
