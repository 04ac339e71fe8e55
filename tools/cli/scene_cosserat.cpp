// A scene's Cosserat rod (scene_cosserat.h; the format in demos/README.md, "Cosserat rods").
#include "scene_cosserat.h"

#include <map>

namespace cgarods::scene {

using reading::Node;

namespace {

// A node index: 0 the first, -1 the last (counted from the end when negative).
int nodeIndex(const Node& n, int count) {
    const nlohmann::json& j = n.raw();
    if (!j.is_number_integer()) n.fail("must be an integer node index (negative: from the end)");
    const long long v = j.get<long long>();
    if (v < -count || v >= count)
        n.fail("must be in [" + std::to_string(-count) + ", " + std::to_string(count - 1) + "], got " + std::to_string(v));
    return static_cast<int>(v < 0 ? count + v : v);
}

std::vector<int> nodeList(const Node& parent, const std::string& key, int count) {
    std::vector<int> out;
    for (const Node& n : parent.array(key)) out.push_back(nodeIndex(n, count));
    return out;
}

CosseratSection section(const Node& s) {
    const std::string type = s.choice("type", "circle", {"circle", "rectangle"});
    CosseratSection out = type == "circle" ? CosseratSection::circle(s.at("diameter").number(0, 10, true))
                                           : CosseratSection::rectangle(s.at("width").number(0, 10, true), s.at("height").number(0, 10, true));
    s.finish();
    return out;
}

// loads[]: {"nodes": [..] (all when left out), "force": [..], "torque": [..]}, a dead load spread
// evenly on the nodes. A node takes part in one load only.
void loads(const Node& r, CosseratRod& rod) {
    std::map<int, std::string> taken;
    for (const Node& l : r.array("loads")) {
        std::vector<int> nodes = nodeList(l, "nodes", rod.nodeCount());
        if (!l.has("nodes"))
            for (int i = 0; i < rod.nodeCount(); ++i) nodes.push_back(i);
        if (nodes.empty()) l.at("nodes").fail("selects no node");
        for (int i : nodes)
            if (!taken.emplace(i, l.path()).second) l.at("nodes").fail("node " + std::to_string(i) + " is loaded by " + taken[i] + " already");
        const cga::Vec3 force = l.vec3("force", {0, 0, 0}, -1e9, 1e9), torque = l.vec3("torque", {0, 0, 0}, -1e9, 1e9);
        l.finish();
        rod.setLoad(nodes, force, torque);
    }
}

// motors[]: a screw motion of one node's whole motor, turning at angular_velocity (rad/s) about
// the axis through point and moving along it at linear_velocity (m/s), as the tetrahedral rods'.
void motors(const Node& r, CosseratRod& rod) {
    for (const Node& mo : r.array("motors")) {
        const int node = nodeIndex(mo.at("node"), rod.nodeCount());
        const cga::Vec3 axis = mo.vec3("axis", {1, 0, 0}), point = mo.vec3("point", cga::location(rod.motors()[size_t(node)]));
        if (!(cga::norm(axis) > 0)) mo.at("axis").fail("must not be zero");
        const double w = mo.number("angular_velocity", 0, -1e4, 1e4), v = mo.number("linear_velocity", 0, -1e3, 1e3);
        mo.finish();
        const cga::Vec3 u = (1.0 / cga::norm(axis)) * axis;
        rod.drive(node, [u, point, w, v](double t) {
            const cga::Motor toOrigin = cga::toMotor(cga::translator(-1.0 * point));
            const cga::Motor back = cga::toMotor(cga::translator(point + (v * t) * u));
            return back * cga::toMotor(cga::rotor(u, w * t)) * toOrigin;
        });
    }
}

}  // namespace

std::unique_ptr<CosseratBody> readCosseratRod(const Node& r, const std::function<btRigidBody*(const Node&)>& body) {
    CosseratSettings settings;
    settings.segments = r.integer("segments", 20, 1, 100000);
    settings.section = section(r.at("section"));
    settings.material = reading::material(r.at("material"));
    const cga::Vec3 from = r.at("from").vec3(), to = r.at("to").vec3();
    if (!(cga::norm(to - from) > 0)) r.at("to").fail("must not be the same point as \"from\"");
    CosseratRod rod = CosseratRod::between(from, to, settings);
    for (int i : nodeList(r, "clamps", rod.nodeCount())) rod.clamp(i);
    for (int i : nodeList(r, "pins", rod.nodeCount())) rod.pin(i);
    loads(r, rod);
    motors(r, rod);
    auto out = std::make_unique<CosseratBody>(std::move(rod));
    out->setFriction(btScalar(r.number("friction", 0.5, 0, 10)));
    out->setContactStiffness(r.number("contact_stiffness", 0, 0, 1e12));
    out->setContactDampingRatio(r.number("contact_damping", 1, 0, 100));
    if (r.has("gravity")) out->setGravity(reading::bt(r.at("gravity").vec3(-1e4, 1e4)));
    for (const Node& a : r.array("attachments")) {
        const int node = nodeIndex(a.at("node"), out->rod().nodeCount());
        btRigidBody* b = body(a.at("body"));
        out->attach(node, b, a.boolean("orientation", true));
        a.finish();
    }
    r.finish();
    return out;
}

}  // namespace cgarods::scene
