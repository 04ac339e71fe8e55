// Proof of no change (label golden): the state of two demo scenes after a fixed number of frames,
// hashed bit for bit (tests/scene_hash.h: every node position and body transform). A change that
// is meant to keep behaviour (a restructuring) keeps these hashes; a change of behaviour updates
// them on purpose, and its commit says why.
//
// The values are those of the double-precision Bullet build on x86-64 (tools/test.sh, release and
// sanitizer passes); the float pass does not run this label. Run the test and read the printed
// hash to update one.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <string>

#include "scene_hash.h"

namespace cgarods::scene {
namespace {

std::uint64_t runDemo(const char* name, int frames) {
    auto scene = Scene::load(std::string(CGAROD_DEMO_DIR) + "/" + name + ".json");
    for (int f = 0; f < frames; ++f) scene->advance();
    EXPECT_EQ(scene->rodError(), "") << name;
    const std::uint64_t h = hashState(*scene);
    std::printf("%s after %d frames: 0x%016" PRIx64 "\n", name, frames, h);
    return h;
}

// 15 frames (0.25 s): the balls have landed on their rods, rods lie on the terrain and the posts.
TEST(Golden, RodField) { EXPECT_EQ(runDemo("rod_field", 15), 0x4b1ab84dc5b6c063ull); }

// 90 frames (1.5 s): the rod has draped over the box stack and rests on the dynamic boxes.
TEST(Golden, RodOnBoxes) { EXPECT_EQ(runDemo("rod_on_boxes", 90), 0x18a24b2c7a25beadull); }

}  // namespace
}  // namespace cgarods::scene
