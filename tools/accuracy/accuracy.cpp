// Run time against error: the sweep of integrator x time step x element order x mesh x warping
// on four reference problems (problems.h), with Bullet's own deformables on the same meshes in
// the same run, one at a time on one thread so the timings compare.
//
//   build/tools/accuracy/cgarods_accuracy [--quick] [--fine] [--no-peers] [--cosserat-only]
//                                [--problems static,frequency,elastica,rest] [--out DIR]
//
// Writes DIR/accuracy.csv (every point), DIR/accuracy_<problem>.png (error against wall time per
// simulated second, log-log, Pareto front marked) and DIR/accuracy.md (for each problem and
// error level 10%, 5%, 1%: the cheapest cgarods configuration and the cheapest Bullet one that
// reach it, and their ratio). tools/accuracy.sh runs it into tools/accuracy/results (README).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "plot.h"
#include "problems.h"

using namespace cgarods;
using namespace cgarods::accuracy;

namespace {

struct Point {
    Problem problem;
    std::string method;  // "cgarods linear", "cgarods quadratic", "cgarods cosserat" or the peer's name
    std::string mesh, config;
    Outcome outcome;
};

const std::vector<double> kLevels{0.10, 0.05, 0.01};

std::string csvField(const std::string& s) {
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
}

// The cheapest point of `points` (for one problem) whose method passes `keep` and whose error is
// at most `level`, or null.
template <class Keep>
const Point* cheapest(const std::vector<Point>& points, double level, Keep keep) {
    const Point* best = nullptr;
    for (const Point& p : points)
        if (p.outcome.ok && keep(p) && p.outcome.error <= level && (!best || p.outcome.wallPerSecond < best->outcome.wallPerSecond))
            best = &p;
    return best;
}

bool isOurs(const Point& p) { return p.method.rfind("cgarods", 0) == 0; }

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"cgarods_accuracy: run time against error of cgarods rods and Bullet's deformables"};
    bool quick = false, noPeers = false, fine = false, cosseratOnly = false;
    std::string problemList = "static,frequency,elastica,rest", out = "accuracy";
    app.add_flag("--quick", quick, "a few points per problem (a smoke run)");
    app.add_flag("--no-peers", noPeers, "only cgarods");
    app.add_flag("--fine", fine, "also the linear 80x4x4 mesh (Bullet's deformables take minutes a point there)");
    app.add_flag("--cosserat-only", cosseratOnly, "only the Cosserat rods (no tetrahedral rods, no Bullet)");
    app.add_option("--problems", problemList, "comma-separated: static, frequency, elastica, rest");
    app.add_option("--out", out, "output folder (made if missing)");
    CLI11_PARSE(app, argc, argv);

    std::vector<Problem> problems;
    std::stringstream list(problemList);
    for (std::string item; std::getline(list, item, ',');) {
        bool found = false;
        for (Problem p : {Problem::Static, Problem::Frequency, Problem::Elastica, Problem::Rest})
            if (item == name(p)) problems.push_back(p), found = true;
        if (!found) {
            std::fprintf(stderr, "cgarods_accuracy: --problems: unknown problem '%s'\n", item.c_str());
            return 2;
        }
    }
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
        std::fprintf(stderr, "cgarods_accuracy: --out: cannot make %s: %s\n", out.c_str(), ec.message().c_str());
        return 2;
    }

    // The sweep: every mesh with every configuration (warping per vertex only at the two
    // cheapest, the slow Verlet step only without warping), Bullet's on the linear meshes.
    std::vector<MeshChoice> meshes = {{ElementOrder::Linear, 10, 1},    {ElementOrder::Linear, 20, 2},
                                      {ElementOrder::Linear, 40, 2},    {ElementOrder::Quadratic, 3, 1},
                                      {ElementOrder::Quadratic, 5, 1},
                                      {ElementOrder::Quadratic, 10, 1}, {ElementOrder::Quadratic, 20, 2}};
    if (fine) meshes.insert(meshes.begin() + 3, {ElementOrder::Linear, 80, 4});
    std::vector<RodChoice> choices = {{Integrator::VerletIC, Warping::None, 0.3, 0}};
    for (Warping w : {Warping::None, Warping::PerElement}) {
        choices.push_back({Integrator::VerletIC, w, 0.9, 0});
        choices.push_back({Integrator::ExplicitIC, w, 0.9, 0});
        choices.push_back({Integrator::Implicit, w, 0, 16e-3});
        choices.push_back({Integrator::Implicit, w, 0, 4e-3});
        choices.push_back({Integrator::Implicit, w, 0, 1e-3});
        for (double dt : {16e-3, 4e-3, 1e-3}) choices.push_back({Integrator::Implicit, w, 0, dt, ImplicitScheme::BDF2});
    }
    choices.push_back({Integrator::VerletIC, Warping::PerVertex, 0.9, 0});
    choices.push_back({Integrator::Implicit, Warping::PerVertex, 0, 4e-3});
    std::vector<peers::PeerModel> models{peers::PeerModel::SoftBody, peers::PeerModel::DeformableLinearElasticity,
                                         peers::PeerModel::DeformableCorotated};
    std::vector<double> peerSteps{16e-3, 4e-3, 1e-3, 2.5e-4};
    // Bullet's steps per mesh: the shortest only where it stays affordable (Bullet's corotated
    // force is explicit and needs it; see bullet_peers.h).
    auto peerStepsFor = [&](const MeshChoice& m) {
        std::vector<double> steps;
        for (double dt : peerSteps)
            if (dt >= 1e-3 || m.along * m.across <= 40) steps.push_back(dt);
        return steps;
    };
    if (quick) {
        meshes = {{ElementOrder::Linear, 10, 1}, {ElementOrder::Quadratic, 5, 1}};
        choices = {{Integrator::VerletIC, Warping::None, 0.9, 0},
                   {Integrator::VerletIC, Warping::PerElement, 0.9, 0},
                   {Integrator::Implicit, Warping::None, 0, 4e-3}};
        peerSteps = {1e-3};
    }
    if (noPeers) models.clear();
    // The Cosserat rod (issue 16) on the same beam: segments by step and integrator (Verlet at
    // 0.9 of its stable step, set by the section's rotary inertia against its shear stiffness).
    std::vector<CosseratChoice> cosserat;
    for (int segments : {5, 10, 20}) {
        for (double dt : {1.0 / 60, 4e-3}) cosserat.push_back({segments, CosseratIntegrator::Implicit, dt});
        cosserat.push_back({segments, CosseratIntegrator::Verlet, 0, 0.9});
    }
    if (quick) cosserat = {{10, CosseratIntegrator::Implicit, 1.0 / 60}};
    if (cosseratOnly) meshes.clear();

    std::vector<Point> points;
    const std::string csvPath = out + "/accuracy.csv";
    std::ofstream csv(csvPath);
    if (!csv) {
        std::fprintf(stderr, "cgarods_accuracy: cannot write %s\n", csvPath.c_str());
        return 2;
    }
    csv << "problem,method,mesh,configuration,nodes,dt_s,steps,ok,error,wall_s_per_simulated_s,amplitude_decay_per_period,message\n";
    auto add = [&](Point p) {
        const Outcome& o = p.outcome;
        csv << name(p.problem) << ',' << csvField(p.method) << ',' << csvField(p.mesh) << ',' << csvField(p.config) << ','
            << o.nodes << ',' << o.dt << ',' << o.steps << ',' << (o.ok ? 1 : 0) << ',' << o.error << ',' << o.wallPerSecond << ',';
        if (std::isfinite(o.decay)) csv << o.decay;
        csv << ',' << csvField(o.message) << '\n';
        csv.flush();
        std::printf("%-9s %-24s %-18s %-42s %s %9.3g s/s  %s\n", name(p.problem), p.method.c_str(), p.mesh.c_str(), p.config.c_str(),
                    o.ok ? "error" : "FAILED", o.wallPerSecond, o.ok ? (std::to_string(100 * o.error) + " %").c_str() : o.message.c_str());
        std::fflush(stdout);
        points.push_back(std::move(p));
    };
    for (Problem problem : problems) {
        for (const MeshChoice& m : meshes) {
            const std::string method = m.order == ElementOrder::Linear ? "cgarods linear" : "cgarods quadratic";
            for (const RodChoice& c : choices) {
                // The linear model cannot bend far: without warping the elastica is run once per
                // mesh (it stays far off whatever the step).
                if (problem == Problem::Elastica && c.warping == Warping::None && !(c.integrator == Integrator::VerletIC && c.dtFactor > 0.5))
                    continue;
                add({problem, method, describe(m), describe(c), runRod(problem, m, c)});
            }
            if (m.order != ElementOrder::Linear) continue;
            for (peers::PeerModel model : models)
                for (double dt : peerStepsFor(m)) {
                    char config[64];
                    std::snprintf(config, sizeof config, "dt %.3g ms", 1e3 * dt);
                    add({problem, peers::name(model), describe(m), config, runPeer(problem, m, model, dt)});
                }
        }
    }

    for (Problem problem : problems) {
        if (problem == Problem::Rest) continue;  // no contact yet
        for (const CosseratChoice& c : cosserat) {
            char mesh[32];
            std::snprintf(mesh, sizeof mesh, "%d segments", c.segments);
            add({problem, "cgarods cosserat", mesh, describe(c), runCosserat(problem, c)});
        }
    }

    // Plots and tables.
    std::ofstream md(out + "/accuracy.md");
    md << "| problem | error at most | cheapest cgarods configuration | s per simulated s | cheapest Bullet body (btSoftBody or btDeformableBody) | s per "
          "simulated s | cgarods faster by |\n|---|---|---|---|---|---|---|\n";
    for (Problem problem : problems) {
        std::vector<Point> mine;
        for (const Point& p : points)
            if (p.problem == problem) mine.push_back(p);
        struct Style {
            std::array<int, 3> rgb;
            PlotSeries::Marker marker;
        };
        const std::map<std::string, Style> styles{
            {"cgarods linear", {{31, 119, 180}, PlotSeries::Marker::Circle}},
            {"cgarods quadratic", {{214, 39, 40}, PlotSeries::Marker::Square}},
            {"cgarods cosserat", {{255, 127, 14}, PlotSeries::Marker::Circle}},
            {"softbody", {{127, 127, 127}, PlotSeries::Marker::Cross}},
            {"deformable-linear", {{44, 160, 44}, PlotSeries::Marker::Triangle}},
            {"deformable-corotated", {{148, 103, 189}, PlotSeries::Marker::Diamond}}};
        LogLogPlot plot;
        plot.title = std::string("cgarods and Bullet deformables: ") + name(problem) + " problem";
        plot.xLabel = "wall seconds per simulated second";
        plot.yLabel = "relative error";
        plot.guides = kLevels;
        for (const auto& [method, style] : styles) {
            PlotSeries s{method, style.rgb, style.marker, {}};
            for (const Point& p : mine)
                if (p.method == method && p.outcome.ok && p.outcome.wallPerSecond > 0)
                    s.points.emplace_back(p.outcome.wallPerSecond, std::max(p.outcome.error, 1e-5));
            if (!s.points.empty()) plot.series.push_back(s);
        }
        // Pareto front: points no other point beats in both time and error.
        for (const Point& p : mine) {
            if (!p.outcome.ok) continue;
            bool dominated = false;
            for (const Point& q : mine)
                dominated = dominated || (q.outcome.ok && q.outcome.wallPerSecond <= p.outcome.wallPerSecond &&
                                          q.outcome.error <= p.outcome.error &&
                                          (q.outcome.wallPerSecond < p.outcome.wallPerSecond || q.outcome.error < p.outcome.error));
            if (!dominated) plot.front.emplace_back(p.outcome.wallPerSecond, std::max(p.outcome.error, 1e-5));
        }
        writePlot(out + "/accuracy_" + name(problem) + ".png", plot);
        // The levels, then the best error any Bullet configuration reached (equal error).
        std::vector<double> levels = kLevels;
        const Point* bestBullet = nullptr;
        for (const Point& p : mine)
            if (p.outcome.ok && !isOurs(p) && (!bestBullet || p.outcome.error < bestBullet->outcome.error)) bestBullet = &p;
        if (bestBullet) levels.push_back(bestBullet->outcome.error);
        for (double level : levels) {
            const Point* ours = cheapest(mine, level, isOurs);
            const Point* bullet = cheapest(mine, level, [](const Point& p) { return !isOurs(p); });
            char row[512];
            auto cell = [](const Point* p) {
                return p ? p->method + ", " + p->mesh + ", " + p->config + " (" + std::to_string(100 * p->outcome.error).substr(0, 4) + "%)"
                         : std::string("none reaches it");
            };
            auto cost = [](const Point* p) { return p ? std::to_string(p->outcome.wallPerSecond).substr(0, 7) : std::string("-"); };
            std::string ratio = ours && bullet ? std::to_string(bullet->outcome.wallPerSecond / ours->outcome.wallPerSecond) : "-";
            if (ratio != "-") ratio = ratio.substr(0, ratio.find('.') + 2) + "x";
            char levelText[64];
            std::snprintf(levelText, sizeof levelText, level == levels.back() && bestBullet ? "%.3g%% (Bullet's best)" : "%g%%", 100 * level);
            std::snprintf(row, sizeof row, "| %s | %s | %s | %s | %s | %s | %s |\n", name(problem), levelText, cell(ours).c_str(),
                          cost(ours).c_str(), cell(bullet).c_str(), cost(bullet).c_str(), ratio.c_str());
            md << row;
        }
    }
    // The integrators' numerical damping: every frequency run's amplitude lost a period.
    md << "\n| frequency: method | mesh | configuration | frequency error | amplitude lost a period | s per simulated s |\n"
          "|---|---|---|---|---|---|\n";
    for (const Point& p : points) {
        if (p.problem != Problem::Frequency || !p.outcome.ok || !std::isfinite(p.outcome.decay)) continue;
        char row[512];
        std::snprintf(row, sizeof row, "| %s | %s | %s | %.2f%% | %.1f%% | %.4g |\n", p.method.c_str(), p.mesh.c_str(), p.config.c_str(),
                      100 * p.outcome.error, 100 * p.outcome.decay, p.outcome.wallPerSecond);
        md << row;
    }
    md.close();
    std::printf("\nwrote %s, %s/accuracy_*.png, %s/accuracy.md\n\n", csvPath.c_str(), out.c_str(), out.c_str());
    std::ifstream table(out + "/accuracy.md");
    std::printf("%s", std::string(std::istreambuf_iterator<char>(table), {}).c_str());
    return 0;
}
