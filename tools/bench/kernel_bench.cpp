// Kernel benchmark: the Gaalop-generated CGA kernels against the Eigen equivalents, in one run.
//
//   build/tools/cga_kernel_bench [--benchmark_repetitions=5 ...]
//
// Each benchmark runs over arrays of kCount distinct inputs, so that every call has its own
// motor (as every rod node has its own screw), and prints at the end a table of time per
// operation and the ratio CGA / Eigen (below 1.0: the kernel is faster).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "cga/elements.h"

namespace {

constexpr int kCount = 1024;

struct Inputs {
    std::vector<cga::Motor> motorsA, motorsB;
    std::vector<cga::Vec3> points;
    std::vector<cga::Twist> twists;
    std::vector<Eigen::Quaterniond> quats;
    std::vector<Eigen::Vector3d> translations, epoints, omegas, velocities;
    std::vector<Eigen::Isometry3d> isoA, isoB;
    double dt = 1e-3;

    Inputs() {
        std::mt19937_64 rng(42);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        auto vec = [&] { return cga::Vec3{u(rng), u(rng), u(rng)}; };
        for (int i = 0; i < kCount; ++i) {
            cga::Vec3 axis = vec();
            if (cga::norm(axis) < 1e-3) axis = {1, 0, 0};
            const double angle = 3.0 * u(rng);
            const cga::Vec3 t = vec(), p = vec(), w = 10.0 * vec(), v = vec();
            const cga::Vec3 axisB = vec(), tB = vec();
            motorsA.push_back(cga::rigidMotion(cga::rotor(axis, angle), t));
            motorsB.push_back(cga::rigidMotion(cga::rotor(cga::norm(axisB) > 1e-3 ? axisB : axis, -angle), tB));
            points.push_back(p);
            twists.push_back(0.5 * dt * cga::twist(w, v));
            const Eigen::Vector3d ax = Eigen::Vector3d(axis.x, axis.y, axis.z).normalized();
            const Eigen::Vector3d axB =
                cga::norm(axisB) > 1e-3 ? Eigen::Vector3d(axisB.x, axisB.y, axisB.z).normalized() : ax;
            quats.emplace_back(Eigen::AngleAxisd(angle, ax));
            translations.emplace_back(t.x, t.y, t.z);
            epoints.emplace_back(p.x, p.y, p.z);
            omegas.emplace_back(w.x, w.y, w.z);
            velocities.emplace_back(v.x, v.y, v.z);
            Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = Eigen::Isometry3d::Identity();
            a.rotate(Eigen::AngleAxisd(angle, ax)).pretranslate(Eigen::Vector3d(t.x, t.y, t.z));
            b.rotate(Eigen::AngleAxisd(-angle, axB)).pretranslate(Eigen::Vector3d(tB.x, tB.y, tB.z));
            isoA.push_back(a);
            isoB.push_back(b);
        }
    }
};

const Inputs& inputs() {
    static const Inputs in;
    return in;
}

// --- motor applied to a point vs quaternion rotation plus translation ---

void CGA_ApplyMotorToPoint(benchmark::State& state) {
    const Inputs& in = inputs();
    std::vector<cga::Vec3> out(kCount);
    for (auto _ : state) {
        for (int i = 0; i < kCount; ++i) out[i] = cga::kernels::applyMotorToPoint(in.motorsA[i], in.points[i]);
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * kCount);
}

void Eigen_QuaternionPlusTranslation(benchmark::State& state) {
    const Inputs& in = inputs();
    std::vector<Eigen::Vector3d> out(kCount);
    for (auto _ : state) {
        for (int i = 0; i < kCount; ++i) out[i] = in.quats[i] * in.epoints[i] + in.translations[i];
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * kCount);
}

// --- motor composition vs Isometry3d product ---

void CGA_ComposeMotors(benchmark::State& state) {
    const Inputs& in = inputs();
    std::vector<cga::Motor> out(kCount);
    for (auto _ : state) {
        for (int i = 0; i < kCount; ++i) out[i] = cga::kernels::composeMotors(in.motorsA[i], in.motorsB[i]);
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * kCount);
}

void Eigen_Isometry3dProduct(benchmark::State& state) {
    const Inputs& in = inputs();
    std::vector<Eigen::Isometry3d> out(kCount);
    for (auto _ : state) {
        for (int i = 0; i < kCount; ++i) out[i] = in.isoA[i] * in.isoB[i];
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * kCount);
}

// --- exponential of a twist vs AngleAxis plus translation ---

void CGA_ExpOfTwist(benchmark::State& state) {
    const Inputs& in = inputs();
    std::vector<cga::Motor> out(kCount);
    for (auto _ : state) {
        for (int i = 0; i < kCount; ++i) out[i] = cga::exp(in.twists[i]);
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * kCount);
}

struct QuatTranslation {
    Eigen::Quaterniond q;
    Eigen::Vector3d t;
};

void Eigen_AngleAxisPlusTranslation(benchmark::State& state) {
    const Inputs& in = inputs();
    std::vector<QuatTranslation> out(kCount);
    for (auto _ : state) {
        for (int i = 0; i < kCount; ++i) {
            const Eigen::Vector3d w = in.omegas[i] * in.dt;
            const double angle = w.norm();
            out[i].q = angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                                 : Eigen::Quaterniond::Identity();
            out[i].t = in.velocities[i] * in.dt;
        }
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * kCount);
}

BENCHMARK(CGA_ApplyMotorToPoint);
BENCHMARK(Eigen_QuaternionPlusTranslation);
BENCHMARK(CGA_ComposeMotors);
BENCHMARK(Eigen_Isometry3dProduct);
BENCHMARK(CGA_ExpOfTwist);
BENCHMARK(Eigen_AngleAxisPlusTranslation);

// Collects ns per operation (the fastest repetition) for the ratio table.
class RatioReporter : public benchmark::ConsoleReporter {
public:
    std::map<std::string, double> nsPerOp;
    void ReportRuns(const std::vector<Run>& runs) override {
        for (const Run& r : runs) {
            if (r.run_type != Run::RT_Iteration || r.iterations == 0) continue;
            const double ns = r.GetAdjustedRealTime() / kCount;  // real time per iteration, in ns
            const std::string name = r.run_name.function_name;
            if (!nsPerOp.count(name) || ns < nsPerOp[name]) nsPerOp[name] = ns;
        }
        ConsoleReporter::ReportRuns(runs);
    }
};

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    RatioReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    const char* pairs[][3] = {
        {"motor applied to a point", "CGA_ApplyMotorToPoint", "Eigen_QuaternionPlusTranslation"},
        {"motor composition", "CGA_ComposeMotors", "Eigen_Isometry3dProduct"},
        {"exponential of a twist", "CGA_ExpOfTwist", "Eigen_AngleAxisPlusTranslation"},
    };
    std::printf("\n| operation | CGA kernel (ns) | Eigen (ns) | ratio CGA/Eigen |\n|---|---|---|---|\n");
    for (const auto& p : pairs) {
        if (!reporter.nsPerOp.count(p[1]) || !reporter.nsPerOp.count(p[2])) continue;
        const double a = reporter.nsPerOp[p[1]], b = reporter.nsPerOp[p[2]];
        std::printf("| %s | %.2f | %.2f | %.2f |\n", p[0], a, b, a / b);
    }
    benchmark::Shutdown();
    return 0;
}
