// The cgarods command: run a scene (headless, recording a video off-screen when asked),
// describe it, list the bundled demos.
//
//   cgarods run SCENE [--seconds S] [--stats out.csv] [--record out.mp4] [--png-every N]
//                     [--width W --height H] [--fps F] [--threads N] [--profile]
//                     [--export out.jsonl] [--sheet out.png [--sheet-frames N]]
//   cgarods info SCENE
//   cgarods list
//
// SCENE is a scene file or the name of a bundled demo (cgarods list). Exit codes: 0 ok, 1 a
// simulation error (a rod went unstable), 2 bad input (the command line or the scene).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "cgarods/bullet/profile.h"
#include "scene.h"
#ifdef CGAROD_CLI_WITH_VIDEO
#include "cgarods/render/renderer.h"
#include "cgarods/video/video.h"
#endif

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
    std::printf("rigid bodies: %zu, FCL obstacles: %d, rods: %zu, Cosserat rods: %zu\n", scene->bodies().size(), scene->obstacleCount(),
                scene->rods().size(), scene->cosserats().size());
    for (size_t k = 0; k < scene->rods().size(); ++k) {
        const cgarods::Rod& rod = scene->rods()[k]->rod();
        const cgarods::RodSettings& s = rod.settings();
        std::printf("  rod %zu: %d nodes, %d %s elements, %.4g kg, stable step %.3g s (%d rod steps a substep)\n", k,
                    rod.nodeCount(), s.mesh().elementCount(), s.mesh().order == cgarods::ElementOrder::Linear ? "linear" : "quadratic",
                    s.totalMass(), rod.maxStableTimeStep(true),
                    static_cast<int>(std::ceil(scene->fixedStep() / (0.9 * rod.maxStableTimeStep(true)))));
    }
    for (size_t k = 0; k < scene->cosserats().size(); ++k) {
        const cgarods::CosseratRod& rod = scene->cosserats()[k]->rod();
        const cgarods::CosseratSettings& s = rod.settings();
        std::printf("  Cosserat rod '%s': %d nodes, %d segments, %.4g kg, one implicit step a substep\n",
                    scene->cosseratNames()[k].c_str(), rod.nodeCount(), rod.segmentCount(),
                    s.material.density() * s.section.area() * rod.segmentLength() * rod.segmentCount());
    }
    const auto& c = scene->camera();
    std::printf("camera: at (%.3g %.3g %.3g) looking at (%.3g %.3g %.3g), fov %.3g degrees\n", c.position.x, c.position.y,
                c.position.z, c.target.x, c.target.y, c.target.z, c.fovDegrees);
    return 0;
}

struct RunOptions {
    double seconds = -1;
    std::string stats, record, exportFile, sheet;
    int pngEvery = 0, width = 0, height = 0, sheetFrames = 8;
    double fps = 0;
    int threads = 1;
    bool profile = false;
};

// What a run renders: a video and its PNG stills, a contact sheet. Called at t = 0 and after
// every step; finish() once after the last (the run may have stopped early).
class Capture {
public:
    virtual ~Capture() = default;
    virtual void frame(Scene& scene) = 0;
    virtual void finish(Scene&) {}
    virtual std::string summary() const = 0;
};

#ifdef CGAROD_CLI_WITH_VIDEO
using cgarods::CameraView;
using cgarods::OffscreenRenderer;

// The scene's camera now (its target on the centre of the rod it follows).
CameraView sceneView(const Scene& scene) {
    CameraView view;
    const auto& c = scene.camera();
    view.position = c.position;
    view.target = c.followRod >= 0 ? scene.rodCentre(c.followRod) : c.followCosserat >= 0 ? scene.cosseratCentre(c.followCosserat) : c.target;
    view.fovDegrees = c.fovDegrees;
    return view;
}

// The scene as `view` sees it: width x height RGB, rows top to bottom (transient).
const std::vector<std::uint8_t>& render(OffscreenRenderer& renderer, Scene& scene, const CameraView& view) {
    renderer.begin(view);
    renderer.drawWorld(scene.world());
    renderer.drawTriangles(scene.obstacleTriangles(), {0.55f, 0.6f, 0.55f});
    return renderer.finish();
}

// A video and PNG stills, at the video's rate whatever the physics step.
class VideoCapture : public Capture {
public:
    VideoCapture(std::shared_ptr<OffscreenRenderer> renderer, const std::string& name, const std::string& record, int pngEvery,
                 double fps)
        : m_renderer(std::move(renderer)), m_pngEvery(pngEvery), m_name(name), m_interval(1.0 / fps) {
        if (!record.empty()) {
            m_video = std::make_unique<cgarods::VideoRecorder>(record, m_renderer->width(), m_renderer->height(), fps);
            m_pngDir = fs::path(record).parent_path();
        }
    }
    void frame(Scene& scene) override {
        while (scene.time() + 1e-9 >= m_next) {
            const std::vector<std::uint8_t>& rgb = render(*m_renderer, scene, sceneView(scene));
            if (m_video) m_video->addFrame(rgb.data(), 3);
            if (m_pngEvery > 0 && m_frames % m_pngEvery == 0) {
                char name[64];
                std::snprintf(name, sizeof name, "_%05d.png", m_frames);
                cgarods::writePng((m_pngDir / (m_name + name)).string(), rgb.data(), m_renderer->width(), m_renderer->height());
                ++m_pngs;
            }
            ++m_frames;
            m_next += m_interval;
        }
    }
    void finish(Scene&) override {
        if (m_video) m_video->close();
    }
    std::string summary() const override {
        std::string s = "recorded " + std::to_string(m_frames) + " frames of " + std::to_string(m_renderer->width()) + " x " +
                        std::to_string(m_renderer->height()) + " (" + m_renderer->rendererName() + ")";
        if (m_video) s += " to " + m_video->file();
        if (m_pngs) s += ", " + std::to_string(m_pngs) + " PNGs";
        return s;
    }

private:
    std::shared_ptr<OffscreenRenderer> m_renderer;
    std::unique_ptr<cgarods::VideoRecorder> m_video;
    int m_pngEvery, m_frames = 0, m_pngs = 0;
    std::string m_name;
    fs::path m_pngDir = ".";
    double m_interval, m_next = 0;
};

// A contact sheet: `columns` frames evenly spread over the run's `steps` (the first at t = 0,
// the last at its end), one row seen by the scene's camera and one by a side camera (looking
// along +y, level with the scene camera's target, as far from it as the scene camera is), the
// tiles 2 px apart in one PNG. A run that stops early gets its last state in the last column;
// the columns it did not reach stay dark.
class SheetCapture : public Capture {
public:
    SheetCapture(std::shared_ptr<OffscreenRenderer> renderer, const Scene& scene, std::string file, int columns, int steps)
        : m_renderer(std::move(renderer)), m_file(std::move(file)), m_done(static_cast<size_t>(columns), false) {
        for (int c = 0; c < columns; ++c)
            m_steps.push_back(columns == 1 ? steps : static_cast<int>(std::lround(double(c) * steps / (columns - 1))));
        const CameraView view = sceneView(scene);
        m_distance = cga::norm(view.position - view.target);
        if (!(m_distance > 1e-6)) m_distance = 2;
        m_width = columns * m_renderer->width() + (columns - 1) * kGap;
        m_height = 2 * m_renderer->height() + kGap;
        m_pixels.assign(static_cast<size_t>(3) * m_width * m_height, 64);
    }
    void frame(Scene& scene) override {
        const int step = static_cast<int>(std::lround(scene.time() / scene.step()));
        for (size_t c = 0; c < m_steps.size(); ++c)
            if (!m_done[c] && m_steps[c] == step) tile(scene, c);
    }
    void finish(Scene& scene) override {
        if (!m_done.back()) tile(scene, m_done.size() - 1);
        cgarods::writePng(m_file, m_pixels.data(), m_width, m_height);
    }
    std::string summary() const override {
        return "contact sheet: " + std::to_string(m_steps.size()) + (m_steps.size() == 1 ? " frame" : " frames") + " from 2 cameras, tiles of " +
               std::to_string(m_renderer->width()) + " x " + std::to_string(m_renderer->height()) + ", to " + m_file;
    }

private:
    static constexpr int kGap = 2;  // px between tiles

    void tile(Scene& scene, size_t column) {
        const CameraView front = sceneView(scene);
        CameraView side = front;
        side.position = front.target - cga::Vec3{0, m_distance, 0};
        copy(render(*m_renderer, scene, front), column, 0);
        copy(render(*m_renderer, scene, side), column, 1);
        m_done[column] = true;
    }
    // A tile's rows into the sheet, plain byte copies.
    void copy(const std::vector<std::uint8_t>& rgb, size_t column, int row) {
        const int w = m_renderer->width(), h = m_renderer->height();
        const size_t x0 = column * static_cast<size_t>(w + kGap), y0 = static_cast<size_t>(row) * static_cast<size_t>(h + kGap);
        for (int y = 0; y < h; ++y)
            std::memcpy(&m_pixels[3 * ((y0 + static_cast<size_t>(y)) * static_cast<size_t>(m_width) + x0)],
                        &rgb[3 * static_cast<size_t>(y) * static_cast<size_t>(w)], 3 * static_cast<size_t>(w));
    }

    std::shared_ptr<OffscreenRenderer> m_renderer;
    std::string m_file;
    std::vector<int> m_steps;
    std::vector<bool> m_done;
    double m_distance = 2;
    int m_width = 0, m_height = 0;
    std::vector<std::uint8_t> m_pixels;
};
#endif

int run(const std::string& file, const RunOptions& o) {
    const auto scene = Scene::load(scenePath(file));
    scene->world().rodSystem().setThreads(o.threads);
    scene->world().cosseratSystem().setThreads(o.threads);
    const double seconds = o.seconds >= 0 ? o.seconds : 5.0;
    const int frames = static_cast<int>(std::lround(seconds / scene->step()));
    // The files first: one that cannot be written stops the command before anything is made.
    if (!o.sheet.empty()) {
        const fs::path sheet(o.sheet), folder = sheet.has_parent_path() ? sheet.parent_path() : fs::path(".");
        std::string extension = sheet.extension().string();
        for (char& ch : extension) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
        const long long across = static_cast<long long>(o.sheetFrames) * (o.width > 0 ? o.width : 320);
        const char* why = extension != ".png" ? "not a .png file"
                          : !fs::is_directory(folder) ? "no such folder"
                          : across > 32768 ? "wider than 32768 pixels: fewer --sheet-frames or a smaller --width"
                                           : nullptr;
        if (why) {
            std::fprintf(stderr, "cgarods: --sheet: cannot write %s (%s)\n", o.sheet.c_str(), why);
            return 2;
        }
    }
    std::unique_ptr<cgarods::scene::FrameExport> exporter;
    if (!o.exportFile.empty()) {
        try {
            exporter = std::make_unique<cgarods::scene::FrameExport>(o.exportFile, *scene);
        } catch (const cgarods::scene::ExportError& e) {
            std::fprintf(stderr, "cgarods: --export: %s\n", e.what());
            return 2;
        }
    }
    // Recording: the command line's, else the scene's; no renderer (no EGL context) otherwise.
    const std::string record = !o.record.empty() ? o.record : scene->recording().file;
    std::vector<std::unique_ptr<Capture>> captures;
    if (!record.empty() || o.pngEvery > 0 || !o.sheet.empty()) {
#ifdef CGAROD_CLI_WITH_VIDEO
        // One renderer serves the video and the sheet when their sizes agree.
        std::shared_ptr<OffscreenRenderer> videoRenderer, sheetRenderer;
        const char* what = "record";
        try {
            if (!record.empty() || o.pngEvery > 0) {
                const int width = o.width > 0 ? o.width : scene->recording().width;
                const int height = o.height > 0 ? o.height : scene->recording().height;
                videoRenderer = std::make_shared<OffscreenRenderer>(width, height);
                videoRenderer->setStrainColouring(scene->recording().strainColours);
                captures.push_back(std::make_unique<VideoCapture>(videoRenderer, fs::path(scenePath(file)).stem().string(), record,
                                                                  o.pngEvery, o.fps > 0 ? o.fps : scene->recording().fps));
            }
            if (!o.sheet.empty()) {
                what = "make the contact sheet";
                const int width = o.width > 0 ? o.width : 320, height = o.height > 0 ? o.height : 240;
                if (videoRenderer && videoRenderer->width() == width && videoRenderer->height() == height) {
                    sheetRenderer = videoRenderer;
                } else {
                    sheetRenderer = std::make_shared<OffscreenRenderer>(width, height);
                    sheetRenderer->setStrainColouring(scene->recording().strainColours);
                }
                captures.push_back(std::make_unique<SheetCapture>(sheetRenderer, *scene, o.sheet, o.sheetFrames, frames));
            }
        } catch (const std::exception& e) {
            std::fprintf(stderr, "cgarods: cannot %s: %s\n", what, e.what());
            return 2;
        }
#else
        std::fprintf(stderr,
                     "cgarods: --record, --png-every and --sheet need the renderer, and this build has none (CGAROD_WITH_VIDEO=OFF)\n");
        return 2;
#endif
    }
    std::ofstream stats;
    if (!o.stats.empty()) {
        stats.open(o.stats);
        if (!stats) {
            std::fprintf(stderr, "cgarods: --stats: cannot write %s\n", o.stats.c_str());
            return 2;
        }
        stats << "time,kinetic_energy,elastic_energy,max_penetration,rod_steps\n";
    }
    // Time per stage: Bullet's and cgarods' profile zones, and the command's own below.
    std::unique_ptr<cgarods::StageProfiler> profiler;
    if (o.profile) profiler = std::make_unique<cgarods::StageProfiler>();
    const bool terminal = isatty(fileno(stdout));
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    // The deepest penetration over the run, measured from the geometry every frame (its cost is
    // timed and left out of the wall time: it is the command's check, not the simulation).
    cgarods::Penetration deepest;
    double deepestAt = 0, measureSeconds = 0;
    int lastReport = -1;
    std::string exportError;  // the export's failure, which stops the run
    auto captureFrame = [&] {
        if (!captures.empty()) {
            cgarods::StageProfiler::Zone zone("cgarods run: render and record");
            for (const auto& capture : captures) capture->frame(*scene);
        }
        if (exporter) {
            cgarods::StageProfiler::Zone zone("cgarods run: export");
            try {
                exporter->frame(*scene);
            } catch (const cgarods::scene::ExportError& e) {
                exportError = e.what();
            }
        }
    };
    captureFrame();  // the first frame, at t = 0
    for (int f = 1; f <= frames && exportError.empty(); ++f) {
        scene->advance();
        captureFrame();
        cgarods::StageProfiler::Zone zone("cgarods run: statistics and progress");
        const auto measureStart = std::chrono::steady_clock::now();
        const cgarods::Penetration now = scene->penetration();
        measureSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - measureStart).count();
        if (now.depth > deepest.depth) {
            deepest = now;
            deepestAt = scene->time();
        }
        if (stats)
            stats << scene->time() << ',' << scene->kineticEnergy() << ',' << scene->elasticEnergy() << ',' << now.depth << ','
                  << scene->world().rodSystem().lastRodSteps() << '\n';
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
    const double wall = elapsed() - measureSeconds;
    const std::string error = scene->rodError();
    // The files: the video closed, the sheet written, the export flushed (its write errors found).
    std::string fileError;
    for (const auto& capture : captures) {
        try {
            capture->finish(*scene);
        } catch (const std::exception& e) {
            if (fileError.empty()) fileError = e.what();
        }
    }
    if (exporter) {
        try {
            exporter->close();
        } catch (const cgarods::scene::ExportError& e) {
            if (exportError.empty()) exportError = e.what();
        }
    }
    std::printf("summary: %.3g s simulated in %d steps (%.6g s each), wall %.2f s, real-time factor %.3g\n", scene->time(),
                static_cast<int>(std::lround(scene->time() / scene->step())), scene->step(), wall,
                wall > 0 ? scene->time() / wall : 0.0);
    std::printf("energy: kinetic %.6g J, elastic %.6g J\n", scene->kineticEnergy(), scene->elasticEnergy());
    if (deepest.rod || deepest.cosserat)
        std::printf("deepest penetration %.3g mm at t = %.3g s (%s), measured from the geometry every frame (%.2f s, not "
                    "in the wall time)\n",
                    1e3 * deepest.depth, deepestAt, scene->describe(deepest).c_str(), measureSeconds);
    else
        std::printf("deepest penetration 0 mm: nothing overlapped in any frame (measured from the geometry, %.2f s)\n",
                    measureSeconds);
    for (const auto& capture : captures) std::printf("%s\n", capture->summary().c_str());
    if (exporter && exportError.empty())
        std::printf("exported %d frames of %zu rods, %zu Cosserat rods and %zu bodies to %s\n", exporter->frames(), scene->rods().size(),
                    scene->cosserats().size(), scene->bodies().size(), exporter->file().c_str());
    if (profiler) {
        const int threads = scene->world().rodSystem().threads();
        const int groups = scene->world().rodSystem().lastGroups();
        std::printf("profile: rods stepped on %d thread%s, in %d independent group%s in the last substep\n", threads,
                    threads == 1 ? "" : "s", groups, groups == 1 ? "" : "s");
        std::fputs(profiler->report(std::max(1, frames)).c_str(), stdout);
    }
    if (!error.empty()) std::printf("simulation error: %s\n", error.c_str());
    if (!exportError.empty()) std::fprintf(stderr, "cgarods: --export: %s\n", exportError.c_str());
    if (!fileError.empty()) std::fprintf(stderr, "cgarods: %s\n", fileError.c_str());
    return error.empty() && exportError.empty() && fileError.empty() ? 0 : 1;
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
    runCmd->add_option("--record", o.record, "record a video: .mp4 (MPEG-4) or .avi (MJPG)");
    runCmd->add_option("--png-every", o.pngEvery, "write every Nth video frame as a PNG (next to the video)")->check(CLI::PositiveNumber);
    runCmd->add_option("--width", o.width, "frame width in pixels (default: the scene's, 640; a contact sheet's tiles: 320)")->check(CLI::Range(16, 8192));
    runCmd->add_option("--height", o.height, "frame height in pixels (default: the scene's, 480; a contact sheet's tiles: 240)")->check(CLI::Range(16, 8192));
    runCmd->add_option("--threads", o.threads, "threads that step independent rods (default 1; 0: one per core)")
        ->check(CLI::Range(0, 1024));
    runCmd->add_option("--export", o.exportFile,
                       "write every step's rod nodes and body poses as JSON lines (demos/README.md, \"Export\")");
    CLI::Option* sheet =
        runCmd->add_option("--sheet", o.sheet, "write a contact sheet (PNG): frames over the run from the scene's camera and from the side");
    runCmd->add_option("--sheet-frames", o.sheetFrames, "frames (columns) of the contact sheet (default 8)")
        ->check(CLI::Range(1, 64))
        ->needs(sheet);
    runCmd->add_flag("--profile", o.profile, "print the time per pipeline stage (Bullet's and cgarods' stages)");
    runCmd->add_option("--fps", o.fps, "video frames per second, whatever the physics step (default: the scene's, 30)")
        ->check(CLI::Range(0.1, 1000.0));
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
