// StageProfiler: Bullet's profile hooks summing the time of every zone (see profile.h).
#include "cgarods/bullet/profile.h"

#include <LinearMath/btQuickprof.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace cgarods {

namespace {
StageProfiler* g_active = nullptr;
}

StageProfiler::StageProfiler() : m_thread(std::this_thread::get_id()), m_start(Clock::now()) {
    if (g_active) throw std::logic_error("StageProfiler: another profiler is active (Bullet's profile hooks are global)");
    m_nodes.push_back({"", -1, {}, 0, 0});
    m_previousEnter = btGetCurrentEnterProfileZoneFunc();
    m_previousLeave = btGetCurrentLeaveProfileZoneFunc();
    g_active = this;
    btSetCustomEnterProfileZoneFunc(&StageProfiler::enterHook);
    btSetCustomLeaveProfileZoneFunc(&StageProfiler::leaveHook);
}

StageProfiler::~StageProfiler() {
    btSetCustomEnterProfileZoneFunc(m_previousEnter);
    btSetCustomLeaveProfileZoneFunc(m_previousLeave);
    g_active = nullptr;
}

void StageProfiler::enterHook(const char* name) {
    if (g_active && std::this_thread::get_id() == g_active->m_thread) g_active->enter(name);
}

void StageProfiler::leaveHook() {
    if (g_active && std::this_thread::get_id() == g_active->m_thread) g_active->leave();
}

void StageProfiler::enter(const char* name) {
    int child = -1;
    for (int c : m_nodes[static_cast<size_t>(m_current)].children) {
        const char* n = m_nodes[static_cast<size_t>(c)].name;
        if (n == name || std::strcmp(n, name) == 0) {
            child = c;
            break;
        }
    }
    if (child < 0) {
        child = static_cast<int>(m_nodes.size());
        m_nodes.push_back({name, m_current, {}, 0, 0});
        m_nodes[static_cast<size_t>(m_current)].children.push_back(child);
    }
    m_stack.emplace_back(child, Clock::now());
    m_current = child;
}

void StageProfiler::leave() {
    if (m_stack.empty()) return;  // a zone entered before the profiler was made
    const auto [node, start] = m_stack.back();
    m_stack.pop_back();
    Node& n = m_nodes[static_cast<size_t>(node)];
    n.seconds += std::chrono::duration<double>(Clock::now() - start).count();
    ++n.calls;
    m_current = n.parent;
}

double StageProfiler::elapsed() const { return std::chrono::duration<double>(Clock::now() - m_start).count(); }

std::vector<StageProfiler::Stage> StageProfiler::stages() const {
    std::vector<Stage> out;
    // Pre-order: each stage followed by the stages inside it.
    std::vector<std::pair<int, int>> todo;  // node, depth
    const auto& top = m_nodes[0].children;
    for (auto it = top.rbegin(); it != top.rend(); ++it) todo.emplace_back(*it, 0);
    while (!todo.empty()) {
        const auto [node, depth] = todo.back();
        todo.pop_back();
        const Node& n = m_nodes[static_cast<size_t>(node)];
        out.push_back({n.name, depth, n.calls, n.seconds});
        for (auto it = n.children.rbegin(); it != n.children.rend(); ++it) todo.emplace_back(*it, depth + 1);
    }
    return out;
}

std::string StageProfiler::report(long frames) const {
    const double total = elapsed();
    std::string out;
    char line[256];
    std::snprintf(line, sizeof line, "%-52s %10s %11s %11s %7s\n", "stage", "calls", "total ms", frames > 0 ? "ms/frame" : "",
                  "share");
    out += line;
    double covered = 0;
    for (const Stage& s : stages()) {
        if (s.depth == 0) covered += s.seconds;
        const std::string name = std::string(static_cast<size_t>(2 * s.depth), ' ') + s.name;
        char perFrame[32] = "";
        if (frames > 0) std::snprintf(perFrame, sizeof perFrame, "%.4f", 1e3 * s.seconds / double(frames));
        std::snprintf(line, sizeof line, "%-52.52s %10ld %11.2f %11s %6.1f%%\n", name.c_str(), s.calls, 1e3 * s.seconds, perFrame,
                      total > 0 ? 100 * s.seconds / total : 0.0);
        out += line;
    }
    const double rest = std::max(0.0, total - covered);
    char perFrame[32] = "";
    if (frames > 0) std::snprintf(perFrame, sizeof perFrame, "%.4f", 1e3 * rest / double(frames));
    std::snprintf(line, sizeof line, "%-52s %10s %11.2f %11s %6.1f%%\n", "(outside any stage)", "", 1e3 * rest, perFrame,
                  total > 0 ? 100 * rest / total : 0.0);
    out += line;
    return out;
}

StageProfiler::Zone::Zone(const char* name) { btGetCurrentEnterProfileZoneFunc()(name); }
StageProfiler::Zone::~Zone() { btGetCurrentLeaveProfileZoneFunc()(); }

}  // namespace cgarods
