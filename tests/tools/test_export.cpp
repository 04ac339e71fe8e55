// The cgarods command's export and contact sheet (label render, with the command's tests): a run
// written as JSON lines is read back line by line and checked against the scene; files that
// cannot be written are refused; a value that is not finite is never written; the contact sheet
// is a PNG of the promised size.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "scene.h"

#ifndef CGAROD_CLI
#error "CGAROD_CLI (the cgarods command) is set by tests/CMakeLists.txt"
#endif

namespace cgarods::scene {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// A scratch folder of this process's own.
fs::path scratch() {
    const fs::path dir = fs::temp_directory_path() / ("cgarods_export_test_" + std::to_string(getpid()));
    fs::create_directories(dir);
    return dir;
}

// Runs the command with `args` (shell words), its output in `output`; returns its exit code.
// Mesa's process-lifetime allocations are no leaks (as for the command's other tests).
int command(const std::string& args, std::string& output) {
    const fs::path log = scratch() / "output.txt";
    const std::string line = "ASAN_OPTIONS=\"${ASAN_OPTIONS}:detect_leaks=0\" " + std::string(CGAROD_CLI) + " " + args + " > " +
                             log.string() + " 2>&1";
    const int status = std::system(line.c_str());
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    output = text.str();
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<json> readLines(const fs::path& file) {
    std::vector<json> lines;
    std::ifstream in(file);
    std::string line;
    while (std::getline(in, line)) lines.push_back(json::parse(line));
    return lines;
}

// Every rigid body type the scene format has, unnamed ones among them (the second beside a
// named "body1"), and two rods, one named.
const char* kScene = R"({
    "world": {"step": 0.02, "fixed_step": 0.005},
    "bodies": [
        {"name": "ground", "shape": {"type": "plane", "normal": [0, 0, 1], "offset": -0.5}},
        {"shape": {"type": "box", "half_extents": [0.1, 0.2, 0.3]}, "mass": 1, "position": [1, 0, 0.3], "angular_velocity": [0, 0, 5]},
        {"name": "body1", "shape": {"type": "sphere", "radius": 0.15}, "mass": 1, "position": [-1, 0, 0.5]},
        {"shape": {"type": "capsule", "radius": 0.05, "height": 0.3, "axis": "x"}, "position": [0, 1, 0.2]},
        {"name": "drum", "shape": {"type": "cylinder", "radius": 0.1, "height": 0.4, "axis": "y"}, "position": [0, -1, 0.2]},
        {"name": "cone", "shape": {"type": "cone", "radius": 0.2, "height": 0.5}, "position": [1, 1, 0.3]},
        {"name": "hull", "shape": {"type": "hull", "points": [[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0], [0, 0, 0.2]]},
         "position": [-1, -1, 0]}
    ],
    "rods": [
        {"mesh": {"length": 0.4, "width": 0.04, "cells_along": 4}, "material": {"E": 1e6}, "position": [-0.2, 0, 0.3]},
        {"name": "beam", "mesh": {"length": 0.3, "width": 0.03, "cells_along": 3, "order": "linear"}, "material": {"E": 1e6},
         "position": [-0.15, 0.3, 0.4]}
    ]
})";

fs::path writeScene() {
    const fs::path file = scratch() / "export_scene.json";
    std::ofstream(file) << kScene;
    return file;
}

double norm(const json& v) {
    double s = 0;
    for (const json& x : v) s += x.get<double>() * x.get<double>();
    return std::sqrt(s);
}

// What went through Bullet's numbers (float or double Bullet) comes back to their precision.
const double kTol = 1e3 * std::numeric_limits<btScalar>::epsilon();

void expectVec(const json& v, double x, double y, double z) {
    ASSERT_TRUE(v.is_array() && v.size() == 3) << v;
    EXPECT_NEAR(v[0].get<double>(), x, kTol);
    EXPECT_NEAR(v[1].get<double>(), y, kTol);
    EXPECT_NEAR(v[2].get<double>(), z, kTol);
}

// Each test (a process of its own under ctest) leaves no scratch files behind.
class Export : public ::testing::Test {
protected:
    void TearDown() override { fs::remove_all(scratch()); }
};

TEST_F(Export, AHeaderAndAFrameAStepReadBack) {
    const fs::path out = scratch() / "run.jsonl";
    std::string log;
    ASSERT_EQ(command("run " + writeScene().string() + " --seconds 0.1 --export " + out.string(), log), 0) << log;
    EXPECT_NE(log.find("exported 6 frames of 2 rods, 0 Cosserat rods and 7 bodies to " + out.string()), std::string::npos) << log;
    const std::vector<json> lines = readLines(out);
    // The header and a frame at t = 0 and after each of the 5 steps.
    ASSERT_EQ(lines.size(), 7u);
    const json& header = lines[0];
    EXPECT_DOUBLE_EQ(header.at("step").get<double>(), 0.02);

    // Rods: names (generated for the unnamed one), triangles indexing their nodes.
    const json& rods = header.at("rods");
    ASSERT_EQ(rods.size(), 2u);
    EXPECT_EQ(rods[0].at("name"), "rod0");
    EXPECT_EQ(rods[1].at("name"), "beam");
    std::vector<int> nodeCounts;
    for (const json& rod : rods) {
        const int n = rod.at("node_count").get<int>();
        nodeCounts.push_back(n);
        ASSERT_GT(n, 0);
        ASSERT_FALSE(rod.at("triangles").empty());
        for (const json& t : rod.at("triangles")) {
            ASSERT_EQ(t.size(), 3u);
            for (const json& i : t) {
                EXPECT_GE(i.get<int>(), 0);
                EXPECT_LT(i.get<int>(), n);
            }
            EXPECT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) << t;
        }
    }

    // Bodies: every one named (unique, generated for the unnamed) with its shape as Bullet has it.
    const json& bodies = header.at("bodies");
    ASSERT_EQ(bodies.size(), 7u);
    std::set<std::string> names;
    for (const json& b : bodies) {
        ASSERT_TRUE(b.at("name").is_string());
        EXPECT_FALSE(b.at("name").get<std::string>().empty());
        names.insert(b.at("name").get<std::string>());
        EXPECT_TRUE(b.at("shape").at("type").is_string()) << b;
    }
    EXPECT_EQ(names.size(), bodies.size()) << "names are unique";
    EXPECT_EQ(bodies[1].at("name"), "body1_2");
    EXPECT_EQ(bodies[2].at("name"), "body1");
    EXPECT_EQ(bodies[3].at("name"), "body3");
    const json& plane = bodies[0].at("shape");
    EXPECT_EQ(plane.at("type"), "plane");
    expectVec(plane.at("normal"), 0, 0, 1);
    EXPECT_NEAR(plane.at("offset").get<double>(), -0.5, kTol);
    EXPECT_EQ(bodies[1].at("shape").at("type"), "box");
    expectVec(bodies[1].at("shape").at("half_extents"), 0.1, 0.2, 0.3);
    EXPECT_EQ(bodies[2].at("shape").at("type"), "sphere");
    EXPECT_NEAR(bodies[2].at("shape").at("radius").get<double>(), 0.15, kTol);
    const json& capsule = bodies[3].at("shape");
    EXPECT_EQ(capsule.at("type"), "capsule");
    EXPECT_NEAR(capsule.at("radius").get<double>(), 0.05, kTol);
    EXPECT_NEAR(capsule.at("height").get<double>(), 0.3, kTol);
    EXPECT_EQ(capsule.at("axis"), "x");
    const json& drum = bodies[4].at("shape");
    EXPECT_EQ(drum.at("type"), "cylinder");
    EXPECT_NEAR(drum.at("radius").get<double>(), 0.1, kTol);
    EXPECT_NEAR(drum.at("height").get<double>(), 0.4, kTol);
    EXPECT_EQ(drum.at("axis"), "y");
    const json& cone = bodies[5].at("shape");
    EXPECT_EQ(cone.at("type"), "cone");
    EXPECT_NEAR(cone.at("radius").get<double>(), 0.2, kTol);
    EXPECT_NEAR(cone.at("height").get<double>(), 0.5, kTol);
    EXPECT_EQ(cone.at("axis"), "z");
    EXPECT_EQ(bodies[6].at("shape").at("type"), "hull");
    ASSERT_EQ(bodies[6].at("shape").at("points").size(), 4u);
    expectVec(bodies[6].at("shape").at("points")[1], 0.2, 0, 0);

    // Frames: times from 0 up by a step, every rod's nodes, every body's pose.
    double last = -1;
    for (size_t f = 1; f < lines.size(); ++f) {
        const json& frame = lines[f];
        const double t = frame.at("t").get<double>();
        EXPECT_NEAR(t, 0.02 * double(f - 1), 1e-12);
        EXPECT_GT(t, last);
        last = t;
        ASSERT_EQ(frame.at("rods").size(), rods.size());
        for (size_t r = 0; r < rods.size(); ++r) {
            EXPECT_EQ(frame["rods"][r].at("name"), rods[r].at("name"));
            const json& nodes = frame["rods"][r].at("nodes");
            ASSERT_EQ(static_cast<int>(nodes.size()), nodeCounts[r]);
            for (const json& x : nodes) {
                ASSERT_EQ(x.size(), 3u);
                for (const json& c : x) ASSERT_TRUE(c.is_number()) << x;
            }
        }
        ASSERT_EQ(frame.at("bodies").size(), bodies.size());
        for (size_t b = 0; b < bodies.size(); ++b) {
            const json& body = frame["bodies"][b];
            EXPECT_EQ(body.at("name"), bodies[b].at("name"));
            ASSERT_EQ(body.at("position").size(), 3u);
            ASSERT_EQ(body.at("rotation").size(), 4u);
            EXPECT_NEAR(norm(body.at("rotation")), 1.0, kTol);
        }
    }
    // What moved: the first rod falls, the spinning box turns about z (w first: [cos, 0, 0, sin]).
    EXPECT_LT(lines.back()["rods"][0]["nodes"][0][2].get<double>(), lines[1]["rods"][0]["nodes"][0][2].get<double>());
    const json& q = lines.back()["bodies"][1]["rotation"];
    EXPECT_NEAR(std::atan2(q[3].get<double>(), q[0].get<double>()) * 2, 5 * 0.1, std::max(1e-6, kTol)) << q;
    expectVec(lines[1]["bodies"][1]["position"], 1, 0, 0.3);
}

// A Cosserat rod: its section in the header, each node's motor (location and unit quaternion,
// w first, on the last frame's side) in every frame.
TEST_F(Export, CosseratRodsWriteTheirSectionAndEveryNodesMotor) {
    const fs::path scene = scratch() / "cosserat.json", out = scratch() / "cosserat.jsonl";
    {
        std::ofstream s(scene);
        s << R"({"world": {"fixed_step": 0.016666666666666666}, "rods": [{"name": "c", "model": "cosserat", "from": [0, 0, 1], "to": [1, 0, 1],
                 "segments": 8, "section": {"type": "rectangle", "width": 0.02, "height": 0.01}, "material": {"E": 1e6}, "clamps": [0]}]})";
    }
    std::string log;
    ASSERT_EQ(command("run " + scene.string() + " --seconds 0.5 --export " + out.string(), log), 0) << log;
    EXPECT_NE(log.find("exported 31 frames of 0 rods, 1 Cosserat rods and 0 bodies"), std::string::npos) << log;
    const std::vector<json> lines = readLines(out);
    ASSERT_EQ(lines.size(), 32u);
    const json& c = lines[0].at("cosserat_rods").at(0);
    EXPECT_EQ(c.at("name"), "c");
    EXPECT_EQ(c.at("node_count"), 9);
    EXPECT_EQ(c.at("section"), json({{"type", "rectangle"}, {"width", 0.02}, {"height", 0.01}}));
    for (size_t f = 1; f < lines.size(); ++f) {
        const json& motors = lines[f].at("cosserat_rods").at(0).at("motors");
        ASSERT_EQ(motors.size(), 9u);
        for (const json& m : motors) {
            ASSERT_EQ(m.size(), 7u);
            const double w = m[3], x = m[4], y = m[5], z = m[6];
            EXPECT_NEAR(w * w + x * x + y * y + z * z, 1.0, 1e-9);
        }
        if (f > 1) {  // each node's quaternion on the last frame's side
            const json& last = lines[f - 1].at("cosserat_rods").at(0).at("motors");
            for (size_t i = 0; i < 9; ++i) {
                double dot = 0;
                for (size_t k = 3; k < 7; ++k) dot += double(motors[i][k]) * double(last[i][k]);
                EXPECT_GT(dot, 0) << "frame " << f << " node " << i;
            }
        }
    }
    // The rod sags under gravity: its tip's frame has turned and it is lower; the clamp's has not.
    const json& end = lines.back().at("cosserat_rods").at(0).at("motors");
    EXPECT_NEAR(double(end[0][3]), 1.0, 1e-12);
    EXPECT_LT(double(end[8][3]), 0.999);
    EXPECT_LT(double(end[8][2]), 0.99);
}

TEST_F(Export, RefusesAFileItCannotWriteBeforeRunning) {
    std::string log;
    const std::string file = (scratch() / "no_such_folder" / "run.jsonl").string();
    EXPECT_EQ(command("run tilted_plane --seconds 0.1 --export " + file, log), 2) << log;
    EXPECT_NE(log.find("--export: " + file + ": cannot be written"), std::string::npos) << log;
    EXPECT_EQ(log.find("summary:"), std::string::npos) << "nothing ran:\n" << log;
}

TEST_F(Export, AFailedWriteIsARunError) {
    if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
    std::string log;
    EXPECT_EQ(command("run tilted_plane --seconds 0.1 --export /dev/full", log), 1) << log;
    EXPECT_NE(log.find("--export: /dev/full: write failed"), std::string::npos) << log;
}

TEST_F(Export, NeverWritesANumberThatIsNotFinite) {
    const auto scene = Scene::load(writeScene().string());
    const fs::path out = scratch() / "nan.jsonl";
    FrameExport exporter(out.string(), *scene);
    exporter.frame(*scene);
    scene->bodies()[2]->getWorldTransform().setOrigin(btVector3(0, std::numeric_limits<btScalar>::quiet_NaN(), 0));
    try {
        exporter.frame(*scene);
        FAIL() << "a NaN was exported";
    } catch (const ExportError& e) {
        EXPECT_NE(std::string(e.what()).find("t = 0 s: body 'body1'"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("is not finite"), std::string::npos) << e.what();
    }
    EXPECT_EQ(exporter.frames(), 1);
    exporter.close();
    EXPECT_EQ(readLines(out).size(), 2u) << "the header and the good frame, nothing of the bad one";
}

// The PNG's size from its IHDR chunk.
bool pngSize(const fs::path& file, int& width, int& height) {
    std::ifstream in(file, std::ios::binary);
    unsigned char b[24] = {};
    if (!in.read(reinterpret_cast<char*>(b), sizeof b) || b[1] != 'P' || b[2] != 'N' || b[3] != 'G') return false;
    width = b[16] << 24 | b[17] << 16 | b[18] << 8 | b[19];
    height = b[20] << 24 | b[21] << 16 | b[22] << 8 | b[23];
    return true;
}

TEST_F(Export, AContactSheetHasARowACameraAndAColumnAFrame) {
    std::string log;
    const fs::path sheet = scratch() / "sheet.png";
    const int code = command("run tilted_plane --seconds 0.2 --sheet " + sheet.string() + " --sheet-frames 3 --width 64 --height 48", log);
    if (code == 2 && log.find("CGAROD_WITH_VIDEO=OFF") != std::string::npos) GTEST_SKIP() << "built without video";
    ASSERT_EQ(code, 0) << log;
    EXPECT_NE(log.find("contact sheet: 3 frames from 2 cameras, tiles of 64 x 48, to " + sheet.string()), std::string::npos) << log;
    int w = 0, h = 0;
    ASSERT_TRUE(pngSize(sheet, w, h));
    EXPECT_EQ(w, 3 * 64 + 2 * 2);
    EXPECT_EQ(h, 2 * 48 + 2);

    // With a video: one renderer for both (the same size), or one each (the video's 640 x 480).
    const fs::path video = scratch() / "video.avi";
    ASSERT_EQ(command("run tilted_plane --seconds 0.2 --fps 10 --record " + video.string() + " --sheet " + sheet.string() +
                          " --width 64 --height 48",
                      log),
              0)
        << log;
    EXPECT_NE(log.find("recorded 3 frames of 64 x 48"), std::string::npos) << log;
    ASSERT_TRUE(pngSize(sheet, w, h));
    EXPECT_EQ(w, 8 * 64 + 7 * 2);
    ASSERT_EQ(command("run tilted_plane --seconds 0.2 --fps 10 --record " + video.string() + " --sheet " + sheet.string(), log), 0)
        << log;
    EXPECT_NE(log.find("recorded 3 frames of 640 x 480"), std::string::npos) << log;
    EXPECT_NE(log.find("tiles of 320 x 240"), std::string::npos) << log;
    ASSERT_TRUE(pngSize(sheet, w, h));
    EXPECT_EQ(w, 8 * 320 + 7 * 2);
    EXPECT_EQ(h, 2 * 240 + 2);

    // Bad sheets are refused before anything runs.
    EXPECT_EQ(command("run tilted_plane --seconds 0.1 --sheet " + (scratch() / "sheet.jpg").string(), log), 2) << log;
    EXPECT_NE(log.find("not a .png file"), std::string::npos) << log;
    EXPECT_EQ(command("run tilted_plane --seconds 0.1 --sheet-frames 3", log), 2) << log;  // needs --sheet
}

}  // namespace
}  // namespace cgarods::scene
