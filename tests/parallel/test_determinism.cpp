// Rods stepped in parallel give the same bits as on one thread: every node position and every
// rigid body's transform of the shared scene rod_field (the demo `cgarods run rod_field` and the
// benchmark bullet_bench --benchmark_filter=Parallel run it too) is hashed after a fixed number of
// frames, with 1, 2 and 4 threads.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "scene.h"

using cgarods::scene::Scene;

namespace {

// FNV-1a over the bytes of every value: any difference in any bit changes it.
struct Hash {
    std::uint64_t h = 1469598103934665603ull;
    void add(double v) {
        unsigned char b[sizeof v];
        std::memcpy(b, &v, sizeof v);
        for (unsigned char c : b) h = (h ^ c) * 1099511628211ull;
    }
};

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
    Hash hash;
    for (const auto& rod : scene->rods())
        for (const cga::Vec3& x : rod->rod().positions()) {
            hash.add(x.x);
            hash.add(x.y);
            hash.add(x.z);
        }
    for (const auto& body : scene->bodies()) {
        const btTransform& T = body->getWorldTransform();
        for (int i = 0; i < 3; ++i) {
            hash.add(double(T.getOrigin()[i]));
            for (int j = 0; j < 3; ++j) hash.add(double(T.getBasis()[i][j]));
        }
    }
    r.hash = hash.h;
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
