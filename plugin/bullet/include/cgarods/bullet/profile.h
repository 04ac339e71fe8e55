// Time per pipeline stage of a Bullet world with rods.
//
// Bullet marks its stages with BT_PROFILE zones (stepSimulation, internalSingleStepSimulation,
// performDiscreteCollisionDetection, calculateOverlappingPairs, dispatchAllCollisionPairs,
// solveConstraints, integrateTransforms, updateActivationState, ...), and so does cgarods
// ("cgarods: refit", "cgarods: rod collision", "cgarods: obstacles", "cgarods: couplings",
// "cgarods: rod steps", "cgarods: impulses", "cgarods: contacts"). Bullet calls a hook for every zone
// (btSetCustomEnterProfileZoneFunc) even in its release builds; StageProfiler is that hook: while
// one exists, it sums the wall time and the calls of every zone, nested as they are entered.
// An app adds its own stages with StageProfiler::Zone (or Bullet's BT_PROFILE).
//
//   cgarods::StageProfiler profiler;
//   for (...) world.stepSimulation(dt, 8, 1.0 / 240);
//   std::fputs(profiler.report().c_str(), stdout);
//
// One at a time (the hooks are global); only the thread that made it is timed (zones entered on
// other threads are ignored). Without a profiler a zone costs an indirect call to an empty
// function.
#pragma once

#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace cgarods {

class StageProfiler {
public:
    /// Installs the hooks. Throws std::logic_error if another StageProfiler exists.
    StageProfiler();
    /// Restores the hooks that were there before.
    ~StageProfiler();
    StageProfiler(const StageProfiler&) = delete;
    StageProfiler& operator=(const StageProfiler&) = delete;

    /// One stage: a zone at its place in the nesting.
    struct Stage {
        std::string name;
        int depth = 0;       ///< 0 for a zone entered outside any other
        long calls = 0;
        double seconds = 0;  ///< inclusive: the zones inside it are part of it
    };
    /// The stages, each followed by the stages inside it (in the order first entered).
    std::vector<Stage> stages() const;
    /// Seconds since the profiler was made.
    double elapsed() const;
    /// A table: every stage indented by depth, its calls, total ms, ms per frame (when frames
    /// > 0) and share of the elapsed time; then what no stage covers.
    std::string report(long frames = 0) const;

    /// A scope timed as a stage (the same as BT_PROFILE(name)); `name` must outlive the profiler.
    class Zone {
    public:
        explicit Zone(const char* name);
        ~Zone();
        Zone(const Zone&) = delete;
        Zone& operator=(const Zone&) = delete;
    };

private:
    struct Node {
        const char* name;
        int parent;
        std::vector<int> children;
        long calls = 0;
        double seconds = 0;
    };
    static void enterHook(const char* name);
    static void leaveHook();
    void enter(const char* name);
    void leave();

    using Clock = std::chrono::steady_clock;
    std::thread::id m_thread;
    Clock::time_point m_start;
    std::vector<Node> m_nodes;  // 0: the root
    std::vector<std::pair<int, Clock::time_point>> m_stack;
    int m_current = 0;
    void (*m_previousEnter)(const char*) = nullptr;
    void (*m_previousLeave)() = nullptr;
};

}  // namespace cgarods
