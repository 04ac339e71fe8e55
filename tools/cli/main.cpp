// The cgarods command: run a scene (headless), describe it, list the bundled demos.
//
//   cgarods run SCENE [--seconds S] [--stats out.csv] [--record out.mp4] [--png-every N]
//                     [--width W --height H] [--fps F]
//   cgarods info SCENE
//   cgarods list
//
// SCENE is a scene file or the name of a bundled demo (cgarods list). Exit codes: 0 ok, 1 a
// simulation error (a rod went unstable), 2 bad input (the command line or the scene).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "scene.h"

#ifndef CGAROD_DEMO_DIR
#error "CGAROD_DEMO_DIR is set by tools/CMakeLists.txt"
#endif

namespace fs = std::filesystem;
using cgarods::scene::Scene;

namespace {

// A demo's name (its file's stem in the demo folder), or the path as given.
std::string scenePath(const std::string& scene) {
    const fs::path demo = fs::path(CGAROD_DEMO_DIR) / (scene + ".json");
    if (!fs::exists(scene) && fs::exists(demo)) return demo.string();
    return scene;
}

std::string firstLine(const std::string& text) { return text.substr(0, text.find('\n')); }

int list() {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(CGAROD_DEMO_DIR))
        if (entry.path().extension() == ".json") files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
        std::string description;
        try {
            description = Scene::load(f.string())->description();
        } catch (const std::exception& e) {
            description = std::string("(does not load: ") + e.what() + ")";
        }
        std::printf("%-16s %s\n", f.stem().c_str(), firstLine(description).c_str());
    }
    return 0;
}

int info(const std::string& file) {
    const auto scene = Scene::load(scenePath(file));
    std::printf("%s\n%s\n", scenePath(file).c_str(), scene->description().c_str());
    std::printf("world: step %.6g s, fixed substep %.6g s (at most %d a step)\n", scene->step(), scene->fixedStep(),
                scene->maxSubsteps());
    std::printf("rigid bodies: %zu, FCL obstacles: %d, rods: %zu\n", scene->bodies().size(), scene->obstacleCount(),
                scene->rods().size());
    for (size_t k = 0; k < scene->rods().size(); ++k) {
        const cgarods::Rod& rod = scene->rods()[k]->rod();
        const cgarods::RodSettings& s = rod.settings();
        std::printf("  rod %zu: %d nodes, %d %s elements, %.4g kg, stable step %.3g s (%d rod steps a substep)\n", k,
                    rod.nodeCount(), s.mesh().elementCount(), s.mesh().order == cgarods::ElementOrder::Linear ? "linear" : "quadratic",
                    s.totalMass(), rod.maxStableTimeStep(true),
                    static_cast<int>(std::ceil(scene->fixedStep() / (0.9 * rod.maxStableTimeStep(true)))));
    }
    const auto& c = scene->camera();
    std::printf("camera: at (%.3g %.3g %.3g) looking at (%.3g %.3g %.3g), fov %.3g degrees\n", c.position.x, c.position.y,
                c.position.z, c.target.x, c.target.y, c.target.z, c.fovDegrees);
    return 0;
}

struct RunOptions {
    double seconds = -1;
    std::string stats, record;
    int pngEvery = 0, width = 0, height = 0;
    double fps = 0;
};

int run(const std::string& file, const RunOptions& o) {
    if (!o.record.empty() || o.pngEvery > 0 || o.width > 0 || o.height > 0 || o.fps > 0) {
        std::fprintf(stderr, "cgarods: --record, --png-every, --width, --height and --fps need the off-screen renderer, "
                             "which this build does not have yet\n");
        return 2;
    }
    const auto scene = Scene::load(scenePath(file));
    const double seconds = o.seconds >= 0 ? o.seconds : 5.0;
    std::ofstream stats;
    if (!o.stats.empty()) {
        stats.open(o.stats);
        if (!stats) {
            std::fprintf(stderr, "cgarods: --stats: cannot write %s\n", o.stats.c_str());
            return 2;
        }
        stats << "time,kinetic_energy,elastic_energy,max_penetration,rod_steps\n";
    }
    const int frames = static_cast<int>(std::lround(seconds / scene->step()));
    const bool terminal = isatty(fileno(stdout));
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    double maxPenetration = 0;
    int lastReport = -1;
    for (int f = 1; f <= frames; ++f) {
        scene->advance();
        maxPenetration = std::max(maxPenetration, scene->maxPenetration());
        if (stats)
            stats << scene->time() << ',' << scene->kineticEnergy() << ',' << scene->elasticEnergy() << ','
                  << scene->maxPenetration() << ',' << scene->world().rodSystem().lastRodSteps() << '\n';
        if (!scene->rodError().empty()) break;
        // Progress: a bar with the ETA on a terminal, a line every 10% otherwise.
        const int percent = 100 * f / std::max(1, frames);
        const double eta = elapsed() / f * (frames - f);
        if (terminal) {
            std::printf("\r[%-40s] %3d%%  t = %.2f s  ETA %.0f s ", std::string(static_cast<size_t>(percent * 40 / 100), '#').c_str(),
                        percent, scene->time(), eta);
            std::fflush(stdout);
        } else if (percent / 10 != lastReport / 10 || f == frames) {
            std::printf("%3d%%  t = %.2f s  wall %.1f s  ETA %.0f s\n", percent, scene->time(), elapsed(), eta);
            lastReport = percent;
        }
    }
    if (terminal) std::printf("\n");
    const double wall = elapsed();
    const std::string error = scene->rodError();
    std::printf("summary: %.3g s simulated in %d steps (%.6g s each), wall %.2f s, real-time factor %.3g\n", scene->time(),
                static_cast<int>(std::lround(scene->time() / scene->step())), scene->step(), wall,
                wall > 0 ? scene->time() / wall : 0.0);
    std::printf("energy: kinetic %.6g J, elastic %.6g J; deepest rod contact %.3g mm\n", scene->kineticEnergy(),
                scene->elasticEnergy(), 1e3 * maxPenetration);
    if (!error.empty()) {
        std::printf("simulation error: %s\n", error.c_str());
        return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"cgarods: elastic rods in conformal geometric algebra, in Bullet worlds"};
    app.require_subcommand(1);
    std::string scene;
    RunOptions o;
    CLI::App* runCmd = app.add_subcommand("run", "run a scene headless and print a summary");
    runCmd->add_option("scene", scene, "scene file or demo name")->required();
    runCmd->add_option("--seconds", o.seconds, "simulated seconds (default 5)")->check(CLI::NonNegativeNumber);
    runCmd->add_option("--stats", o.stats, "write per-step figures to this CSV file");
    runCmd->add_option("--record", o.record, "record a video (needs the renderer)");
    runCmd->add_option("--png-every", o.pngEvery, "write a PNG every N frames (needs the renderer)")->check(CLI::PositiveNumber);
    runCmd->add_option("--width", o.width, "frame width in pixels")->check(CLI::PositiveNumber);
    runCmd->add_option("--height", o.height, "frame height in pixels")->check(CLI::PositiveNumber);
    runCmd->add_option("--fps", o.fps, "video frame rate")->check(CLI::PositiveNumber);
    CLI::App* infoCmd = app.add_subcommand("info", "describe a scene");
    infoCmd->add_option("scene", scene, "scene file or demo name")->required();
    app.add_subcommand("list", "list the bundled demos");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? 0 : 2;
    }
    try {
        if (runCmd->parsed()) return run(scene, o);
        if (infoCmd->parsed()) return info(scene);
        return list();
    } catch (const cgarods::scene::SceneError& e) {
        std::fprintf(stderr, "cgarods: %s\n", e.what());
        return 2;
    } catch (const std::invalid_argument& e) {
        std::fprintf(stderr, "cgarods: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "cgarods: simulation error: %s\n", e.what());
        return 1;
    }
}
