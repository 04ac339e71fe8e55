// Scenes as JSON (label render, with the cgarods command's tests): bad scenes are refused with the
// JSON path of what is wrong, and nothing is built; good ones build what they say.
#include <gtest/gtest.h>

#include "scene.h"

namespace cgarods::scene {
namespace {

std::string refusal(const std::string& text) {
    try {
        Scene::parse(text, ".", "test.json");
    } catch (const SceneError& e) {
        return e.what();
    }
    return "(accepted)";
}

const char* kRod = R"({"mesh": {"length": 0.5, "width": 0.04, "cells_along": 4}, "material": {"E": 1e6}})";

TEST(Scene, MalformedScenesNameTheBadPath) {
    const std::string rod = kRod;
    struct Case {
        std::string text, expected;
    } cases[] = {
        {"{\"wrld\": {}}", "wrld: unknown key"},
        {"{\"world\": {\"gravty\": [0, 0, -9.81]}}", "world.gravty: unknown key"},
        {"{\"world\": {\"gravity\": [0, 0]}}", "world.gravity: must be an array of 3 numbers"},
        {"{\"world\": {\"step\": -1}}", "world.step: must be in (0, 1], got -1"},
        {"{\"rods\": [" + rod + ", {\"mesh\": {}, \"material\": {\"E\": -1}}]}", "rods[1].material.E: must be in (0, 1e+13], got -1"},
        {"{\"rods\": [{\"mesh\": {\"cells_along\": \"ten\"}, \"material\": {\"E\": 1e6}}]}", "rods[0].mesh.cells_along: must be an integer"},
        {"{\"rods\": [{\"mesh\": {}, \"material\": {\"E\": 1e6, \"nu\": 0.5}}]}", "rods[0].material.nu: must be in [-0.999, 0.499], got 0.5"},
        {"{\"rods\": [{\"mesh\": {}}]}", "rods[0].material: missing"},
        {"{\"rods\": [{\"mesh\": {}, \"material\": {\"E\": 1e6}, \"warping\": \"twist\"}]}",
         "rods[0].warping: unknown 'twist' (none, vertex, element)"},
        {"{\"rods\": [{\"mesh\": {\"length\": 0.5}, \"material\": {\"E\": 1e6}, \"pins\": [{\"min\": [9, 9, 9]}]}]}",
         "rods[0].pins[0]: selects no node of the rod's mesh"},
        {"{\"rods\": [{\"mesh\": {}, \"material\": {\"E\": 1e6}, \"attachments\": [{\"body\": \"crate\", \"nodes\": {}}]}]}",
         "rods[0].attachments[0].body: no body named 'crate'"},
        {"{\"bodies\": [{\"shape\": {\"type\": \"cube\"}}]}",
         "bodies[0].shape.type: unknown 'cube' (box, sphere, capsule, cylinder, cone, plane, hull)"},
        {"{\"bodies\": [{\"shape\": {\"type\": \"sphere\", \"radius\": 0.1}, \"mass\": -2}]}", "bodies[0].mass: must be in [0, 1e+09], got -2"},
        {"{\"bodies\": [{\"shape\": {\"type\": \"sphere\", \"radius\": 0.1}, \"velocity\": [1, 0, 0]}]}",
         "bodies[0]: a static body (mass 0, not kinematic) cannot move"},
        {"{\"rods\": [{\"mesh\": {}, \"material\": {\"E\": 1e6}, \"implicit\": {\"tolerance\": 0}}]}",
         "rods[0].implicit.tolerance: must be in (0, 1], got 0"},
        {"{\"rods\": [{\"mesh\": {}, \"material\": {\"E\": 1e6}, \"implicit\": {\"scheme\": \"rk4\"}}]}",
         "rods[0].implicit.scheme: unknown 'rk4' (backward_euler, bdf2)"},
        {"{\"camera\": {\"follow\": \"rod7\"}}", "camera.follow: no rod named 'rod7'"},
        {"{\"recording\": {\"fps\": 0}}", "recording.fps: must be in (0, 1000], got 0"},
        {"{\"rods\": [{\"mesh\": {\"type\": \"tetgen\", \"node\": \"none.node\", \"ele\": \"none.ele\"}, \"material\": {\"E\": 1e6}}]}",
         "rods[0].mesh: "},
        {"[1, 2]", "(scene): must be an object"},
        {"{\"world\": ", "test.json: not JSON"},
    };
    for (const Case& c : cases) {
        const std::string m = refusal(c.text);
        std::printf("refused: %s\n", m.c_str());
        EXPECT_EQ(m.rfind(c.expected, 0), 0u) << "scene " << c.text << "\n  refused with: " << m << "\n  expected: " << c.expected;
    }
}

TEST(Scene, AGoodSceneBuildsWhatItSays) {
    const auto s = Scene::parse(R"({
        "description": "two bodies and a rod",
        "world": {"gravity": [0, 0, -1], "step": 0.01, "fixed_step": 0.0025},
        "bodies": [{"name": "ground", "shape": {"type": "plane"}},
                   {"name": "crate", "shape": {"type": "box", "half_extents": [0.1, 0.1, 0.1]}, "mass": 2, "position": [0, 0, 1]}],
        "rods": [{"name": "r", "mesh": {"length": 0.5, "width": 0.04, "cells_along": 4}, "material": {"E": 1e6, "alpha": 2},
                  "position": [0, 0, 0.5], "pins": [{"max": [0, 1, 1]}], "attachments": [{"body": "crate", "nodes": {"min": [0.5, -1, -1]}}],
                  "integrator": "implicit", "implicit": {"tolerance": 1e-4, "max_iterations": 8, "scheme": "bdf2", "quasi_newton": false,
                               "contact_damping_depth": 0.001, "friction_stretch": 2e-5,
                               "max_halvings": 2}}],
        "camera": {"position": [1, 2, 3], "target": [0, 0, 0.5], "fov": 60, "follow": "r"},
        "recording": {"file": "out.mp4", "width": 320, "height": 240, "fps": 25}
    })", ".", "good.json");
    EXPECT_EQ(s->description(), "two bodies and a rod");
    EXPECT_DOUBLE_EQ(s->step(), 0.01);
    EXPECT_DOUBLE_EQ(s->fixedStep(), 0.0025);
    EXPECT_EQ(s->maxSubsteps(), 5);
    ASSERT_EQ(s->bodies().size(), 2u);
    EXPECT_DOUBLE_EQ(double(s->bodies()[1]->getInvMass()), 0.5);
    ASSERT_EQ(s->rods().size(), 1u);
    EXPECT_EQ(s->rods()[0]->attachments().size(), 1u);
    const ImplicitSettings& implicit = s->rods()[0]->rod().implicitSettings();
    EXPECT_DOUBLE_EQ(implicit.tolerance, 1e-4);
    EXPECT_EQ(implicit.maxIterations, 8);
    EXPECT_EQ(implicit.scheme, ImplicitScheme::BDF2);
    EXPECT_FALSE(implicit.quasiNewton);
    EXPECT_TRUE(implicit.exactTangent);
    EXPECT_DOUBLE_EQ(implicit.contactDampingDepth, 0.001);
    EXPECT_DOUBLE_EQ(implicit.frictionStretch, 2e-5);
    EXPECT_EQ(implicit.maxHalvings, 2);
    EXPECT_EQ(s->camera().followRod, 0);
    EXPECT_EQ(s->recording().width, 320);
    EXPECT_DOUBLE_EQ(double(s->world().getGravity().z()), -1.0);
    for (int i = 0; i < 10; ++i) s->advance();
    EXPECT_NEAR(s->time(), 0.1, 1e-12);
    EXPECT_TRUE(s->rodError().empty());
}

}  // namespace
}  // namespace cgarods::scene
