// Bullet coupling benchmark: what a rod costs in a RodDynamicsWorld against the same rod stepped
// alone with the rod core's own CGA plane contact (the baseline, in the same run), per Bullet
// substep of 1/240 s, for a rod resting on the ground.
//
//   build/tools/bullet_bench [--benchmark_repetitions=5 ...]
//
// The rod: 0.6 x 0.04 x 0.04 m, 6 x 1 x 1 quadratic cells (189 nodes), E = 1e6 Pa; awake
// throughout (no sleeping). A Bullet substep is as many rod steps as the rod's stable step with
// its critically damped contacts needs; the baseline takes the same number of rod steps of the
// same length, so the ratio is what the coupling adds (collision detection through Bullet, the
// contact couplings, the impulses). The world variants differ in the ground: a static plane
// (Bullet's convex-plane closest points), a static box (GJK) and a triangle mesh (BVH and
// sphere-triangle). The ratio printed at the end is world / baseline. Then what a scene does not
// need: 1000 distant static bodies, and the rod asleep, against the rod awake and alone.
#include <benchmark/benchmark.h>

#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <btBulletDynamicsCommon.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "cgarods/bullet/rod_world.h"
#include "cgarods_bullet_scene/scene.h"
#include "scene.h"

namespace {

constexpr double kSubstep = 1.0 / 240;

std::shared_ptr<cgarods::RodSettings> rodSettings() {
    static std::shared_ptr<cgarods::RodSettings> settings = [] {
        cgarods::RodMeshSettings m;
        m.length = 0.6;
        m.width = m.height = 0.04;
        m.cellsAlong = 6;
        m.cellsAcross = 1;
        m.order = cgarods::ElementOrder::Quadratic;
        cgarods::Material mat;
        mat.setYoungsModulus(1e6).setPoissonRatio(0.3).setDensity(1000).setRayleighDamping(2.0, 1e-4);
        return std::make_shared<cgarods::RodSettings>(cgarods::generateRod(m), mat, cgarods::Integrator::VerletIC,
                                                      cgarods::Warping::None);
    }();
    return settings;
}

int worldRodSteps();

// Baseline: the rod core alone on a CGA plane, with the plugin's contact hardness, damping for the
// mean node, and the rod steps the world takes.
void BM_RodCoreOnPlane(benchmark::State& state) {
    cgarods::RodBody probe(rodSettings());  // the plugin's contact radius and hardness
    cgarods::Rod rod(rodSettings(), cga::rigidMotion(cga::Rotor{}, {0, 0, 0.02 + probe.contactRadius()}));
    rod.setGravity({0, 0, -9.81});
    rod.addPlane(cga::plane({0, 0, 1}, 0.0));
    cgarods::ContactSettings contact = probe.rod().contact();
    contact.threshold = probe.contactRadius();
    contact.damping = 2.0 * std::sqrt(contact.hardness * rodSettings()->totalMass() / rod.nodeCount());
    rod.setContact(contact);
    const int steps = worldRodSteps();
    const double h = kSubstep / steps;
    for (int i = 0; i < 240; ++i)
        for (int s = 0; s < steps; ++s) rod.step(h);  // settle
    for (auto _ : state)
        for (int s = 0; s < steps; ++s) benchmark::DoNotOptimize(rod.step(h));
    state.counters["rod steps"] = steps;
}
BENCHMARK(BM_RodCoreOnPlane);

// The shared Bullet scene (tools/bullet_scene) with a static ground (kind 0: a plane, 1: a box,
// 2: a triangle mesh) and the rod settled on it.
struct World : cgarods::bullet_scene::Scene {
    cgarods::RodBody* rod;

    explicit World(int kind) {
        double top = 0;
        btCollisionShape* ground;
        if (kind == 0) {
            ground = shape<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0));
        } else if (kind == 1) {
            ground = shape<btBoxShape>(btVector3(1, 1, 0.1));
            top = 0.1;
        } else {
            meshes.push_back(std::make_unique<btTriangleMesh>());
            btTriangleMesh* mesh = meshes.back().get();
            for (int i = 0; i < 16; ++i)
                for (int j = 0; j < 16; ++j) {
                    auto p = [](int a, int b) { return btVector3(btScalar(-0.8 + 0.1 * a), btScalar(-0.8 + 0.1 * b), 0); };
                    mesh->addTriangle(p(i, j), p(i + 1, j), p(i + 1, j + 1));
                    mesh->addTriangle(p(i, j), p(i + 1, j + 1), p(i, j + 1));
                }
            ground = shape<btBvhTriangleMeshShape>(mesh, true);
        }
        body(ground, 0, btVector3(0, 0, 0));
        rods.push_back(std::make_unique<cgarods::RodBody>(rodSettings(), btTransform(btQuaternion::getIdentity(), btVector3(0, 0, btScalar(top + 0.025)))));
        rod = rods.back().get();
        rod->setActivationState(DISABLE_DEACTIVATION);
        world.addRod(rod);
        for (int i = 0; i < 240; ++i) world.stepSimulation(btScalar(kSubstep), 1, btScalar(kSubstep));  // settle
    }
};

int worldRodSteps() {
    static const int steps = [] {
        World w(0);
        return w.world.rodSystem().lastRodSteps();
    }();
    return steps;
}

void BM_WorldRodOn(benchmark::State& state) {
    World w(static_cast<int>(state.range(0)));
    for (auto _ : state) w.world.stepSimulation(btScalar(kSubstep), 1, btScalar(kSubstep));
    state.counters["rod steps"] = w.world.rodSystem().lastRodSteps();
    state.counters["contacts"] = static_cast<double>(w.rod->contacts().size());
}
BENCHMARK(BM_WorldRodOn)->Arg(0)->Arg(1)->Arg(2);

// Skipping what a scene does not need: the rod at rest on the ground, with 1000 distant static
// boxes (range 1000) or none (0): the boxes must cost next to nothing; and the same rod asleep
// (range 2) against awake (range 0).
void BM_Skip(benchmark::State& state) {
    World w(0);
    std::vector<std::unique_ptr<btRigidBody>> far;
    btBoxShape box(btVector3(0.1, 0.1, 0.1));
    if (state.range(0) == 1000)
        for (int k = 0; k < 1000; ++k) {
            far.push_back(std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(0, nullptr, &box)));
            far.back()->setWorldTransform(btTransform(btQuaternion::getIdentity(), btVector3(btScalar(50 + (k % 32)), btScalar(k / 32), 0.1)));
            w.world.addRigidBody(far.back().get());
        }
    if (state.range(0) == 2) {
        w.rod->forceActivationState(ACTIVE_TAG);  // let it fall asleep
        for (int i = 0; i < 240 * 4 && w.rod->isActive(); ++i) w.world.stepSimulation(btScalar(kSubstep), 1, btScalar(kSubstep));
        if (w.rod->isActive()) state.SkipWithError("the rod did not fall asleep");
    }
    for (auto _ : state) w.world.stepSimulation(btScalar(kSubstep), 1, btScalar(kSubstep));
    for (auto& b : far) w.world.removeRigidBody(b.get());
}
BENCHMARK(BM_Skip)->Arg(0)->Arg(1000)->Arg(2);

// Many rods in parallel: one frame of the shared scene rod_field (16 rods, 14 independent groups
// of them; the demo `cgarods run rod_field` and the determinism test run it too) on 1 thread
// (the baseline) and on as many as the range says.
void BM_ParallelRodField(benchmark::State& state) {
    auto scene = cgarods::scene::Scene::load(std::string(CGAROD_DEMO_DIR) + "/rod_field.json");
    scene->world().rodSystem().setThreads(static_cast<int>(state.range(0)));
    for (int f = 0; f < 4; ++f) scene->advance();  // the balls land
    for (auto _ : state) scene->advance();
    state.counters["threads"] = scene->world().rodSystem().threads();
    state.counters["groups"] = scene->world().rodSystem().lastGroups();
    if (!scene->rodError().empty()) state.SkipWithError(scene->rodError().c_str());
}
// The same 30 frames for every thread count: frames get cheaper as the rods come to rest, and a
// time-bound run compares different frames (with the rods implicit: 2.3x on 2 cores, measured).
BENCHMARK(BM_ParallelRodField)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(30)->UseRealTime();

// Prints the table of time per substep and the ratio to the baseline after the usual output.
class Reporter : public benchmark::ConsoleReporter {
public:
    void ReportRuns(const std::vector<Run>& runs) override {
        ConsoleReporter::ReportRuns(runs);
        for (const Run& r : runs) {
            if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "median") continue;
            const std::string name = r.benchmark_name();
            if (name.find("Parallel") != std::string::npos) {
                m_ns[name.find("/1") != std::string::npos ? "threads1" : "threads2"] = r.GetAdjustedRealTime();
                continue;
            }
            if (name.find("Skip") != std::string::npos) {
                m_ns[name.find("/1000") != std::string::npos ? "skip1000" : name.find("/2") != std::string::npos ? "asleep" : "skip0"] =
                    r.GetAdjustedRealTime();
                continue;
            }
            const std::string key = name.find("Core") != std::string::npos ? "core"
                                    : name.find("/0") != std::string::npos ? "plane"
                                    : name.find("/1") != std::string::npos ? "box"
                                                                           : "trimesh";
            m_ns[key] = r.GetAdjustedRealTime();
        }
    }
    void Finalize() override {
        ConsoleReporter::Finalize();
        if (m_ns.count("threads1")) {
            std::printf("\n| rod_field, one 1/60 s frame | ms | speed-up |\n|---|---|---|\n");
            std::printf("| 1 thread (baseline) | %.1f | 1.00 |\n", m_ns["threads1"]);
            std::printf("| 2 threads | %.1f | %.2f |\n", m_ns["threads2"], m_ns["threads1"] / m_ns["threads2"]);
        }
        if (m_ns.count("core")) {
            const double base = m_ns["core"];
            std::printf("\n| rod resting on | us per 1/240 s substep | ratio |\n|---|---|---|\n");
            std::printf("| a CGA plane, the rod core alone (baseline) | %.1f | 1.00 |\n", base / 1e3);
            const char* names[] = {"a btStaticPlaneShape", "a btBoxShape", "a btBvhTriangleMeshShape"};
            int k = 0;
            for (const char* key : {"plane", "box", "trimesh"})
                std::printf("| %s, in a RodDynamicsWorld | %.1f | %.2f |\n", names[k++], m_ns[key] / 1e3, m_ns[key] / base);
        }
        if (m_ns.count("skip0")) {
            const double awake = m_ns["skip0"];
            std::printf("\n| rod at rest on a btStaticPlaneShape | us per substep | ratio |\n|---|---|---|\n");
            std::printf("| awake, alone (baseline) | %.1f | 1.00 |\n", awake / 1e3);
            std::printf("| awake, with 1000 distant static boxes | %.1f | %.3f |\n", m_ns["skip1000"] / 1e3, m_ns["skip1000"] / awake);
            std::printf("| asleep | %.1f | %.4f |\n", m_ns["asleep"] / 1e3, m_ns["asleep"] / awake);
        }
    }

private:
    std::map<std::string, double> m_ns;
};

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    Reporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    benchmark::Shutdown();
    return 0;
}
