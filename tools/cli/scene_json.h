// The scene reader's JSON layer (private to the cgarods command's scene library): a value with
// its path, every read checked and named in its error, unknown keys refused; the small readers
// that the tetrahedral and the Cosserat rods' parts of a scene share.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cga/elements.h"
#include "cgarods/rod/material.h"
#include "scene.h"

namespace cgarods::scene::reading {

using json = nlohmann::json;

inline std::string describe(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

// A JSON value with its path; every read is checked, and finish() refuses the keys nobody read.
class Node {
public:
    Node(const json& j, std::string path) : m_j(&j), m_path(std::move(path)) {}

    const std::string& path() const { return m_path; }
    [[noreturn]] void fail(const std::string& what) const { throw SceneError((m_path.empty() ? "(scene)" : m_path) + ": " + what); }

    std::string child(const std::string& key) const { return m_path.empty() ? key : m_path + "." + key; }
    bool has(const std::string& key) const {
        requireObject();
        return m_j->contains(key);
    }
    Node at(const std::string& key) const {
        requireObject();
        if (!m_j->contains(key)) Node(*m_j, child(key)).fail("missing");
        m_used.insert(key);
        return Node((*m_j)[key], child(key));
    }
    void requireObject() const {
        if (!m_j->is_object()) fail("must be an object");
    }

    double number(double lo, double hi, bool loOpen = false) const {
        if (!m_j->is_number()) fail("must be a number");
        const double v = m_j->get<double>();
        if (!std::isfinite(v) || (loOpen ? !(v > lo) : !(v >= lo)) || !(v <= hi))
            fail("must be in " + std::string(loOpen ? "(" : "[") + describe(lo) + ", " + describe(hi) + "], got " + describe(v));
        return v;
    }
    double number(const std::string& key, double fallback, double lo, double hi, bool loOpen = false) const {
        return has(key) ? at(key).number(lo, hi, loOpen) : fallback;
    }
    int integer(const std::string& key, int fallback, int lo, int hi) const {
        if (!has(key)) return fallback;
        const Node n = at(key);
        if (!n.m_j->is_number_integer()) n.fail("must be an integer");
        const long long v = n.m_j->get<long long>();
        if (v < lo || v > hi) n.fail("must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
        return static_cast<int>(v);
    }
    bool boolean(const std::string& key, bool fallback) const {
        if (!has(key)) return fallback;
        const Node n = at(key);
        if (!n.m_j->is_boolean()) n.fail("must be true or false");
        return n.m_j->get<bool>();
    }
    std::string text() const {
        if (!m_j->is_string()) fail("must be a string");
        return m_j->get<std::string>();
    }
    std::string text(const std::string& key, const std::string& fallback) const { return has(key) ? at(key).text() : fallback; }
    std::string choice(const std::string& key, const std::string& fallback, const std::vector<std::string>& options) const {
        const std::string v = text(key, fallback);
        for (const std::string& o : options)
            if (o == v) return v;
        std::string list;
        for (const std::string& o : options) list += (list.empty() ? "" : ", ") + o;
        Node(*m_j, child(key)).fail("unknown '" + v + "' (" + list + ")");
    }
    cga::Vec3 vec3(double lo = -1e9, double hi = 1e9) const {
        if (!m_j->is_array() || m_j->size() != 3) fail("must be an array of 3 numbers");
        double v[3];
        for (size_t k = 0; k < 3; ++k) v[k] = Node((*m_j)[k], m_path + "[" + std::to_string(k) + "]").number(lo, hi);
        return {v[0], v[1], v[2]};
    }
    cga::Vec3 vec3(const std::string& key, const cga::Vec3& fallback, double lo = -1e9, double hi = 1e9) const {
        return has(key) ? at(key).vec3(lo, hi) : fallback;
    }
    std::vector<Node> array(const std::string& key) const {
        std::vector<Node> out;
        if (!has(key)) return out;
        const Node n = at(key);
        if (!n.m_j->is_array()) n.fail("must be an array");
        for (size_t k = 0; k < n.m_j->size(); ++k) out.emplace_back((*n.m_j)[k], n.m_path + "[" + std::to_string(k) + "]");
        return out;
    }
    void finish() const {
        requireObject();
        for (auto it = m_j->begin(); it != m_j->end(); ++it)
            if (!m_used.count(it.key())) Node(it.value(), child(it.key())).fail("unknown key");
    }
    const json& raw() const { return *m_j; }

private:
    const json* m_j;
    std::string m_path;
    mutable std::set<std::string> m_used;
};

// A rotation: {"axis": [x, y, z], "degrees": a}.
inline btQuaternion rotation(const Node& parent) {
    if (!parent.has("rotation")) return btQuaternion::getIdentity();
    const Node r = parent.at("rotation");
    const cga::Vec3 axis = r.vec3("axis", {0, 0, 1});
    const double degrees = r.number("degrees", 0, -3600, 3600);
    r.finish();
    if (!(cga::norm(axis) > 0)) r.at("axis").fail("must not be zero");
    return btQuaternion(btVector3(btScalar(axis.x), btScalar(axis.y), btScalar(axis.z)).normalized(), btScalar(degrees * M_PI / 180));
}

inline btVector3 bt(const cga::Vec3& v) { return btVector3(btScalar(v.x), btScalar(v.y), btScalar(v.z)); }

inline std::string resolve(const std::string& baseDir, const std::string& file) {
    const std::filesystem::path p(file);
    return p.is_absolute() ? file : (std::filesystem::path(baseDir) / p).string();
}

// Each entry's name: its "name", or `prefix` and its index for an unnamed one, made unique
// against every name the list gives (an unnamed second entry beside a named "body1" becomes
// "body1_2"). A name given twice is refused where it is given the second time.
inline std::vector<std::string> entryNames(const std::vector<Node>& list, const std::string& prefix) {
    std::set<std::string> given, taken;
    for (const Node& n : list)
        if (n.has("name")) {
            const Node name = n.at("name");
            if (!given.insert(name.text()).second) name.fail("'" + name.text() + "' is taken");
        }
    std::vector<std::string> out;
    for (size_t k = 0; k < list.size(); ++k) {
        std::string name = list[k].has("name") ? list[k].at("name").text() : prefix + std::to_string(k);
        for (int n = 2; !list[k].has("name") && (given.count(name) || taken.count(name)); ++n)
            name = prefix + std::to_string(k) + "_" + std::to_string(n);
        taken.insert(name);
        out.push_back(name);
    }
    return out;
}


// A material {"E", "nu", "density", "alpha", "beta"}: each value through its own path,
// Material's own checks as the last word.
inline Material material(const Node& mat) {
    const double E = mat.at("E").number(0, 1e13, true);
    const double nu = mat.number("nu", 0.3, -0.999, 0.499);
    const double rho = mat.number("density", 1000, 0, 1e6, true);
    const double alpha = mat.number("alpha", 0, 0, 1e4), beta = mat.number("beta", 0, 0, 1);
    mat.finish();
    Material m;
    m.setYoungsModulus(E).setPoissonRatio(nu).setDensity(rho).setRayleighDamping(alpha, beta);
    return m;
}

}  // namespace cgarods::scene::reading
