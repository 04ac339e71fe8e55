// The static solver: Newton with the exact corotational tangent solves the large-deflection
// cantilever at its defaults in few iterations, and says `converged` only when the residual at
// the full load is below its tolerance.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "../rod_test_util.h"
#include "cgarods_reference/elastica.h"

namespace cgarods::test {
namespace {

// The elastica's cantilever (1 x 0.05 x 0.05 m, nu = 0.3) as 40 x 1 x 1 quadratic elements,
// corotational, with a dead tip load P = k E I / L^2 through the tip face's centroid.
struct TipLoadedCantilever {
    Beam beam;
    std::shared_ptr<RodSettings> settings;
    std::unique_ptr<Rod> rod;
    std::vector<int> tip;

    explicit TipLoadedCantilever(double k) {
        beam.width = beam.height = 0.05;
        beam.nu = 0.3;
        settings = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 40, 1), beam.material(),
                                                 Integrator::Implicit, Warping::PerElement);
        rod = std::make_unique<Rod>(settings);
        rod->pin(nodesWhere(settings->mesh(), atRoot()));
        tip = nodesWhere(settings->mesh(), atTip(beam.length));
        const double P = k * beam.E * beam.inertia() / (beam.length * beam.length);
        const cga::Vec3 F{0, 0, -P}, centroid{beam.length, 0, 0};
        rod->setExternalWrench(tip, cga::wrench(cga::cross(centroid, F), F));
    }

    // The largest force on a free node now, from the rod's own forces (not the solver's report).
    double largestFreeForce() const {
        const std::vector<int> root = nodesWhere(settings->mesh(), atRoot());
        double worst = 0;
        for (int i = 0; i < rod->nodeCount(); ++i)
            if (std::find(root.begin(), root.end(), i) == root.end()) worst = std::max(worst, cga::norm(rod->forces()[static_cast<size_t>(i)]));
        return worst;
    }
};

TEST(StaticNewton, ElasticaAtItsDefaultsInFewIterations) {
    std::printf("  | k | iterations | tip (h, v) / L | elastica | error |\n  |---|---|---|---|---|\n");
    for (double k : {0.1, 1.0, 2.0, 5.0, 10.0}) {
        TipLoadedCantilever c(k);
        const StaticReport r = c.rod->solveStatic();
        const cga::Vec3 mean = reference::meanPosition(c.rod->positions(), c.tip);
        const double h = (c.beam.length - mean.x) / c.beam.length, v = -mean.z / c.beam.length;
        const auto [eh, ev] = reference::elasticaTip(k);
        std::printf("  | %g | %d | %.4f, %.4f | %.4f, %.4f | %+.2f%%, %+.2f%% |\n", k, r.iterations, h, v, eh, ev,
                    100 * (h / eh - 1), 100 * (v / ev - 1));
        EXPECT_TRUE(r.converged) << "k = " << k << ": residual " << r.residual << ", load reached " << r.loadReached;
        // Newton's first step from the straight rod is the linear solution, which stretches a
        // slender rod (its axial stiffness is (L/h)^2 12 = 4800 times its bending stiffness
        // here): the line search cuts it, and the energy descends over tens of full steps
        // before Newton converges quadratically. 8 to 25 iterations (the iteration before
        // Newton took 51 to 210, and left most large deflections unconverged at 200).
        EXPECT_LE(r.iterations, 26) << "k = " << k;
        EXPECT_EQ(r.loadReached, 1.0);
        // Honest: the rod's own forces after the solve are what the report says, below 1e-9 of the
        // largest nodal load (the tip's share), or the round-off floor rod.h states.
        const double load = k * c.beam.E * c.beam.inertia() / static_cast<double>(c.tip.size());
        double stiffest = 0;
        for (double v : c.settings->stiffnessBlocks().values()) stiffest = std::max(stiffest, std::abs(v));
        EXPECT_LE(c.largestFreeForce(), std::max(1e-9 * load, 1e-14 * stiffest * c.beam.length) * 1.0001) << "k = " << k;
        EXPECT_NEAR(c.largestFreeForce(), r.residual, 1e-12 * load);
        // One element across is stiff in bending (40 x 1 x 1), but within 2% of the elastica.
        EXPECT_NEAR(v / ev, 1.0, 0.02) << "k = " << k;
    }
}

TEST(StaticNewton, ConvergedOnlyBelowTheToleranceAtTheFullLoad) {
    TipLoadedCantilever c(10);
    const StaticReport r = c.rod->solveStatic(2);
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.iterations, 2);
    EXPECT_GT(r.residual, 1e-9 * 10 * c.beam.E * c.beam.inertia() / static_cast<double>(c.tip.size()));
    EXPECT_NEAR(c.largestFreeForce(), r.residual, 1e-9 * r.residual);
}

}  // namespace
}  // namespace cgarods::test
