// The threads that step groups of rods (RodSystem::setThreads) and Cosserat rods
// (CosseratSystem::setThreads); private to the plugin.
#pragma once

#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "cgarods/bullet/rod_world.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

struct RodSystem::Pool {
    explicit Pool(int threads) : arena(threads) {}
    tbb::task_arena arena;
};

namespace detail {

/// A system's setThreads (RodSystem's, CosseratSystem's): no arena for one thread, one of
/// `threads` (0: one per hardware thread) otherwise; `who` names the caller in the error.
template <class Pool>
void setPoolThreads(std::unique_ptr<Pool>& pool, int threads, const char* who) {
    if (threads < 0) throw std::invalid_argument(std::string(who) + ": threads must be >= 0 (0: one per hardware thread)");
    if (threads == 0) threads = tbb::info::default_concurrency();
    if (threads == (pool ? pool->arena.max_concurrency() : 1)) return;
    pool = threads > 1 ? std::make_unique<Pool>(threads) : nullptr;
}

}  // namespace detail

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
