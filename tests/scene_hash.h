// A hash of a scene's state for tests that compare runs bit for bit (label parallel: threads;
// label golden: before and after a restructuring): FNV-1a over the bytes of every rod node's
// position and every rigid body's transform, so any difference in any bit changes it.
#pragma once

#include <cstdint>
#include <cstring>

#include "scene.h"

namespace cgarods::scene {

struct StateHash {
    std::uint64_t h = 1469598103934665603ull;
    void add(double v) {
        unsigned char b[sizeof v];
        std::memcpy(b, &v, sizeof v);
        for (unsigned char c : b) h = (h ^ c) * 1099511628211ull;
    }
    void add(const cga::Vec3& x) {
        add(x.x);
        add(x.y);
        add(x.z);
    }
};

// Every rod node's position, then every body's origin and basis, in the scene's order.
inline std::uint64_t hashState(const Scene& scene) {
    StateHash hash;
    for (const auto& rod : scene.rods())
        for (const cga::Vec3& x : rod->rod().positions()) hash.add(x);
    for (const auto& body : scene.bodies()) {
        const btTransform& T = body->getWorldTransform();
        for (int i = 0; i < 3; ++i) {
            hash.add(double(T.getOrigin()[i]));
            for (int j = 0; j < 3; ++j) hash.add(double(T.getBasis()[i][j]));
        }
    }
    return hash.h;
}

}  // namespace cgarods::scene
