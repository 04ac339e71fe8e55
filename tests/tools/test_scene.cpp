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

// "model": "cosserat": every bad value named by its path, the rod built as it says.
TEST(Scene, CosseratRodsNameTheBadPathAndBuildWhatTheySay) {
    const std::string head = R"({"bodies": [{"name": "crate", "shape": {"type": "box", "half_extents": [0.1, 0.1, 0.1]}, "mass": 1}], "rods": [)";
    const std::string good = R"({"model": "cosserat", "from": [0, 0, 1], "to": [1, 0, 1], "segments": 10, "section": {"type": "circle", "diameter": 0.02}, "material": {"E": 1e7})";
    auto with = [&](const std::string& extra) { return head + good + extra + "}]}"; };
    struct Case {
        std::string text, expected;
    } cases[] = {
        {head + R"({"model": "beam"}]})", "rods[0].model: unknown 'beam' (tetrahedral, cosserat)"},
        {head + R"({"model": "cosserat", "section": {"type": "circle", "diameter": 0.02}, "material": {"E": 1e7}, "to": [1, 0, 0]}]})",
         "rods[0].from: missing"},
        {head + R"({"model": "cosserat", "from": [0, 0, 0], "to": [0, 0, 0], "section": {"type": "circle", "diameter": 0.02}, "material": {"E": 1e7}}]})",
         "rods[0].to: must not be the same point as \"from\""},
        {head + R"({"model": "cosserat", "from": [0, 0, 0], "to": [1, 0, 0], "section": {"type": "square"}, "material": {"E": 1e7}}]})",
         "rods[0].section.type: unknown 'square' (circle, rectangle)"},
        {head + R"({"model": "cosserat", "from": [0, 0, 0], "to": [1, 0, 0], "section": {"type": "rectangle", "width": 0.02}, "material": {"E": 1e7}}]})",
         "rods[0].section.height: missing"},
        {with(R"(, "segments": 0)"), "rods[0].segments: must be in [1, 100000], got 0"},
        {with(R"(, "clamps": [11])"), "rods[0].clamps[0]: must be in [-11, 10], got 11"},
        {with(R"(, "pins": [0.5])"), "rods[0].pins[0]: must be an integer node index"},
        {with(R"(, "attachments": [{"node": -1, "body": "box"}])"), "rods[0].attachments[0].body: no body named 'box'"},
        {with(R"(, "attachments": [{"node": -1}])"), "rods[0].attachments[0].body: missing"},
        {with(R"(, "loads": [{"force": [0, 0, 1]}, {"nodes": [3], "force": [1, 0, 0]}])"), "rods[0].loads[1].nodes: node 3 is loaded by rods[0].loads[0] already"},
        {with(R"(, "loads": [{"nodes": [], "force": [1, 0, 0]}])"), "rods[0].loads[0].nodes: selects no node"},
        {with(R"(, "motors": [{"node": 2, "axis": [0, 0, 0]}])"), "rods[0].motors[0].axis: must not be zero"},
        {with(R"(, "mesh": {})"), "rods[0].mesh: unknown key"},
        {with(R"(, "contact_stiffness": -1)"), "rods[0].contact_stiffness: must be in [0, 1e+12], got -1"},
    };
    for (const Case& c : cases) {
        const std::string m = refusal(c.text);
        std::printf("refused: %s\n", m.c_str());
        EXPECT_EQ(m.rfind(c.expected, 0), 0u) << "scene " << c.text << "\n  refused with: " << m << "\n  expected: " << c.expected;
    }
    const auto s = Scene::parse(head + R"({"name": "c", "model": "cosserat", "from": [0, 0, 1], "to": [0, 0, 0.5], "segments": 10,
        "section": {"type": "rectangle", "width": 0.02, "height": 0.01}, "material": {"E": 1e7, "density": 500}, "clamps": [0],
        "attachments": [{"node": -1, "body": "crate", "orientation": false}], "loads": [{"nodes": [4, 5], "torque": [0, 0, 0.1]}],
        "friction": 0.3}], "camera": {"follow": "c"}})", ".", "good.json");
    ASSERT_EQ(s->cosserats().size(), 1u);
    const CosseratBody& c = *s->cosserats()[0];
    EXPECT_EQ(s->cosseratNames()[0], "c");
    EXPECT_EQ(c.rod().nodeCount(), 11);
    EXPECT_TRUE(c.rod().isClamped(0));
    ASSERT_EQ(c.attachments().size(), 1u);
    EXPECT_EQ(c.attachments()[0].node, 10);
    EXPECT_FALSE(c.attachments()[0].orientation);
    EXPECT_NEAR(double(c.getFriction()), 0.3, 1e-7);  // a btScalar: float in Bullet's float build
    EXPECT_DOUBLE_EQ(c.contactRadius(), 0.005);
    EXPECT_NEAR(c.rod().positions().back().z, 0.5, 1e-12);
    EXPECT_EQ(s->camera().followCosserat, 0);
    for (int i = 0; i < 10; ++i) s->advance();
    EXPECT_TRUE(s->rodError().empty()) << s->rodError();
    EXPECT_GT(s->kineticEnergy(), 0);
}

}  // namespace
}  // namespace cgarods::scene
