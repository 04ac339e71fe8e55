// The threads that step groups of rods (RodSystem::setThreads; private to the plugin).
#pragma once

#include <tbb/task_arena.h>

#include "cgarods/bullet/rod_world.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

struct RodSystem::Pool {
    explicit Pool(int threads) : arena(threads) {}
    tbb::task_arena arena;
};

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
