// Scenes: the JSON reader (paths in every message, unknown keys refused) and the builder.
#include "scene.h"

#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "cgarods/rod/sphere_tree.h"
#include "cgarods_reference/nodes.h"
#include "scene_cosserat.h"
#include "scene_json.h"
#ifdef CGAROD_SCENE_WITH_FCL
#include "cgarods/fcl/environment.h"
#endif

namespace cgarods::scene {

namespace {

using namespace reading;

// A node selector in the rod's mesh coordinates (before placement): a box {"min": [..], "max": [..]}.
std::vector<int> selectNodes(const Node& n, const TetMesh& mesh) {
    const cga::Vec3 lo = n.vec3("min", {-1e9, -1e9, -1e9}), hi = n.vec3("max", {1e9, 1e9, 1e9});
    n.finish();
    std::vector<int> out = reference::nodesWhere(mesh, reference::inBox(lo, hi));
    if (out.empty()) n.fail("selects no node of the rod's mesh");
    return out;
}

}  // namespace

struct Scene::Impl {
    static btCollisionShape* shape(Scene& s, const Node& n) {
        const std::string type = n.choice("type", "", {"box", "sphere", "capsule", "cylinder", "cone", "plane", "hull"});
        auto axisOf = [&] { return n.choice("axis", "z", {"x", "y", "z"}); };
        std::unique_ptr<btCollisionShape> made;
        if (type == "box") {
            made = std::make_unique<btBoxShape>(bt(n.at("half_extents").vec3(1e-6, 1e6)));
        } else if (type == "sphere") {
            made = std::make_unique<btSphereShape>(btScalar(n.at("radius").number(0, 1e6, true)));
        } else if (type == "capsule" || type == "cylinder" || type == "cone") {
            const double r = n.at("radius").number(0, 1e6, true), h = n.at("height").number(0, 1e6, true);
            const std::string a = axisOf();
            const btScalar R = btScalar(r), H = btScalar(h);
            if (type == "capsule")
                made = a == "x" ? std::unique_ptr<btCollisionShape>(new btCapsuleShapeX(R, H))
                       : a == "y" ? std::unique_ptr<btCollisionShape>(new btCapsuleShape(R, H))
                                  : std::unique_ptr<btCollisionShape>(new btCapsuleShapeZ(R, H));
            else if (type == "cylinder")
                made = a == "x" ? std::unique_ptr<btCollisionShape>(new btCylinderShapeX(btVector3(H / 2, R, R)))
                       : a == "y" ? std::unique_ptr<btCollisionShape>(new btCylinderShape(btVector3(R, H / 2, R)))
                                  : std::unique_ptr<btCollisionShape>(new btCylinderShapeZ(btVector3(R, R, H / 2)));
            else
                made = a == "x" ? std::unique_ptr<btCollisionShape>(new btConeShapeX(R, H))
                       : a == "y" ? std::unique_ptr<btCollisionShape>(new btConeShape(R, H))
                                  : std::unique_ptr<btCollisionShape>(new btConeShapeZ(R, H));
        } else if (type == "plane") {
            const cga::Vec3 normal = n.vec3("normal", {0, 0, 1});
            if (!(cga::norm(normal) > 0)) n.at("normal").fail("must not be zero");
            made = std::make_unique<btStaticPlaneShape>(bt(normal).normalized(), btScalar(n.number("offset", 0, -1e6, 1e6)));
        } else {  // hull
            auto hull = std::make_unique<btConvexHullShape>();
            const std::vector<Node> points = n.array("points");
            if (points.size() < 4) n.fail("points: a hull needs at least 4");
            for (const Node& p : points) hull->addPoint(bt(p.vec3()));
            made = std::move(hull);
        }
        n.finish();
        btCollisionShape* raw = made.get();
        s.m_shapes.push_back(std::move(made));
        return raw;
    }

    static void bodies(Scene& s, const Node& root) {
        const std::vector<Node> list = root.array("bodies");
        const std::vector<std::string> names = entryNames(list, "body");
        for (size_t k = 0; k < list.size(); ++k) {
            const Node& b = list[k];
            const std::string& name = names[k];
            btCollisionShape* shape = Impl::shape(s, b.at("shape"));
            const double mass = b.number("mass", 0, 0, 1e9);
            const bool kinematic = b.boolean("kinematic", false);
            if (shape->getShapeType() == STATIC_PLANE_PROXYTYPE && (mass > 0 || kinematic)) b.at("shape").fail("a plane is static: mass 0");
            const cga::Vec3 position = b.vec3("position", {0, 0, 0});
            const btQuaternion turn = rotation(b);
            btVector3 inertia(0, 0, 0);
            if (mass > 0) shape->calculateLocalInertia(btScalar(mass), inertia);
            s.m_motions.push_back(std::make_unique<btDefaultMotionState>(btTransform(turn, bt(position))));
            btRigidBody::btRigidBodyConstructionInfo info(btScalar(mass), s.m_motions.back().get(), shape, inertia);
            info.m_friction = btScalar(b.number("friction", 0.5, 0, 10));
            info.m_restitution = btScalar(b.number("restitution", 0, 0, 1));
            info.m_linearDamping = btScalar(b.number("linear_damping", 0, 0, 1));
            info.m_angularDamping = btScalar(b.number("angular_damping", 0, 0, 1));
            auto body = std::make_unique<btRigidBody>(info);
            const cga::Vec3 v = b.vec3("velocity", {0, 0, 0}), w = b.vec3("angular_velocity", {0, 0, 0});
            if (kinematic) {
                if (mass > 0) b.at("mass").fail("a kinematic body has mass 0");
                body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
                body->setActivationState(DISABLE_DEACTIVATION);
                // Moves with its velocity (linear and angular), driven through its motion state.
                btDefaultMotionState* motion = s.m_motions.back().get();
                const btTransform start(turn, bt(position));
                s.m_motors.push_back([motion, start, v, w](double t) {
                    btTransform T = start;
                    T.setOrigin(start.getOrigin() + bt(v) * btScalar(t));
                    const double angle = cga::norm(w) * t;
                    if (angle > 0) T.setRotation(btQuaternion(bt(w).normalized(), btScalar(angle)) * start.getRotation());
                    motion->setWorldTransform(T);
                });
            } else if (mass > 0) {
                body->setLinearVelocity(bt(v));
                body->setAngularVelocity(bt(w));
            } else if (cga::norm(v) > 0 || cga::norm(w) > 0) {
                b.fail("a static body (mass 0, not kinematic) cannot move");
            }
            b.finish();
            s.m_bodies.push_back(std::move(body));
            s.m_bodyNames.push_back(name);
        }
    }

    static void obstacles(Scene& s, const Node& root, const std::string& baseDir) {
        const std::vector<Node> list = root.array("obstacles");
        if (list.empty()) return;
#ifdef CGAROD_SCENE_WITH_FCL
        auto env = std::make_shared<FclEnvironment>(s.m_world->rodSystem());
        for (const Node& o : list) {
            const Node g = o.at("shape");
            const std::string type = g.choice("type", "", {"box", "sphere", "cylinder", "capsule", "cone", "mesh"});
            std::shared_ptr<fcl::CollisionGeometryd> geometry;
            if (type == "box") {
                const cga::Vec3 e = g.at("size").vec3(1e-6, 1e6);
                geometry = std::make_shared<fcl::Boxd>(e.x, e.y, e.z);
            } else if (type == "sphere") {
                geometry = std::make_shared<fcl::Sphered>(g.at("radius").number(0, 1e6, true));
            } else if (type == "mesh") {
                const std::string file = resolve(baseDir, g.at("file").text());
                const double scale = g.number("scale", 1, 0, 1e6, true);
                try {
                    geometry = fclMesh(loadObj(file, scale));
                } catch (const std::exception& e) {
                    g.at("file").fail(e.what());
                }
            } else {
                const double r = g.at("radius").number(0, 1e6, true), h = g.at("height").number(0, 1e6, true);
                if (type == "cylinder") geometry = std::make_shared<fcl::Cylinderd>(r, h);
                else if (type == "capsule") geometry = std::make_shared<fcl::Capsuled>(r, h);
                else geometry = std::make_shared<fcl::Coned>(r, h);
            }
            g.finish();
            const cga::Vec3 position = o.vec3("position", {0, 0, 0});
            const btQuaternion q = rotation(o);
            fcl::Transform3d pose = fcl::Transform3d::Identity();
            pose.linear() = Eigen::Quaterniond(double(q.w()), double(q.x()), double(q.y()), double(q.z())).toRotationMatrix();
            pose.translation() = Eigen::Vector3d(position.x, position.y, position.z);
            const cga::Vec3 v = o.vec3("velocity", {0, 0, 0});
            const bool kinematic = o.boolean("kinematic", cga::norm(v) > 0);
            if (!kinematic && cga::norm(v) > 0) o.at("velocity").fail("a static obstacle cannot move (set \"kinematic\": true)");
            const int index = env->add(std::make_shared<fcl::CollisionObjectd>(geometry, pose), kinematic, o.number("friction", 0.5, 0, 10));
            o.finish();
            if (kinematic) {
                FclEnvironment* e = env.get();
                s.m_motors.push_back([e, index, pose, v](double t) {
                    fcl::Transform3d T = pose;
                    T.translation() += Eigen::Vector3d(v.x, v.y, v.z) * t;
                    e->setTransform(index, T);
                });
            }
            ++s.m_obstacles;
        }
        s.m_fcl = env;
#else
        (void)s, (void)baseDir;
        list.front().fail("this build has no FCL back-end (CGAROD_WITH_FCL=OFF)");
#endif
    }

    static void rods(Scene& s, const Node& root, const std::string& baseDir) {
        std::map<std::string, int> names;
        const std::vector<Node> list = root.array("rods");
        const std::vector<std::string> rodNames = entryNames(list, "rod");
        auto findBody = [&](const Node& n) {
            const std::string target = n.text();
            for (size_t k = 0; k < s.m_bodyNames.size(); ++k)
                if (s.m_bodyNames[k] == target) return s.m_bodies[k].get();
            n.fail("no body named '" + target + "'");
        };
        for (size_t k = 0; k < list.size(); ++k) {
            const Node& r = list[k];
            const std::string& name = rodNames[k];
            if (r.choice("model", "tetrahedral", {"tetrahedral", "cosserat"}) == "cosserat") {
                names[name] = -1 - static_cast<int>(s.m_cosserats.size());
                s.m_cosserats.push_back(readCosseratRod(r, findBody));
                s.m_cosseratNames.push_back(name);
                continue;
            }
            const Node m = r.at("mesh");
            TetMesh mesh;
            const std::string type = m.choice("type", "generated", {"generated", "tetgen"});
            try {
                if (type == "generated") {
                    RodMeshSettings g;
                    g.length = m.number("length", 1.0, 0, 1e3, true);
                    g.width = m.number("width", 0.05, 0, 1e3, true);
                    g.height = m.number("height", g.width, 0, 1e3, true);
                    g.section = m.choice("section", "rectangle", {"rectangle", "circle"}) == "circle" ? CrossSection::Circle
                                                                                                      : CrossSection::Rectangle;
                    g.cellsAlong = m.integer("cells_along", 10, 1, 100000);
                    g.cellsAcross = m.integer("cells_across", 1, 1, 1000);
                    g.order = m.choice("order", "quadratic", {"linear", "quadratic"}) == "linear" ? ElementOrder::Linear
                                                                                                  : ElementOrder::Quadratic;
                    m.finish();
                    mesh = generateRod(g);
                } else {
                    const std::string node = resolve(baseDir, m.at("node").text()), ele = resolve(baseDir, m.at("ele").text());
                    m.finish();
                    mesh = loadTetGen(node, ele);
                }
            } catch (const SceneError&) {
                throw;
            } catch (const std::exception& e) {
                m.fail(e.what());
            }
            const Material material = reading::material(r.at("material"));
            const std::string integrator = r.choice("integrator", "implicit", {"explicit", "verlet", "implicit"});
            const std::string warping = r.choice("warping", "element", {"none", "vertex", "element"});
            auto settings = std::make_shared<RodSettings>(
                mesh, material,
                integrator == "explicit" ? Integrator::ExplicitIC : integrator == "verlet" ? Integrator::VerletIC : Integrator::Implicit,
                warping == "none" ? Warping::None : warping == "vertex" ? Warping::PerVertex : Warping::PerElement);
            const btTransform placement(rotation(r), bt(r.vec3("position", {0, 0, 0})));
            auto rod = std::make_unique<RodBody>(settings, placement);
            if (r.has("contact_radius")) rod->setContactRadius(r.at("contact_radius").number(0, 1, true));
            rod->setFriction(btScalar(r.number("friction", 0.5, 0, 10)));
            if (r.has("implicit")) {
                // The implicit step's Newton settings (ImplicitSettings): what a game trades.
                const Node im = r.at("implicit");
                ImplicitSettings is = rod->rod().implicitSettings();
                is.tolerance = im.number("tolerance", is.tolerance, 0, 1, true);
                is.maxIterations = im.integer("max_iterations", is.maxIterations, 1, 1000);
                is.scheme = im.choice("scheme", "backward_euler", {"backward_euler", "bdf2"}) == "bdf2" ? ImplicitScheme::BDF2
                                                                                                  : ImplicitScheme::BackwardEuler;
                is.quasiNewton = im.boolean("quasi_newton", is.quasiNewton);
                is.exactTangent = im.boolean("exact_tangent", is.exactTangent);
                is.contactDampingDepth = im.number("contact_damping_depth", is.contactDampingDepth, 0, 1);
                is.frictionStretch = im.number("friction_stretch", is.frictionStretch, 0, 1);
                is.maxHalvings = im.integer("max_halvings", is.maxHalvings, 0, 10);
                im.finish();
                rod->rod().setImplicitSettings(is);
            }
            if (!r.boolean("sleeping", true)) rod->setActivationState(DISABLE_DEACTIVATION);
            for (const Node& p : r.array("pins")) rod->rod().pin(selectNodes(p, mesh));
            for (const Node& a : r.array("attachments")) {
                btRigidBody* body = a.has("body") ? findBody(a.at("body")) : nullptr;
                rod->attach(selectNodes(a.at("nodes"), mesh), body);
                a.finish();
            }
            for (const Node& mo : r.array("motors")) {
                // A screw motion of a node set: turning at angular_velocity (rad/s) about the
                // axis through point, and moving along it at linear_velocity (m/s); world frame.
                const std::vector<int> nodes = selectNodes(mo.at("nodes"), mesh);
                const cga::Vec3 axis = mo.vec3("axis", {1, 0, 0}), point = mo.vec3("point", {0, 0, 0});
                if (!(cga::norm(axis) > 0)) mo.at("axis").fail("must not be zero");
                const double w = mo.number("angular_velocity", 0, -1e4, 1e4), v = mo.number("linear_velocity", 0, -1e3, 1e3);
                mo.finish();
                const cga::Vec3 u = (1.0 / cga::norm(axis)) * axis;
                rod->rod().drive(nodes, [u, point, w, v](double t) {
                    const cga::Motor toOrigin = cga::toMotor(cga::translator(-1.0 * point));
                    const cga::Motor back = cga::toMotor(cga::translator(point + (v * t) * u));
                    return back * cga::toMotor(cga::rotor(u, w * t)) * toOrigin;
                });
            }
            r.finish();
            names[name] = static_cast<int>(s.m_rods.size());
            s.m_rods.push_back(std::move(rod));
            s.m_rodNames.push_back(name);
        }
        // The camera last: it may follow a rod by name.
        if (root.has("camera")) {
            const Node c = root.at("camera");
            s.m_camera.position = c.vec3("position", s.m_camera.position);
            s.m_camera.target = c.vec3("target", s.m_camera.target);
            s.m_camera.fovDegrees = c.number("fov", 45, 1, 179);
            if (c.has("follow")) {
                const std::string target = c.at("follow").text();
                if (!names.count(target)) c.at("follow").fail("no rod named '" + target + "'");
                (names[target] >= 0 ? s.m_camera.followRod : s.m_camera.followCosserat) = names[target] >= 0 ? names[target] : -1 - names[target];
            }
            c.finish();
        }
    }
};

Scene::Scene() = default;

Scene::~Scene() {
    if (!m_world) return;
    for (auto& rod : m_rods)
        if (rod->getBroadphaseHandle()) m_world->removeRod(rod.get());
    for (auto& rod : m_cosserats)
        if (rod->getBroadphaseHandle()) m_world->removeCosserat(rod.get());
    for (auto& body : m_bodies)
        if (body->isInWorld()) m_world->removeRigidBody(body.get());
    m_fcl.reset();
}

std::unique_ptr<Scene> Scene::load(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw SceneError(path + ": cannot be opened");
    std::stringstream text;
    text << in.rdbuf();
    return parse(text.str(), std::filesystem::path(path).parent_path().string(), path);
}

std::unique_ptr<Scene> Scene::parse(const std::string& text, const std::string& baseDir, const std::string& name) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        throw SceneError(name + ": not JSON: " + e.what());
    }
    std::unique_ptr<Scene> s(new Scene);
    const Node root(j, "");
    try {
        s->m_description = root.text("description", "");
        if (root.has("world")) {
            const Node w = root.at("world");
            const cga::Vec3 g = w.vec3("gravity", {0, 0, -9.81}, -1e3, 1e3);
            s->m_step = w.number("step", 1.0 / 60, 0, 1, true);
            s->m_fixedStep = w.number("fixed_step", std::min(1.0 / 240, s->m_step), 0, s->m_step, true);
            s->m_maxSubsteps = w.integer("max_substeps", static_cast<int>(std::ceil(s->m_step / s->m_fixedStep - 1e-9)) + 1, 1, 100000);
            w.finish();
            s->m_config = std::make_unique<btDefaultCollisionConfiguration>();
            s->m_dispatcher = std::make_unique<btCollisionDispatcher>(s->m_config.get());
            s->m_broadphase = std::make_unique<btDbvtBroadphase>();
            s->m_solver = std::make_unique<btSequentialImpulseConstraintSolver>();
            s->m_world = std::make_unique<RodDynamicsWorld>(s->m_dispatcher.get(), s->m_broadphase.get(), s->m_solver.get(), s->m_config.get());
            s->m_world->setGravity(bt(g));
        } else {
            s->m_config = std::make_unique<btDefaultCollisionConfiguration>();
            s->m_dispatcher = std::make_unique<btCollisionDispatcher>(s->m_config.get());
            s->m_broadphase = std::make_unique<btDbvtBroadphase>();
            s->m_solver = std::make_unique<btSequentialImpulseConstraintSolver>();
            s->m_world = std::make_unique<RodDynamicsWorld>(s->m_dispatcher.get(), s->m_broadphase.get(), s->m_solver.get(), s->m_config.get());
            s->m_world->setGravity(btVector3(0, 0, btScalar(-9.81)));
        }
        Impl::bodies(*s, root);
        Impl::obstacles(*s, root, baseDir);
        Impl::rods(*s, root, baseDir);
        if (root.has("recording")) {
            const Node r = root.at("recording");
            s->m_recording.file = r.text("file", "");
            s->m_recording.width = r.integer("width", 640, 16, 8192);
            s->m_recording.height = r.integer("height", 480, 16, 8192);
            s->m_recording.fps = r.number("fps", 30, 0, 1000, true);
            s->m_recording.strainColours = r.boolean("strain_colours", false);
            r.finish();
        }
        root.finish();
    } catch (const SceneError&) {
        throw;
    } catch (const std::exception& e) {  // a check of the libraries' own (a mesh, a material)
        throw SceneError(name + ": " + e.what());
    }
    for (auto& body : s->m_bodies) s->m_world->addRigidBody(body.get());
    for (auto& rod : s->m_rods) s->m_world->addRod(rod.get());
    for (auto& rod : s->m_cosserats) s->m_world->addCosserat(rod.get());
    return s;
}

void Scene::advance() {
    m_time += m_step;
    for (const auto& motor : m_motors) motor(m_time);
    m_world->stepSimulation(btScalar(m_step), m_maxSubsteps, btScalar(m_fixedStep));
}

int Scene::obstacleCount() const { return m_obstacles; }

cga::Vec3 Scene::rodCentre(int rod) const {
    const Rod& r = m_rods.at(static_cast<size_t>(rod))->rod();
    cga::Vec3 c{0, 0, 0};
    for (const cga::Vec3& x : r.positions()) c = c + x;
    return (1.0 / r.nodeCount()) * c;
}

cga::Vec3 Scene::cosseratCentre(int rod) const {
    const std::vector<cga::Vec3> x = m_cosserats.at(static_cast<size_t>(rod))->rod().positions();
    cga::Vec3 c{0, 0, 0};
    for (const cga::Vec3& p : x) c = c + p;
    return (1.0 / double(x.size())) * c;
}

std::vector<cga::Vec3> Scene::obstacleTriangles() const {
    std::vector<cga::Vec3> out;
#ifdef CGAROD_SCENE_WITH_FCL
    const auto* env = static_cast<const FclEnvironment*>(m_fcl.get());
    if (!env) return out;
    constexpr int kSides = 24;
    // A solid of revolution about local z: rings of (radius, z) from bottom to top.
    auto revolve = [&](const std::vector<std::pair<double, double>>& rings, const fcl::Transform3d& T) {
        auto at = [&](double r, double z, int k) {
            const double a = 2 * M_PI * k / kSides;
            const Eigen::Vector3d p = T * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z);
            return cga::Vec3{p.x(), p.y(), p.z()};
        };
        for (size_t i = 0; i + 1 < rings.size(); ++i)
            for (int k = 0; k < kSides; ++k) {
                const cga::Vec3 a = at(rings[i].first, rings[i].second, k), b = at(rings[i].first, rings[i].second, k + 1);
                const cga::Vec3 c = at(rings[i + 1].first, rings[i + 1].second, k + 1), d = at(rings[i + 1].first, rings[i + 1].second, k);
                out.insert(out.end(), {a, b, c, a, c, d});
            }
    };
    for (int i = 0; i < env->size(); ++i) {
        const fcl::CollisionObjectd& o = env->object(i);
        const fcl::Transform3d& T = o.getTransform();
        const auto* g = o.collisionGeometry().get();
        switch (o.getNodeType()) {
            case fcl::GEOM_BOX: {
                const Eigen::Vector3d h = 0.5 * static_cast<const fcl::Boxd*>(g)->side;
                const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
                auto corner = [&](int c) {
                    const Eigen::Vector3d p = T * Eigen::Vector3d(c & 1 ? h.x() : -h.x(), c & 2 ? h.y() : -h.y(), c & 4 ? h.z() : -h.z());
                    return cga::Vec3{p.x(), p.y(), p.z()};
                };
                for (const auto& f : faces) out.insert(out.end(), {corner(f[0]), corner(f[1]), corner(f[2]), corner(f[0]), corner(f[2]), corner(f[3])});
                break;
            }
            case fcl::GEOM_SPHERE: {
                const double r = static_cast<const fcl::Sphered*>(g)->radius;
                std::vector<std::pair<double, double>> rings;
                for (int k = 0; k <= 12; ++k) rings.emplace_back(r * std::sin(M_PI * k / 12), -r * std::cos(M_PI * k / 12));
                revolve(rings, T);
                break;
            }
            case fcl::GEOM_CYLINDER: {
                const auto* c = static_cast<const fcl::Cylinderd*>(g);
                revolve({{0, -c->lz / 2}, {c->radius, -c->lz / 2}, {c->radius, c->lz / 2}, {0, c->lz / 2}}, T);
                break;
            }
            case fcl::GEOM_CONE: {
                const auto* c = static_cast<const fcl::Coned*>(g);
                revolve({{0, -c->lz / 2}, {c->radius, -c->lz / 2}, {0, c->lz / 2}}, T);
                break;
            }
            case fcl::GEOM_CAPSULE: {
                const auto* c = static_cast<const fcl::Capsuled*>(g);
                std::vector<std::pair<double, double>> rings;
                for (int k = 0; k <= 6; ++k) rings.emplace_back(c->radius * std::sin(M_PI / 2 * k / 6), -c->lz / 2 - c->radius * std::cos(M_PI / 2 * k / 6));
                for (int k = 0; k <= 6; ++k) rings.emplace_back(c->radius * std::cos(M_PI / 2 * k / 6), c->lz / 2 + c->radius * std::sin(M_PI / 2 * k / 6));
                revolve(rings, T);
                break;
            }
            default:
                if (o.getObjectType() == fcl::OT_BVH) {
                    const auto* m = static_cast<const fcl::BVHModel<fcl::OBBRSSd>*>(g);
                    for (int t = 0; t < m->num_tris; ++t)
                        for (int k = 0; k < 3; ++k) {
                            const Eigen::Vector3d p = T * m->vertices[m->tri_indices[t][static_cast<size_t>(k)]];
                            out.push_back({p.x(), p.y(), p.z()});
                        }
                }
        }
    }
#endif
    return out;
}

double Scene::kineticEnergy() const {
    double e = 0;
    for (const auto& rod : m_rods) e += rod->rod().diagnostics().kineticEnergy;
    for (const auto& rod : m_cosserats) e += rod->rod().kineticEnergy();
    for (const auto& b : m_bodies)
        if (b->getInvMass() > 0) {
            const btVector3 v = b->getLinearVelocity(), w = b->getAngularVelocity();
            const btVector3 Iw = b->getInvInertiaTensorWorld().inverse() * w;
            e += 0.5 * double(v.dot(v)) / double(b->getInvMass()) + 0.5 * double(w.dot(Iw));
        }
    return e;
}

double Scene::elasticEnergy() const {
    double e = 0;
    for (const auto& rod : m_rods) e += rod->rod().diagnostics().elasticEnergy;
    for (const auto& rod : m_cosserats) e += rod->rod().elasticEnergy();
    return e;
}

Penetration Scene::penetration() const { return measurePenetration(*m_world); }

std::string Scene::describe(const Penetration& p) const {
    if (!p.rod && !p.cosserat) return "nothing overlaps";
    auto nameOf = [&](const btCollisionObject* o) -> std::string {
        for (size_t k = 0; k < m_rods.size(); ++k)
            if (m_rods[k].get() == o) return "rod '" + m_rodNames[k] + "'";
        for (size_t k = 0; k < m_cosserats.size(); ++k)
            if (m_cosserats[k].get() == o) return "Cosserat rod '" + m_cosseratNames[k] + "'";
        for (size_t k = 0; k < m_bodies.size(); ++k)
            if (m_bodies[k].get() == o) return "body '" + m_bodyNames[k] + "'";
        return "an object";
    };
    auto obstacleName = [&](const void* key) -> std::string {
#ifdef CGAROD_SCENE_WITH_FCL
        if (const auto* env = static_cast<const FclEnvironment*>(m_fcl.get()))
            for (int i = 0; i < env->size(); ++i)
                if (env->key(i) == key) return "FCL obstacle " + std::to_string(i);
#endif
        (void)key;
        return "an obstacle";
    };
    char at[96];
    std::snprintf(at, sizeof at, " at (%.3f %.3f %.3f)", double(p.point.x()), double(p.point.y()), double(p.point.z()));
    return nameOf(p.rod ? static_cast<const btCollisionObject*>(p.rod) : p.cosserat) + ": " + p.kind + ", " + (p.obstacle ? obstacleName(p.obstacle) : nameOf(p.object)) + at;
}

std::string Scene::rodError() const {
    for (size_t k = 0; k < m_rods.size(); ++k)
        if (m_rods[k]->rod().failed()) return "rod " + std::to_string(k) + ": " + m_rods[k]->rod().error();
    for (size_t k = 0; k < m_cosserats.size(); ++k)
        if (!m_cosserats[k]->error().empty()) return "rod '" + m_cosseratNames[k] + "': " + m_cosserats[k]->error();
    return {};
}

// ---- Export: a run as JSON lines --------------------------------------------------------------

namespace {

using ordered_json = nlohmann::ordered_json;

// A number for the export, refused (naming it) when it is not finite: JSON has no NaN, and
// nlohmann would write null.
double finite(double v, const std::string& file, const std::function<std::string()>& what) {
    if (!std::isfinite(v)) throw ExportError(file + ": " + what() + " is not finite (" + describe(v) + ")");
    return v;
}

ordered_json vec(const btVector3& v, const std::string& file, const std::function<std::string()>& what) {
    return ordered_json::array({finite(double(v.x()), file, what), finite(double(v.y()), file, what), finite(double(v.z()), file, what)});
}

std::string axisName(int axis) { return axis == 0 ? "x" : axis == 1 ? "y" : "z"; }

// Gathers a concave shape's triangles (in its own frame).
struct TriangleSoup : btTriangleCallback {
    std::vector<btVector3> vertices;
    void processTriangle(btVector3* t, int, int) override { vertices.insert(vertices.end(), {t[0], t[1], t[2]}); }
};

// A body's shape in the scene format's terms, read from the Bullet shape the scene built (so it
// is what the simulation collides with, margins included as the scene gave them).
ordered_json shapeJson(const btCollisionShape* shape, const std::string& file, const std::string& body) {
    const auto what = [&] { return "body '" + body + "': its shape"; };
    ordered_json j;
    switch (shape->getShapeType()) {
        case BOX_SHAPE_PROXYTYPE:
            j["type"] = "box";
            j["half_extents"] = vec(static_cast<const btBoxShape*>(shape)->getHalfExtentsWithMargin(), file, what);
            break;
        case SPHERE_SHAPE_PROXYTYPE:
            j["type"] = "sphere";
            j["radius"] = finite(double(static_cast<const btSphereShape*>(shape)->getRadius()), file, what);
            break;
        case CAPSULE_SHAPE_PROXYTYPE: {
            const auto* c = static_cast<const btCapsuleShape*>(shape);
            j["type"] = "capsule";
            j["radius"] = finite(double(c->getRadius()), file, what);
            j["height"] = finite(2 * double(c->getHalfHeight()), file, what);  // the cylinder between the caps
            j["axis"] = axisName(c->getUpAxis());
            break;
        }
        case CYLINDER_SHAPE_PROXYTYPE: {
            const auto* c = static_cast<const btCylinderShape*>(shape);
            const int up = c->getUpAxis();
            const btVector3 h = c->getHalfExtentsWithMargin();
            j["type"] = "cylinder";
            j["radius"] = finite(double(h[(up + 1) % 3]), file, what);
            j["height"] = finite(2 * double(h[up]), file, what);
            j["axis"] = axisName(up);
            break;
        }
        case CONE_SHAPE_PROXYTYPE: {
            const auto* c = static_cast<const btConeShape*>(shape);
            j["type"] = "cone";
            j["radius"] = finite(double(c->getRadius()), file, what);
            j["height"] = finite(double(c->getHeight()), file, what);
            j["axis"] = axisName(c->getConeUpIndex());
            break;
        }
        case STATIC_PLANE_PROXYTYPE: {
            const auto* p = static_cast<const btStaticPlaneShape*>(shape);
            j["type"] = "plane";
            j["normal"] = vec(p->getPlaneNormal(), file, what);
            j["offset"] = finite(double(p->getPlaneConstant()), file, what);
            break;
        }
        case CONVEX_HULL_SHAPE_PROXYTYPE: {
            const auto* h = static_cast<const btConvexHullShape*>(shape);
            j["type"] = "hull";
            j["points"] = ordered_json::array();
            for (int k = 0; k < h->getNumPoints(); ++k) j["points"].push_back(vec(h->getScaledPoint(k), file, what));
            break;
        }
        default:
            if (!shape->isConcave())
                throw ExportError(file + ": body '" + body + "': its shape (" + shape->getName() + ") has no counterpart in the scene format");
            // A triangle mesh (or any concave shape): its triangles, three vertices each.
            TriangleSoup soup;
            const btScalar big = btScalar(1e30);
            static_cast<const btConcaveShape*>(shape)->processAllTriangles(&soup, btVector3(-big, -big, -big), btVector3(big, big, big));
            j["type"] = "mesh";
            j["vertices"] = ordered_json::array();
            j["triangles"] = ordered_json::array();
            for (size_t k = 0; k < soup.vertices.size(); ++k) {
                j["vertices"].push_back(vec(soup.vertices[k], file, what));
                if (k % 3 == 0) j["triangles"].push_back({int(k), int(k + 1), int(k + 2)});
            }
    }
    return j;
}

}  // namespace

FrameExport::FrameExport(const std::string& file, const Scene& scene) : m_file(file), m_out(file) {
    if (!m_out) throw ExportError(file + ": cannot be written (" + std::strerror(errno) + ")");
    ordered_json header;
    header["step"] = scene.step();
    header["rods"] = ordered_json::array();
    for (size_t k = 0; k < scene.rods().size(); ++k) {
        const Rod& rod = scene.rods()[k]->rod();
        ordered_json r;
        r["name"] = scene.rodNames()[k];
        r["node_count"] = rod.nodeCount();
        r["triangles"] = ordered_json::array();
        for (const SurfaceTriangle& t : surfaceTriangles(rod.settings().mesh())) r["triangles"].push_back({t[0], t[1], t[2]});
        header["rods"].push_back(std::move(r));
    }
    // Cosserat rods: their sections; the frames give each node's motor (the tube is the section
    // swept along them, its y and z axes the motor's).
    header["cosserat_rods"] = ordered_json::array();
    for (size_t k = 0; k < scene.cosserats().size(); ++k) {
        const CosseratRod& rod = scene.cosserats()[k]->rod();
        const CosseratSection& section = rod.settings().section;
        ordered_json r;
        r["name"] = scene.cosseratNames()[k];
        r["node_count"] = rod.nodeCount();
        r["section"] = section.isCircle() ? ordered_json{{"type", "circle"}, {"diameter", section.width()}}
                                          : ordered_json{{"type", "rectangle"}, {"width", section.width()}, {"height", section.height()}};
        header["cosserat_rods"].push_back(std::move(r));
        m_nodeRotations.emplace_back(static_cast<size_t>(rod.nodeCount()), cga::Rotor{});
    }
    header["bodies"] = ordered_json::array();
    for (size_t k = 0; k < scene.bodies().size(); ++k) {
        ordered_json b;
        b["name"] = scene.bodyNames()[k];
        b["shape"] = shapeJson(scene.bodies()[k]->getCollisionShape(), file, scene.bodyNames()[k]);
        header["bodies"].push_back(std::move(b));
    }
    // A write that fails is reported by frame() or close() (a run's error, not bad input).
    m_out << header.dump() << '\n';
    if (!m_out) m_errno = errno;
    m_rotations.assign(scene.bodies().size(), btQuaternion(0, 0, 0, 1));
}

void FrameExport::frame(const Scene& scene) {
    const double t = scene.time();
    const std::string at = "t = " + describe(t) + " s: ";
    ordered_json line;
    line["t"] = finite(t, m_file, [&] { return std::string("the time"); });
    line["rods"] = ordered_json::array();
    for (size_t k = 0; k < scene.rods().size(); ++k) {
        const std::vector<cga::Vec3>& x = scene.rods()[k]->rod().positions();
        ordered_json r;
        r["name"] = scene.rodNames()[k];
        ordered_json& nodes = r["nodes"] = ordered_json::array();
        for (size_t i = 0; i < x.size(); ++i) {
            const auto what = [&] { return at + "rod '" + scene.rodNames()[k] + "' node " + std::to_string(i); };
            nodes.push_back({finite(x[i].x, m_file, what), finite(x[i].y, m_file, what), finite(x[i].z, m_file, what)});
        }
        line["rods"].push_back(std::move(r));
    }
    line["cosserat_rods"] = ordered_json::array();
    for (size_t k = 0; k < scene.cosserats().size(); ++k) {
        const std::vector<cga::Motor>& M = scene.cosserats()[k]->rod().motors();
        ordered_json r;
        r["name"] = scene.cosseratNames()[k];
        ordered_json& motors = r["motors"] = ordered_json::array();
        for (size_t i = 0; i < M.size(); ++i) {
            const auto what = [&] { return at + "Cosserat rod '" + scene.cosseratNames()[k] + "' node " + std::to_string(i); };
            const cga::Vec3 x = cga::location(M[i]);
            cga::Rotor R = cga::rotorPart(M[i]);
            // A rotor's quaternion (w, x, y, z) = (s, -e23, e13, -e12); R and -R are the same turn:
            // the side of the last frame's, as the bodies'.
            cga::Rotor& last = m_nodeRotations[k][i];
            const double side = R.s * last.s + R.e12 * last.e12 + R.e13 * last.e13 + R.e23 * last.e23;
            if (m_frames == 0 ? R.s < 0 : side < 0) R = {-R.s, -R.e12, -R.e13, -R.e23};
            last = R;
            motors.push_back({finite(x.x, m_file, what), finite(x.y, m_file, what), finite(x.z, m_file, what), finite(R.s, m_file, what),
                              finite(-R.e23, m_file, what), finite(R.e13, m_file, what), finite(-R.e12, m_file, what)});
        }
        line["cosserat_rods"].push_back(std::move(r));
    }
    line["bodies"] = ordered_json::array();
    for (size_t k = 0; k < scene.bodies().size(); ++k) {
        const btTransform& T = scene.bodies()[k]->getWorldTransform();
        const auto what = [&] { return at + "body '" + scene.bodyNames()[k] + "'"; };
        btQuaternion q = T.getRotation();
        const double n = double(q.length());
        if (!(n > 0) || !std::isfinite(n)) throw ExportError(m_file + ": " + what() + ": its rotation is not finite or zero");
        q /= btScalar(n);
        // q and -q are the same turn: keep the side of the last frame's (w >= 0 at first), so
        // that keyframes interpolate the short way.
        if (m_frames == 0 ? q.w() < 0 : q.dot(m_rotations[k]) < 0) q = -q;
        ordered_json b;
        b["name"] = scene.bodyNames()[k];
        b["position"] = vec(T.getOrigin(), m_file, what);
        b["rotation"] = {finite(double(q.w()), m_file, what), finite(double(q.x()), m_file, what), finite(double(q.y()), m_file, what),
                         finite(double(q.z()), m_file, what)};
        m_rotations[k] = q;
        line["bodies"].push_back(std::move(b));
    }
    if (m_out) m_out << line.dump() << '\n';
    if (!m_out) {
        if (!m_errno) m_errno = errno;
        throw ExportError(m_file + ": write failed" + (m_errno ? " (" + std::string(std::strerror(m_errno)) + ")" : std::string()));
    }
    ++m_frames;
}

void FrameExport::close() {
    if (!m_out.is_open()) return;
    if (m_out) m_out.flush();
    if (!m_out && !m_errno) m_errno = errno;
    m_out.close();
    if (!m_out && !m_errno) m_errno = errno;
    if (!m_out) throw ExportError(m_file + ": write failed" + (m_errno ? " (" + std::string(std::strerror(m_errno)) + ")" : std::string()));
}

}  // namespace cgarods::scene
