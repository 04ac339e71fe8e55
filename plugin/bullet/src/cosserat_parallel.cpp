// The Cosserat rods' steps on threads (cosserat_body.h, CosseratSystem::setThreads). A rod that
// touches no other Cosserat rod in a substep shares nothing with the others during its step: it
// reads the bodies (their velocities at the substep's start) and writes only itself and its
// outcome (the bodies' impulses and its pushes, given after every rod in the rods' order), so
// those rods step on any threads in any order with the same bits. A rod that takes contacts
// against another reads that rod's end velocities: those rods step after, one after another in
// their order, as on one thread.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "cgarods/bullet/cosserat_body.h"
#include "cosserat_spheres.h"
#include "rod_pool.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

struct CosseratSystem::Pool {
    explicit Pool(int threads) : arena(threads) {}
    tbb::task_arena arena;
};

CosseratSystem::CosseratSystem(btCollisionWorld* world) : m_world(world) {}

CosseratSystem::~CosseratSystem() = default;

void CosseratSystem::setThreads(int threads) { detail::setPoolThreads(m_pool, threads, "CosseratSystem::setThreads"); }

int CosseratSystem::threads() const { return m_pool ? m_pool->arena.max_concurrency() : 1; }

void CosseratSystem::stepRods(double dt, const btVector3& gravity, const std::vector<std::vector<Found>>& found,
                              const std::unordered_map<const btCollisionObject*, int>& shares, std::vector<RodOutcome>& outcomes) {
    const size_t n = m_rods.size();
    // Alone: neither takes contacts against another rod nor is taken against.
    std::vector<char> alone(n, 1);
    for (size_t i = 0; i < n; ++i)
        for (const Found& f : found[i])
            if (f.rod) {
                alone[i] = 0;
                for (size_t j = 0; j < n; ++j)
                    if (m_rods[j] == f.object) alone[j] = 0;
            }
    auto stepOne = [&](size_t i) {
        CosseratBody& rod = *m_rods[i];
        if (!rod.m_error.empty() || rod.m_sleeping) return;
        stepRod(rod, dt, gravity, found[i], shares, outcomes[i]);
        settle(rod, dt);
    };
    std::vector<size_t> first, after;
    for (size_t i = 0; i < n; ++i) (alone[i] ? first : after).push_back(i);
    if (m_pool && first.size() > 1)
        m_pool->arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<size_t>(0, first.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
                for (size_t k = r.begin(); k != r.end(); ++k) stepOne(first[k]);
            });
        });
    else
        for (size_t i : first) stepOne(i);
    for (size_t i : after) stepOne(i);
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
