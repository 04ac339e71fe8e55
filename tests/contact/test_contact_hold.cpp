// Contacts that hold (label contact): the scenes users build, with dynamic bodies as well as
// static ones, and the penetration measured from the geometry (cgarods/bullet/penetration.h: node
// positions, surface triangles, body shapes and poses), never from the contacts that collision
// detection found. Each scene asserts the deepest true penetration over its whole run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cgarods/bullet/penetration.h"
#include "scene.h"

namespace cgarods::scene {
namespace {

// What a run showed, from the geometry of every frame.
struct Figures {
    double deepest = 0, at = 0;  // m, s
    std::string where;
    double maxSpeed = 0;  // fastest rod node over the run, m/s
    std::string error;
};

// Runs a scene for `seconds` and measures every frame after `from` seconds.
Figures run(Scene& s, double seconds, double from = 0) {
    Figures f;
    const int frames = static_cast<int>(std::lround(seconds / s.step()));
    for (int k = 0; k < frames; ++k) {
        s.advance();
        f.error = s.rodError();
        if (!f.error.empty()) break;
        for (const auto& rod : s.rods())
            for (int i = 0; i < rod->rod().nodeCount(); ++i) f.maxSpeed = std::max(f.maxSpeed, cga::norm(rod->rod().velocity(i)));
        if (s.time() + 1e-9 < from) continue;
        const Penetration p = measurePenetration(s.world());
        if (p.depth > f.deepest) {
            f.deepest = p.depth;
            f.at = s.time();
            f.where = s.describe(p);
        }
    }
    return f;
}

Figures runText(const std::string& text, double seconds, double from = 0) {
    auto s = Scene::parse(text, ".", "contact.json");
    return run(*s, seconds, from);
}

void report(const char* name, const Figures& f) {
    std::printf("%-34s deepest %.3g mm at %.2f s (%s); fastest node %.3g m/s%s%s\n", name, 1e3 * f.deepest, f.at,
                f.where.c_str(), f.maxSpeed, f.error.empty() ? "" : "; error: ", f.error.c_str());
}

void expectHolds(const char* name, const Figures& f, double bound = 0.002) {
    report(name, f);
    EXPECT_TRUE(f.error.empty()) << name << ": " << f.error;
    EXPECT_LE(f.deepest, bound) << name << ": " << f.where << " at " << f.at << " s";
}

const char* kGround = R"({"name": "ground", "shape": {"type": "plane", "normal": [0, 0, 1]}, "friction": 0.8})";

std::string rod(const std::string& name, double length, double width, int cells, const std::string& where,
                const std::string& extra = "", double E = 1e6) {
    char text[1024];
    std::snprintf(text, sizeof text,
                  R"({"name": "%s", "mesh": {"length": %g, "width": %g, "cells_along": %d}, "material": {"E": %g, "density": 1000, "alpha": 2}, %s%s})",
                  name.c_str(), length, width, cells, E, where.c_str(), extra.c_str());
    return text;
}

TEST(ContactHold, DefaultDemoRodStaysOutOfTheDynamicBoxes) {
    auto s = Scene::load((std::filesystem::path(CGAROD_DEMO_DIR) / "rod_on_boxes.json").string());
    expectHolds("rod_on_boxes (dynamic stack)", run(*s, 6.0));
}

// `rod_on_boxes` without the ball at substep `step`; given an integrator, its rod takes it with
// corotational warping.
std::unique_ptr<Scene> stackWithoutBall(double step, const char* integrator = nullptr) {
    std::ifstream in(std::filesystem::path(CGAROD_DEMO_DIR) / "rod_on_boxes.json");
    nlohmann::json scene = nlohmann::json::parse(in);
    nlohmann::json bodies = nlohmann::json::array();
    for (const auto& b : scene["bodies"])
        if (b["name"] != "ball") bodies.push_back(b);
    scene["bodies"] = bodies;
    scene["world"]["fixed_step"] = step;
    if (integrator) {
        scene["rods"][0]["integrator"] = integrator;
        scene["rods"][0]["warping"] = "element";
    }
    return Scene::parse(scene.dump(), CGAROD_DEMO_DIR, "rod_on_boxes_no_ball.json");
}

// The demo's explicit rod dropped on its stack without the ball, at Bullet's default 1/60 s
// substep. The rod's steps kick the middle box, which is free in them: it fell by g dt^2 a
// substep and yielded to the rod, and the rod followed it 27 mm in before Bullet's solver put the
// box back on the bottom one. The box now keeps to its supports in the rod's steps
// (BodySupport): nothing overlaps.
TEST(ContactHold, ExplicitRodStaysOnTheDynamicStackAtBulletsDefaultSubstep) {
    auto s = stackWithoutBall(1.0 / 60);
    ASSERT_EQ(s->rods()[0]->rod().settings().integrator(), Integrator::VerletIC);
    expectHolds("explicit rod on the stack, 1/60 s", run(*s, 3.0), 0.001);
}

// The same with the rod implicit: the middle box out of the solve while friction holds it on the
// bottom one, else its supports as stiff springs in it (implicit_newton_supports.cpp). Without
// them 1.07 mm at 1/240 s, 19.6 mm at 1/60 s.
TEST(ContactHold, ImplicitRodStaysOnTheDynamicStack) {
    for (const double step : {1.0 / 240, 1.0 / 60}) {
        auto s = stackWithoutBall(step, "implicit");
        char name[64];
        std::snprintf(name, sizeof name, "implicit rod on the stack, 1/%.0f s", 1 / step);
        expectHolds(name, run(*s, 3.0), step < 0.01 ? 0.0005 : 0.003);
    }
}

// A demo with every rod implicit and corotational.
// `implicit`, when given, is every rod's "implicit" object (the implicit step's settings).
std::unique_ptr<Scene> implicitCopy(const std::string& demo, const nlohmann::json& implicit = nullptr) {
    std::ifstream in(std::filesystem::path(CGAROD_DEMO_DIR) / (demo + ".json"));
    nlohmann::json scene = nlohmann::json::parse(in);
    for (auto& rod : scene["rods"]) {
        rod["integrator"] = "implicit";
        rod["warping"] = "element";
        if (!implicit.is_null()) rod["implicit"] = implicit;
    }
    return Scene::parse(scene.dump(), CGAROD_DEMO_DIR, demo + "_implicit.json");
}

// Counts a scene's rod steps that ended unconverged, every substep.
struct Convergence {
    std::vector<const Rod*> rods;
    int steps = 0, unconverged = 0;
    explicit Convergence(Scene& s) {
        for (const auto& r : s.rods()) rods.push_back(&r->rod());
        s.world().setInternalTickCallback(
            [](btDynamicsWorld* w, btScalar) {
                Convergence& c = *static_cast<Convergence*>(w->getWorldUserInfo());
                for (const Rod* rod : c.rods) {
                    ++c.steps;
                    if (!rod->lastStepConverged()) ++c.unconverged;
                }
            },
            this, false);
    }
};

// The default demo with its rod implicit: the rod on the dynamic stack, with friction (the
// rod's 1.0), held, and Newton converged in most steps. A contact whose normal force parting
// clamps to zero is out of Newton's matrix but for its friction, which the lagged Coulomb limit
// keeps acting (Rod::NewtonStep::pushing, clampedFriction): measured 11 of 240 steps unconverged
// in double Bullet and 8 in float (9 and 4 before the contact's precision bound and the free
// DOFs' order, which change the round-off). When friction's round-off off the tangent plane decided
// (a 1e-32 N normal part put the contact's spring k in the matrix half the time) it was 105-116,
// Newton converging linearly; out of the matrix with its friction too, the float steel bar under
// a box stalled (ImplicitCoupling.SteelBar...).
TEST(ContactHold, ImplicitDemoRodHoldsOnTheDynamicStack) {
    auto s = implicitCopy("rod_on_boxes");
    Convergence count(*s);
    expectHolds("rod_on_boxes, implicit rod", run(*s, 1.0));
    std::printf("  %d of %d steps unconverged\n", count.unconverged, count.steps);
    EXPECT_EQ(count.steps, 240);
    EXPECT_LE(10 * count.unconverged, count.steps);
}

// The pile of rods with every rod implicit, through the rods' landing on the ground and on each
// other (rod-rod contacts: about 1,800 couplings a rod). With eq. (20)'s damper, which jumps by
// c |v_n| where a node touches, Newton stalls there; grown over
// ImplicitSettings::contactDampingDepth it converges in most of those steps. At the demo's own
// 1/60 s substep (38 and 10 of 240 unconverged; the rods 0.73 and 0.67 mm into each other: they
// sank 10-12 mm at 1/60 s while the rod stepping first took the others' free flight,
// Rod::stateAtEvaluation).
TEST(ContactHold, ImplicitPileConvergesWhereTheContactDamperGrowsFromTouch) {
    int unconverged[2] = {0, 0}, steps = 0;
    for (int grown = 0; grown < 2; ++grown) {
        auto s = implicitCopy("many_rods", grown ? nlohmann::json::object() : nlohmann::json{{"contact_damping_depth", 0}});
        Convergence count(*s);
        expectHolds(grown ? "many_rods implicit" : "many_rods implicit, eq. (20)'s damper", run(*s, 0.5), 0.004);
        unconverged[grown] = count.unconverged;
        steps = count.steps;
    }
    std::printf("  %d rod steps: %d unconverged with eq. (20)'s damper, %d with it grown\n", steps, unconverged[0], unconverged[1]);
    EXPECT_EQ(steps, 240);
    EXPECT_LT(2 * unconverged[1], unconverged[0]);
    EXPECT_LE(5 * unconverged[1], steps);
}

// Both integrators: the implicit rods (the defaults) step in turn, each holding the ones after it
// where they are (Rod::stateAtEvaluation); with their free flight a box edge went 27 mm into the
// lowest rod.
TEST(ContactHold, PileOfRodsOnADynamicBox) {
    for (const char* integrator : {R"("verlet", "warping": "none")", R"("implicit")"}) {
        std::string rods;
        for (int k = 0; k < 6; ++k) {
            const bool across = k % 2;
            char where[240];
            std::snprintf(where, sizeof where,
                          R"("position": [%g, %g, %g], "rotation": {"axis": [0, 0, 1], "degrees": %d}, "integrator": %s)",
                          across ? 0.0 : -0.25, across ? -0.25 : 0.0, 0.28 + 0.06 * k, across ? 90 : 0, integrator);
            rods += (k ? ", " : "") + rod("r" + std::to_string(k), 0.5, 0.03, 5, where);
        }
        const std::string scene = std::string(R"({"bodies": [)") + kGround +
                                  R"(, {"name": "box", "shape": {"type": "box", "half_extents": [0.15, 0.15, 0.1]}, "mass": 5, "position": [0, 0, 0.1]}], "rods": [)" +
                                  rods + "]}";
        expectHolds((std::string("six rods on a 5 kg box, ") + integrator).c_str(), runText(scene, 3.0));
    }
}

TEST(ContactHold, BoxDroppedEdgeFirstAcrossACoarseRod) {
    const std::string scene = std::string(R"({"bodies": [)") + kGround +
                              R"(, {"name": "box", "shape": {"type": "box", "half_extents": [0.1, 0.15, 0.1]}, "mass": 5, "position": [0, 0, 0.25], "rotation": {"axis": [0, 1, 0], "degrees": 45}}], "rods": [)" +
                              rod("rod", 1.0, 0.04, 3, R"("position": [-0.43, 0, 0.02])") + "]}";
    expectHolds("5 kg box edge-first on a coarse rod", runText(scene, 1.5));
}

TEST(ContactHold, RodSpawnedInsideAStaticBoxIsPushedOut) {
    // The rod's middle 30 mm into the top of a static box: out within half a second, calmly.
    const std::string scene =
        R"({"bodies": [{"name": "box", "shape": {"type": "box", "half_extents": [0.1, 0.2, 0.1]}, "position": [0, 0, 0.11]}], "rods": [)" +
        rod("rod", 0.8, 0.04, 8, R"("position": [-0.4, 0, 0.2])") + "]}";
    expectHolds("rod spawned 30 mm inside a box", runText(scene, 1.5, 0.5));
    // Pushed out, not thrown: its middle is lifted at the recovery speed (0.5 m/s) and its free
    // ends swing down as it drapes over the box (1.4 m/s measured over the first 0.1 s, up to
    // 2.9 m/s with other contact damping); an explosion would be tens of m/s. The push-out is
    // over within 0.1 s.
    const Figures out = runText(scene, 0.1);
    report("  push-out", out);
    EXPECT_LT(out.maxSpeed, 5.0) << "pushed out with an explosion";
}

TEST(ContactHold, FastLightBallAgainstAPinnedRod) {
    const std::string scene =
        R"({"world": {"fixed_step": 0.001}, "bodies": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.03}, "mass": 0.1, "position": [0, -0.3, 0.5], "velocity": [0, 20, 0]}], "rods": [)" +
        rod("rod", 0.8, 0.02, 8, R"("position": [-0.4, 0, 0.5], "pins": [{"max": [0.001, 1, 1]}, {"min": [0.799, -1, -1]}], "sleeping": false)", "",
            1e7) +
        "]}";
    expectHolds("0.1 kg ball at 20 m/s", runText(scene, 0.2));
}

TEST(ContactHold, RodOverABoxEdgeOnACoarseMesh) {
    // The box's edge at x = 0 falls between the rod's nodes (quadratic, 1/6 m apart).
    const std::string scene =
        R"({"bodies": [{"name": "box", "shape": {"type": "box", "half_extents": [0.3, 0.2, 0.1]}, "position": [-0.3, 0, 0.1]}], "rods": [)" +
        rod("rod", 1.0, 0.04, 3, R"("position": [-0.58, 0, 0.225])", "", 3e6) + "]}";
    expectHolds("rod over a box edge, coarse mesh", runText(scene, 2.0));
}

TEST(ContactHold, RodOverAThinFin) {
    const std::string scene =
        R"({"bodies": [{"name": "fin", "shape": {"type": "box", "half_extents": [0.005, 0.2, 0.15]}, "position": [0, 0, 0.15]}], "rods": [)" +
        rod("rod", 0.8, 0.04, 4, R"("position": [-0.35, 0, 0.35])", "", 3e6) + "]}";
    expectHolds("rod over a 1 cm fin", runText(scene, 1.5));
}

TEST(ContactHold, HeavyBoxOnASoftRod) {
    const std::string scene = std::string(R"({"bodies": [)") + kGround +
                              R"(, {"name": "box", "shape": {"type": "box", "half_extents": [0.1, 0.1, 0.1]}, "mass": 10, "position": [0, 0, 0.142]}], "rods": [)" +
                              rod("rod", 0.8, 0.04, 8, R"("position": [-0.4, 0, 0.02])") + "]}";
    expectHolds("10 kg box on a soft rod", runText(scene, 2.0));
}

TEST(ContactHold, RoundShapesPressingARod) {
    // Each 2 kg, set down 2 mm above the rod's top (z = 0.04): the cone apex down (Bullet's cone
    // keeps its 0.04 m collision margin round the apex).
    struct Presser {
        const char* shape;
        double z;
    } pressers[] = {{R"({"type": "sphere", "radius": 0.05})", 0.092},
                    {R"({"type": "capsule", "radius": 0.03, "height": 0.2, "axis": "y"})", 0.072},
                    {R"({"type": "cone", "radius": 0.05, "height": 0.1, "axis": "z"})", 0.132}};
    for (const Presser& presser : pressers) {
        const char* shape = presser.shape;
        char where[128];
        std::snprintf(where, sizeof where, R"("position": [0, 0, %g], "rotation": {"axis": [1, 0, 0], "degrees": 180})", presser.z);
        const std::string body = std::string(R"({"name": "presser", "shape": )") + shape + R"(, "mass": 2, )" + where + "}";
        const std::string scene = std::string(R"({"bodies": [)") + kGround + ", " + body + R"(], "rods": [)" +
                                  rod("rod", 0.8, 0.04, 8, R"("position": [-0.4, 0, 0.02])") + "]}";
        expectHolds(shape, runText(scene, 1.0));
    }
}

// Face against face: a coarse rod dropped across another on the ground, where neither rod has a
// node over the other's face (quadratic cells, nodes 1/6 m apart: the upper's stations at y =
// -0.097 and 0.07 m beside the lower's 4 cm width, the lower's at x = 0 and 0.167 m beside the
// upper's). Only the edges crossing the faces hold it; on node spheres it fell through to the
// ground. It then rests on the lower rod at its surface (item 3: within 0.5 mm or 2% of the
// section, here 0.8 mm).
TEST(ContactHold, RodAcrossARodBetweenTheirNodes) {
    const std::string scene = std::string(R"({"bodies": [)") + kGround + R"(], "rods": [)" +
                              rod("lower", 1.0, 0.04, 3, R"("position": [-0.5, 0, 0.02])") + ", " +
                              rod("upper", 1.0, 0.04, 3, R"("position": [0.08, -0.43, 0.062], "rotation": {"axis": [0, 0, 1], "degrees": 90})") +
                              "]}";
    auto s = Scene::parse(scene, ".", "contact.json");
    expectHolds("rod across a rod, between nodes", run(*s, 1.5));
    const auto& rods = s->rods();
    const double gap = surfaceGap(*rods[1], *rods[0]);
    std::printf("  rest gap upper on lower %.3f mm\n", 1e3 * gap);
    EXPECT_LT(gap, std::max(0.0005, 0.02 * 0.04));
    EXPECT_GT(gap, -0.002);
}

// Every bundled demo, its first simulated second (the sanitizer pass runs it too): its true
// penetration within the bound (2 mm, or 5% of the section for sections over 4 cm), measured
// every frame.
class DemoContact : public ::testing::TestWithParam<std::string> {};

TEST_P(DemoContact, TruePenetrationWithinItsBound) {
    const std::filesystem::path file = std::filesystem::path(CGAROD_DEMO_DIR) / (GetParam() + ".json");
    std::string text;
    {
        std::ifstream in(file);
        text.assign(std::istreambuf_iterator<char>(in), {});
    }
#ifndef CGAROD_CONTACT_WITH_FCL
    if (text.find("\"obstacles\"") != std::string::npos) GTEST_SKIP() << "needs the FCL back-end";
#endif
    auto s = Scene::load(file.string());
    double section = INFINITY;
    for (const auto& rod : s->rods()) section = std::min(section, rod->section());
    for (const auto& rod : s->cosserats()) section = std::min(section, 2 * rod->contactRadius());
    const double bound = section > 0.04 ? 0.05 * section : 0.002;
    expectHolds(GetParam().c_str(), run(*s, 1.0), bound);
}

// cosserat_twist past its loop: the rod turned and brought in for 8 s keeps stepping (its
// Newton iteration started from twists extrapolated over the last two steps found another root
// of a step at 5.7 s, twice the elastic energy, and failed there).
TEST(DemoContact, CosseratTwistKeepsSteppingForEightSeconds) {
    auto s = Scene::load((std::filesystem::path(CGAROD_DEMO_DIR) / "cosserat_twist.json").string());
    const Figures f = run(*s, 8.0);
    report("cosserat_twist, 8 s", f);
    EXPECT_EQ(f.error, "");  // (nothing there to touch: no depth to check)
}

// cosserat_hose without friction (rod and bodies) for its 6 s: Newton's iteration across the
// contacts' on/off kinks with nothing to smooth them keeps converging (it once cycled for its
// 30 iterations and stopped the hose at 1.6 s).
TEST(DemoContact, AFrictionlessHoseKeepsStepping) {
    const std::filesystem::path file = std::filesystem::path(CGAROD_DEMO_DIR) / "cosserat_hose.json";
    std::ifstream in(file);
    nlohmann::json j = nlohmann::json::parse(in);
    for (auto& rod : j["rods"]) rod["friction"] = 0;
    for (auto& body : j["bodies"]) body["friction"] = 0;
    auto s = Scene::parse(j.dump(), file.parent_path().string(), "hose.json");
    const Figures f = run(*s, 6.0);
    report("frictionless cosserat_hose, 6 s", f);
    EXPECT_EQ(f.error, "");
    EXPECT_LT(f.deepest, 0.002);
}

INSTANTIATE_TEST_SUITE_P(EveryDemo, DemoContact,
                         ::testing::Values("ball_hits_rod", "cables", "cantilevers", "cosserat_cables", "cosserat_hose", "cosserat_twist",
                                           "fcl_mesh", "hanging_box", "many_rods", "mixed_rods", "rod_field", "rod_on_boxes", "tilted_plane",
                                           "twisted_rod"));

}  // namespace
}  // namespace cgarods::scene
