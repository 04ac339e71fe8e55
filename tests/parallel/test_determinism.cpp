// Rods stepped in parallel give the same bits as on one thread: every node position and every
// rigid body's transform of the shared scene rod_field (the demo `cgarods run rod_field` and the
// benchmark bullet_bench --benchmark_filter=Parallel run it too) is hashed after a fixed number of
// frames, with 1, 2 and 4 threads.
#include <gtest/gtest.h>

#include <cstdint>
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

TEST(Parallel, RefusesANegativeThreadCount) {
    auto scene = Scene::load(std::string(CGAROD_DEMO_DIR) + "/rod_field.json");
    EXPECT_THROW(scene->world().rodSystem().setThreads(-1), std::invalid_argument);
    scene->world().rodSystem().setThreads(0);  // one per hardware thread
    EXPECT_GE(scene->world().rodSystem().threads(), 1);
    scene->world().rodSystem().setThreads(1);
    EXPECT_EQ(scene->world().rodSystem().threads(), 1);
}
