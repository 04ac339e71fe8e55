// Rod step benchmark: the cost of one explicit (Verlet IC) and one implicit step, per node and
// per element, for both element orders at about 1k, 10k and 100k nodes, against the
// memory-bandwidth floor of one sparse product K u measured in the same run; then the cost of
// one simulated second of the 1 x 0.1 x 0.1 m cantilever at 3% tip-deflection error per order.
//
//   build/tools/rod_bench           # implicit steps up to 10k nodes
//   build/tools/rod_bench --full    # also the implicit step at 100k nodes (minutes)
//   build/tools/rod_bench --warping # the cost and accuracy of stiffness warping
//   build/tools/rod_bench --cosserat  # a Cosserat rod's implicit step against the tetrahedral
//                                     # rod's of the same rod, at 1/60 s
//
// The floor is the time to stream K (in its 3 x 3 block form) and the vectors u and K u once (a
// summing loop over the same arrays, fastest of several runs): no product can beat it. Eigen's
// CSR product is timed beside it for comparison.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cgarods/rod/cosserat.h"
#include "cgarods/rod/rod.h"
#include "cgarods_reference/beam.h"
#include "cgarods_reference/elastica.h"
#include "cgarods_reference/face_load.h"
#include "cgarods_reference/nodes.h"

using namespace cgarods;

namespace {

// A generated cantilever mesh: element order and cells along and across.
struct MeshSize {
    ElementOrder order;
    int along, across;
};

using Clock = std::chrono::steady_clock;

double seconds(const std::function<void()>& f) {
    const auto t0 = Clock::now();
    f();
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Fastest of `repeats` runs of f, in seconds.
double fastest(int repeats, const std::function<void()>& f) {
    double best = INFINITY;
    for (int r = 0; r < repeats; ++r) best = std::min(best, seconds(f));
    return best;
}

volatile double g_sink;

// Streams the arrays one product K u reads and writes (K in the 3 x 3 block form the step
// multiplies, and the vectors u and K u): eight independent sums, so that memory, not the
// latency of one chain of additions, sets the pace.
double streamFloor(const BlockMatrix3& K, const Eigen::VectorXd& u, Eigen::VectorXd& y) {
    return fastest(7, [&] {
        const double* v = K.values().data();
        const int* c = K.columns().data();
        const int* o = K.rowStart().data();
        const size_t nv = K.values().size(), nc = K.columns().size(), no = K.rowStart().size();
        double s[8] = {};
        int si[8] = {};
        size_t k = 0;
        for (; k + 8 <= nv; k += 8)
            for (int j = 0; j < 8; ++j) s[j] += v[k + j];
        for (; k < nv; ++k) s[0] += v[k];
        for (k = 0; k + 8 <= nc; k += 8)
            for (int j = 0; j < 8; ++j) si[j] |= c[k + j];
        for (; k < nc; ++k) si[0] |= c[k];
        for (k = 0; k < no; ++k) si[0] |= o[k];
        for (Eigen::Index r = 0; r < u.size(); ++r) s[r & 7] += u[r];
        double total = 0;
        for (int j = 0; j < 8; ++j) total += s[j] + si[j];
        for (Eigen::Index r = 0; r < y.size(); ++r) y[r] = total;
        g_sink = total;
    });
}

// The cantilever of the fem tests: 1 x 0.1 x 0.1 m, E = 1e7 Pa, nu = 0.3, rho = 1000 kg/m^3.
using reference::Beam;

TetMesh rodMesh(ElementOrder order, int along, int across) { return Beam().mesh(order, along, across); }

std::vector<int> rootNodes(const TetMesh& mesh) { return reference::nodesWhere(mesh, reference::atRoot()); }

// A clamped rod sagging under gravity: every node moves, nothing is special-cased.
std::unique_ptr<Rod> sagging(std::shared_ptr<const RodSettings> s) {
    auto rod = std::make_unique<Rod>(std::move(s));
    rod->pin(rootNodes(rod->settings().mesh()));
    rod->setGravity({0, 0, -9.81});
    return rod;
}

double stepCost(Rod& rod, double dt, int warm, int timed) {
    for (int k = 0; k < warm; ++k) rod.step(dt);
    double best = INFINITY;
    for (int r = 0; r < 3; ++r) best = std::min(best, seconds([&] {
                                        for (int k = 0; k < timed; ++k) rod.step(dt);
                                    }) / timed);
    if (rod.failed()) std::printf("  (rod failed: %s)\n", rod.error().c_str());
    return best;
}

void stepTable(bool full) {
    const MeshSize sizes[] = {{ElementOrder::Linear, 40, 4},     {ElementOrder::Linear, 100, 9},
                          {ElementOrder::Linear, 400, 15},   {ElementOrder::Quadratic, 20, 2},
                          {ElementOrder::Quadratic, 50, 4},  {ElementOrder::Quadratic, 120, 9}};
    std::printf("Step cost (fastest of 3 runs; floor = streaming K and the vectors once)\n\n");
    std::printf("| order | nodes | elements | 3x3 blocks | floor (ms) | K u (ms) | K u, Eigen CSR (ms) | Verlet step (ms) "
                "| Verlet / floor | per node (ns) | per element (ns) | implicit factorise (s) | implicit step (ms) "
                "| implicit / floor |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const MeshSize& sz : sizes) {
        auto s = std::make_shared<RodSettings>(rodMesh(sz.order, sz.along, sz.across), Beam().material(),
                                               Integrator::VerletIC, Warping::None);
        const BlockMatrix3& K = s->stiffnessBlocks();
        const int n = s->mesh().nodeCount(), ne = s->mesh().elementCount();
        Eigen::VectorXd u = Eigen::VectorXd::Random(3 * n), y(3 * n);
        const double floor = streamFloor(K, u, y);
        const double spmv = fastest(7, [&] { K.multiply(u.data(), y.data()); });
        const double spmvCsr = fastest(7, [&] { y.noalias() = s->stiffness() * u; });

        auto explicitRod = sagging(s);
        const double dt = 0.9 * explicitRod->criticalTimeStep();
        const int timed = std::max(5, static_cast<int>(2e6 / n));
        const double verlet = stepCost(*explicitRod, dt, 3, timed);

        double factorise = NAN, implicitStep = NAN;
        if (full || n < 50000) {
            auto s2 = std::make_shared<RodSettings>(s->mesh(), Beam().material(), Integrator::Implicit);
            auto implicitRod = sagging(s2);
            const double dtImplicit = 10 * dt;
            factorise = seconds([&] { implicitRod->step(dtImplicit); });
            implicitStep = stepCost(*implicitRod, dtImplicit, 1, std::max(3, timed / 10));
        }
        std::printf("| %s | %d | %d | %ld | %.3f | %.3f | %.3f | %.3f | %.2f | %.0f | %.0f | %s | %s | %s |\n",
                    sz.order == ElementOrder::Linear ? "linear" : "quadratic", n, ne, K.blockCount(), 1e3 * floor,
                    1e3 * spmv, 1e3 * spmvCsr, 1e3 * verlet, verlet / floor, 1e9 * verlet / n, 1e9 * verlet / ne,
                    std::isnan(factorise) ? "-" : std::to_string(factorise).substr(0, 5).c_str(),
                    std::isnan(implicitStep) ? "-" : std::to_string(1e3 * implicitStep).substr(0, 6).c_str(),
                    std::isnan(implicitStep) ? "-" : std::to_string(implicitStep / floor).substr(0, 5).c_str());
        std::fflush(stdout);
    }
}

// Static tip deflection error against Timoshenko (as the fem tests compute it): the tip load
// spread over the tip face's nodes as consistent nodal forces, solved by Rod::solveStatic.
double tipError(std::shared_ptr<const RodSettings> s) {
    const TetMesh& mesh = s->mesh();
    const Beam beam;
    const double P = -1.0;
    const double want = reference::timoshenkoTipDeflection(beam, P);
    Rod rod(s);
    rod.pin(rootNodes(mesh));
    for (const auto& [node, F] : reference::tipFaceForces(mesh, beam.length, {0, 0, P}))
        rod.setExternalWrench(node, cga::wrench({0, 0, 0}, F));
    rod.solveStatic();  // unwarped: one solve with K
    const std::vector<int> tip = reference::nodesWhere(mesh, reference::atTip(beam.length));
    double sum = 0;
    for (int i : tip) sum += rod.position(i).z - rod.restPosition(i).z;
    return sum / static_cast<double>(tip.size()) / want - 1.0;
}

void accuracyTable() {
    // The coarsest meshes of the fem tests' sequences within 3% (see the cantilever test table).
    const MeshSize cases[] = {{ElementOrder::Linear, 140, 14}, {ElementOrder::Quadratic, 10, 1}};
    std::printf("\nOne simulated second of the cantilever at <= 3%% tip-deflection error (Verlet IC at 0.9 dt_crit)\n\n");
    std::printf("| order | cells | elements | nodes | tip error | dt (s) | steps per s | step (ms) | cost of 1 s (s) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (const MeshSize& c : cases) {
        auto s = std::make_shared<RodSettings>(rodMesh(c.order, c.along, c.across), Beam().material(),
                                               Integrator::VerletIC, Warping::None);
        const double err = tipError(s);
        auto rod = sagging(s);
        const double dt = 0.9 * rod->criticalTimeStep();
        const double step = stepCost(*rod, dt, 3, std::max(5, static_cast<int>(2e6 / s->mesh().nodeCount())));
        const double steps = std::ceil(1.0 / dt);
        std::printf("| %s | %dx%dx%d | %d | %d | %+.2f%% | %.3g | %.0f | %.4f | %.3g |\n",
                    c.order == ElementOrder::Linear ? "linear" : "quadratic", c.along, c.across, c.across,
                    s->mesh().elementCount(), s->mesh().nodeCount(), 100 * err, dt, steps, 1e3 * step, steps * step);
        std::fflush(stdout);
    }
}

const char* warpingName(Warping w) {
    return w == Warping::None ? "None" : w == Warping::PerVertex ? "PerVertex" : "PerElement";
}

// Each warping mode's step against None's, explicit (Verlet IC) and implicit (CG and
// refactorisation for the warped system), on a cantilever sagging under gravity.
void warpingCostTable() {
    const MeshSize sizes[] = {{ElementOrder::Linear, 100, 9}, {ElementOrder::Quadratic, 50, 4}};
    std::printf("Warping cost per step (fastest of 3 runs)\n\n");
    std::printf("| order | nodes | warping | Verlet step (ms) | / None | implicit, CG (ms) | implicit, refactorise (ms) "
                "| best implicit / None |\n|---|---|---|---|---|---|---|---|\n");
    for (const MeshSize& sz : sizes) {
        double verletNone = 0, implicitNone = 0;
        for (Warping w : {Warping::None, Warping::PerVertex, Warping::PerElement}) {
            auto s = std::make_shared<RodSettings>(rodMesh(sz.order, sz.along, sz.across), Beam().material(),
                                                   Integrator::VerletIC, w);
            auto rod = sagging(s);
            const double dt = 0.9 * rod->criticalTimeStep();
            const int n = s->mesh().nodeCount();
            const double verlet = stepCost(*rod, dt, 3, std::max(5, static_cast<int>(2e6 / n)));
            auto si = std::make_shared<RodSettings>(s->mesh(), Beam().material(), Integrator::Implicit, w);
            double cg = NAN, refactor = NAN;
            for (WarpedSolver solver : {WarpedSolver::ConjugateGradient, WarpedSolver::Refactorize}) {
                auto ri = sagging(si);
                ri->setWarpedSolver(solver);
                const double t = stepCost(*ri, 10 * dt, 2, 5);
                (solver == WarpedSolver::ConjugateGradient ? cg : refactor) = t;
                if (w == Warping::None) break;  // one constant factorisation either way
            }
            if (w == Warping::None) {
                verletNone = verlet;
                implicitNone = cg;
            }
            const double best = std::isnan(refactor) ? cg : std::min(cg, refactor);
            std::printf("| %s | %d | %s | %.3f | %.2f | %.2f | %s | %.2f |\n", sz.order == ElementOrder::Linear ? "linear" : "quadratic",
                        n, warpingName(w), 1e3 * verlet, verlet / verletNone, 1e3 * cg,
                        std::isnan(refactor) ? "-" : std::to_string(1e3 * refactor).substr(0, 6).c_str(), best / implicitNone);
            std::fflush(stdout);
        }
    }
}

// The accuracy warping buys: the large-deflection cantilever (k = P L^2 / (E I) = 10, dead tip
// load, 1 x 0.05 x 0.05 m, quadratic 40x2x2) against the elastica (cgarods_reference/elastica.h).
void warpingAccuracyTable() {
    Beam beam;
    beam.width = beam.height = 0.05;
    const reference::ElasticaTip e = reference::elasticaTip(10);
    std::printf("\nLarge-deflection cantilever, k = 10, quadratic 40x2x2, tip displacement / L against the elastica "
                "(%.4f, %.4f)\n\n| warping | horizontal | vertical | error (h, v) | static iterations |\n|---|---|---|---|---|\n",
                e.horizontal, e.vertical);
    for (Warping w : {Warping::None, Warping::PerVertex, Warping::PerElement}) {
        auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 40, 2), beam.material(), Integrator::VerletIC, w);
        Rod rod(s);
        rod.pin(rootNodes(s->mesh()));
        const std::vector<int> tip = reference::nodesWhere(s->mesh(), reference::atTip(beam.length));
        const cga::Vec3 F{0, 0, -10 * beam.E * beam.inertia() / (beam.length * beam.length)};
        rod.setExternalWrench(tip, cga::wrench(cga::cross({1, 0, 0}, F), F));
        StaticReport r;
        try {
            r = rod.solveStatic(600, 1e-6);
        } catch (const std::domain_error& e) {
            std::printf("| %s | - | - | diverged: %s | - |\n", warpingName(w), e.what());
            continue;
        }
        const cga::Vec3 m = reference::meanPosition(rod.positions(), tip);
        const double h = 1 - m.x, v = -m.z;
        std::printf("| %s | %.4f | %.4f | %+.1f%%, %+.1f%% | %d%s |\n", warpingName(w), h, v, 100 * (h / e.horizontal - 1),
                    100 * (v / e.vertical - 1), r.iterations, r.converged ? "" : " (not converged)");
        std::fflush(stdout);
    }
}

// Issue 16's check: one implicit step at 1/60 s of a clamped 1 m x 2 x 2 cm rod (E 1e7, under
// gravity, swinging down from straight), as a Cosserat rod of 20 and 100 segments and as the
// tetrahedral rod of the same size and mesh resolution along (quadratic, per-element warping,
// 20 and 100 cells along), in the same run; the fastest of three runs of 60 steps after 30.
void cosseratTable() {
    std::printf("\nimplicit step at 1/60 s of a clamped 1 m x 2 x 2 cm rod under gravity (us a step)\n");
    std::printf("%-10s %-22s %12s %-30s %12s %8s\n", "segments", "Cosserat", "us/step", "tetrahedral", "us/step", "ratio");
    for (int segments : {20, 100}) {
        Beam b;
        b.width = b.height = 0.02;
        CosseratRod cosserat(b.cosserat(segments));
        cosserat.clamp(0);
        cosserat.setGravity({0, 0, -9.81});
        const double dt = 1.0 / 60;
        for (int k = 0; k < 30; ++k) cosserat.step(dt, CosseratIntegrator::Implicit);
        double best = INFINITY;
        for (int r = 0; r < 3; ++r)
            best = std::min(best, seconds([&] {
                                 for (int k = 0; k < 60; ++k) cosserat.step(dt, CosseratIntegrator::Implicit);
                             }) / 60);
        auto settings = std::make_shared<RodSettings>(b.mesh(ElementOrder::Quadratic, segments, 1), b.material(),
                                                      Integrator::Implicit, Warping::PerElement);
        auto tet = sagging(settings);
        // Factorised at every size: the Automatic choice takes CG above 3,000 DOFs (the 100-cell
        // rod's 5,400), which a 1/60 s step of a stiff rod makes 400 times slower (2.25 s a step).
        tet->setWarpedSolver(WarpedSolver::Refactorize);
        const double tetCost = stepCost(*tet, dt, 30, 60);
        char name[64];
        std::snprintf(name, sizeof name, "%d nodes", cosserat.nodeCount());
        char tetName[64];
        std::snprintf(tetName, sizeof tetName, "quadratic %dx1x1, %d nodes", segments, tet->nodeCount());
        std::printf("%-10d %-22s %12.1f %-30s %12.1f %7.1fx\n", segments, name, 1e6 * best, tetName, 1e6 * tetCost,
                    tetCost / best);
    }
}

}  // namespace

int main(int argc, char** argv) {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "--warping") {
        warpingCostTable();
        warpingAccuracyTable();
        return 0;
    }
    if (mode == "--cosserat") {
        cosseratTable();
        return 0;
    }
    stepTable(mode == "--full");
    accuracyTable();
    return 0;
}
