// The reference library (tools/reference) against published figures and its own limits: the
// elastica against Mattiasson's table, beam theory's limits, face loads that add up, selectors
// that pick the end faces.
#include <gtest/gtest.h>

#include <cmath>

#include "cgarods_reference/beam.h"
#include "cgarods_reference/elastica.h"
#include "cgarods_reference/face_load.h"
#include "cgarods_reference/nodes.h"

namespace cgarods::reference {
namespace {

// K. Mattiasson, "Numerical results from large deflection beam and frame problems analysed by
// means of elliptic integrals", Int. J. Numer. Meth. Eng. 17 (1981) 145: the cantilever under a
// dead tip load, k = P L^2 / (E I), the tip's horizontal and vertical displacement over L, to
// the five digits printed.
TEST(Reference, ElasticaMatchesMattiasson) {
    struct Row {
        double k, horizontal, vertical;
    };
    const Row rows[] = {{1, 0.05643, 0.30172}, {2, 0.16064, 0.49346}, {3, 0.25442, 0.60325},
                        {4, 0.32894, 0.66996}, {5, 0.38763, 0.71379}, {10, 0.55500, 0.81061}};
    for (const Row& r : rows) {
        const ElasticaTip e = elasticaTip(r.k);
        std::printf("  k = %-2g elastica (%.5f, %.5f), Mattiasson (%.5f, %.5f)\n", r.k, e.horizontal, e.vertical,
                    r.horizontal, r.vertical);
        EXPECT_NEAR(e.horizontal, r.horizontal, 2e-5) << "k = " << r.k;
        EXPECT_NEAR(e.vertical, r.vertical, 2e-5) << "k = " << r.k;
    }
}

// Under a small load the elastica is Euler-Bernoulli's: w / L = k / 3, and u / L of order k^2.
TEST(Reference, ElasticaUnderASmallLoadIsEulerBernoulli) {
    const double k = 1e-3;
    const ElasticaTip e = elasticaTip(k);
    EXPECT_NEAR(e.vertical / (k / 3), 1.0, 1e-5);
    EXPECT_LT(e.horizontal, k * k);
}

// Shear and rotary inertia vanish for a slender beam: Timoshenko tends to Euler-Bernoulli; for a
// stubby one it is the softer (lower frequency, larger deflection).
TEST(Reference, TimoshenkoTendsToEulerBernoulliWhenSlender) {
    Beam slender;
    slender.width = slender.height = 0.002;  // slenderness 500
    EXPECT_NEAR(timoshenkoTipDeflection(slender, 1.0) / eulerBernoulliTipDeflection(slender, 1.0), 1.0, 1e-4);
    EXPECT_NEAR(timoshenkoUniformLoadTipDeflection(slender, 1.0) / eulerBernoulliUniformLoadTipDeflection(slender, 1.0), 1.0,
                1e-4);
    EXPECT_NEAR(timoshenkoFirstOmega(slender) / eulerBernoulliFirstOmega(slender), 1.0, 1e-4);
    Beam stubby;
    stubby.width = stubby.height = 0.2;  // slenderness 5
    EXPECT_GT(timoshenkoTipDeflection(stubby, 1.0), 1.01 * eulerBernoulliTipDeflection(stubby, 1.0));
    EXPECT_LT(timoshenkoFirstOmega(stubby), 0.99 * eulerBernoulliFirstOmega(stubby));
}

// The tip face's nodal forces add up to the load, act on the face only, and skip the corners
// of quadratic faces (their consistent load).
TEST(Reference, TipFaceForcesAddUpToTheLoad) {
    const Beam beam;
    const cga::Vec3 F{0.3, -0.2, -1.5};
    for (ElementOrder order : {ElementOrder::Linear, ElementOrder::Quadratic}) {
        const TetMesh mesh = beam.mesh(order, 4, 2);
        const auto forces = tipFaceForces(mesh, beam.length, F);
        ASSERT_FALSE(forces.empty());
        cga::Vec3 sum{0, 0, 0};
        for (const auto& [node, f] : forces) {
            EXPECT_GT(mesh.nodes[static_cast<size_t>(node)].x, beam.length - kFaceTolerance);
            sum = sum + f;
        }
        EXPECT_LT(cga::norm(sum - F), 1e-12 * cga::norm(F));
        const Eigen::VectorXd f = forceVector(mesh, forces);
        EXPECT_NEAR(f.sum(), F.x + F.y + F.z, 1e-12);
        if (order == ElementOrder::Quadratic) {
            // The face's corner nodes (every 2nd row and column of its 5 x 5 grid) carry nothing.
            for (const auto& [node, force] : forces) {
                const cga::Vec3& x = mesh.nodes[static_cast<size_t>(node)];
                const double cy = (x.y + 0.5 * beam.width) / (0.5 * beam.width), cz = (x.z + 0.5 * beam.height) / (0.5 * beam.height);
                const bool corner = std::abs(cy - std::round(cy)) < 1e-9 && std::abs(cz - std::round(cz)) < 1e-9;
                EXPECT_FALSE(corner) << "node " << node;
                (void)force;
            }
        }
    }
}

// The selectors pick a generated rod's end faces ((cells across + 1)^2 corner nodes each for
// linear elements) and boxes, on a mesh and on a rod's rest positions alike.
TEST(Reference, SelectorsPickTheEndFaces) {
    const Beam beam;
    const TetMesh mesh = beam.mesh(ElementOrder::Linear, 4, 2);
    const std::vector<int> root = nodesWhere(mesh, atRoot()), tip = nodesWhere(mesh, atTip(beam.length));
    EXPECT_EQ(root.size(), 9u);
    EXPECT_EQ(tip.size(), 9u);
    EXPECT_EQ(nodesWhere(mesh, onPlaneX(beam.length)), tip);
    EXPECT_EQ(nodesWhere(mesh, inBox({-1, -1, -1}, {1e-9, 1, 1})), root);
    EXPECT_EQ(nodesWhere(mesh, inBox({-1, -1, -1}, {2, 2, 2})).size(), static_cast<size_t>(mesh.nodeCount()));
    EXPECT_TRUE(nodesWhere(mesh, inBox({2, 2, 2}, {3, 3, 3})).empty());
    EXPECT_NEAR(meanPosition(mesh.nodes, tip).x, beam.length, 1e-12);
    const Rod rod(std::make_shared<RodSettings>(mesh, beam.material(), Integrator::VerletIC, Warping::None));
    EXPECT_EQ(restNodesWhere(rod, atTip(beam.length)), tip);
}

}  // namespace
}  // namespace cgarods::reference
