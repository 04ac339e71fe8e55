// The coupling batch (Rod::beginCouplings / endCouplings): validated once at its start, naming
// the bad coupling and field; and what it costs, counted in force evaluations (for the linear
// model each is one product with K).
#include <stdexcept>
#include <string>

#include "rod_test_util.h"

namespace cgarods::test {
namespace {

std::shared_ptr<RodSettings> cantilever(Integrator integrator) {
    Beam beam;
    return std::make_shared<RodSettings>(beam.mesh(ElementOrder::Linear, 5, 1), beam.material(), integrator, Warping::None);
}

// A rod clamped at x = 0 under gravity.
std::unique_ptr<Rod> clampedRod(Integrator integrator) {
    auto rod = std::make_unique<Rod>(cantilever(integrator));
    rod->pin(nodesWhere(rod->settings().mesh(), [](const cga::Vec3& x) { return x.x < 1e-9; }));
    rod->setGravity({0, 0, -9.81});
    return rod;
}

// A contact of the tip node with a body below it, and an attachment of another tip node.
std::vector<NodeCoupling> tipCouplings(const Rod& rod) {
    const std::vector<int> tip = nodesWhere(rod.settings().mesh(), [](const cga::Vec3& x) { return x.x > 1 - 1e-9; });
    std::vector<NodeCoupling> couplings(2);
    couplings[0].node = tip[0];
    couplings[0].body = 0;
    couplings[0].point = rod.position(tip[0]) - cga::Vec3{0, 0, 0.001};
    couplings[0].normal = {0, 0, 1};
    couplings[0].radius = 0.002;
    couplings[0].hardness = 1e4;
    couplings[0].damping = 1;
    couplings[0].friction = 0.5;
    couplings[1].kind = NodeCoupling::Kind::Attachment;
    couplings[1].node = tip[1];
    couplings[1].point = rod.position(tip[1]);
    couplings[1].hardness = 1e3;
    couplings[1].damping = 0.5;
    return couplings;
}

TEST(CouplingBatch, RefusesABadCouplingNamingItAndTheField) {
    auto rod = clampedRod(Integrator::VerletIC);
    std::vector<CouplingBody> bodies(1);
    bodies[0].inverseMass = 1;
    std::vector<NodeCoupling> couplings = tipCouplings(*rod);
    couplings[1].damping = -0.5;
    const std::uint64_t evaluations = rod->forceEvaluations();
    try {
        rod->beginCouplings({bodies, couplings});
        ADD_FAILURE() << "a negative damping was accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()), "Rod::beginCouplings: coupling 1 (node " + std::to_string(couplings[1].node) +
                                             ", body -1): damping must be finite and >= 0, got -0.5");
    }
    // Refused before anything: no batch, no force evaluation.
    EXPECT_FALSE(rod->hasCouplings());
    EXPECT_EQ(rod->forceEvaluations(), evaluations);
    couplings[1].damping = 0.5;
    couplings[0].recoverySpeed = std::nan("");
    try {
        rod->beginCouplings({bodies, couplings});
        ADD_FAILURE() << "a NaN recovery speed was accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("coupling 0 (node " + std::to_string(couplings[0].node) +
                                             ", body 0): recoverySpeed must be finite and >= 0, got nan"),
                  std::string::npos)
            << e.what();
    }
    couplings[0].recoverySpeed = 0;
    rod->beginCouplings({bodies, couplings});
    EXPECT_TRUE(rod->hasCouplings());
    EXPECT_THROW(rod->beginCouplings({bodies, couplings}), std::logic_error);  // one batch at a time
    rod->endCouplings();
    EXPECT_FALSE(rod->hasCouplings());
    rod->endCouplings();  // none open: nothing
}

// An implicit rod evaluates its forces once at a batch's start and not at its end (before the
// batch API it also did at every batch's end); within the batch, a Newton step evaluates them
// at its first iterate, once for each of an iteration's line search trials (and again when its
// lagged friction limit changed), and for the new state: at least 2 + 1 per iteration.
TEST(CouplingBatch, ImplicitRodEvaluatesOnceAtTheBatchStartAndNotAtItsEnd) {
    auto rod = clampedRod(Integrator::Implicit);
    std::vector<CouplingBody> bodies(1);
    bodies[0].inverseMass = 1;
    bodies[0].inverseInertia = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double dt = 1e-3;
    constexpr int kSteps = 4;
    for (int batch = 0; batch < 3; ++batch) {
        std::vector<NodeCoupling> couplings = tipCouplings(*rod);
        const std::uint64_t before = rod->forceEvaluations();
        rod->beginCouplings({bodies, couplings});
        EXPECT_EQ(rod->forceEvaluations() - before, 1u);
        std::uint64_t least = 1, iterations = 0;
        for (int s = 0; s < kSteps; ++s) {
            ASSERT_TRUE(rod->step(dt).ok);
            iterations += static_cast<std::uint64_t>(rod->lastNewtonIterations());
            least += 2u + static_cast<std::uint64_t>(rod->lastNewtonIterations());
            Rod::advanceCouplingBodies(bodies, dt);
        }
        const std::uint64_t beforeEnd = rod->forceEvaluations();
        EXPECT_GE(beforeEnd - before, least) << "batch " << batch;
        EXPECT_LE(beforeEnd - before, least + 7u * iterations) << "batch " << batch;  // halvings, lagged friction
        rod->endCouplings();
        EXPECT_EQ(rod->forceEvaluations(), beforeEnd) << "batch " << batch;
        EXPECT_NE(cga::norm(couplings[1].impulse), 0.0);  // the results stay in the caller's vectors
    }
    // A step after a batch settles the forces without the couplings first: one more evaluation.
    const std::uint64_t before = rod->forceEvaluations();
    ASSERT_TRUE(rod->step(dt).ok);
    EXPECT_EQ(rod->forceEvaluations() - before, 3u);
    ASSERT_TRUE(rod->step(dt).ok);
    EXPECT_EQ(rod->forceEvaluations() - before, 5u);
}

// An explicit rod needs the batch's start evaluation for its first kick, and no other.
TEST(CouplingBatch, VerletRodEvaluatesOnceAStepAndOnceAtTheBatchStart) {
    auto rod = clampedRod(Integrator::VerletIC);
    std::vector<CouplingBody> bodies(1);
    bodies[0].inverseMass = 1;
    const double dt = 0.5 * rod->criticalTimeStep();
    std::vector<NodeCoupling> couplings = tipCouplings(*rod);
    const std::uint64_t before = rod->forceEvaluations();
    rod->beginCouplings({bodies, couplings});
    for (int s = 0; s < 5; ++s) ASSERT_TRUE(rod->step(dt).ok);
    rod->endCouplings();
    EXPECT_EQ(rod->forceEvaluations() - before, 6u);
}

}  // namespace
}  // namespace cgarods::test

namespace cgarods::test {
namespace {

// A coupling on a surface triangle's point (nodes and barycentric weights) is checked as a node's
// is: a corner out of range, a negative weight, weights that do not sum to one, or a first corner
// that is not the coupling's node are refused, naming the coupling.
TEST(CouplingBatch, RefusesABadTriangleCoupling) {
    auto rod = clampedRod(Integrator::VerletIC);
    std::vector<CouplingBody> bodies(1);
    bodies[0].inverseMass = 1;
    const int n = rod->nodeCount();
    auto refused = [&](std::vector<NodeCoupling> couplings, const std::string& why) {
        try {
            rod->beginCouplings({bodies, couplings});
            ADD_FAILURE() << "accepted: " << why;
            rod->endCouplings();
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find("coupling 0 (node"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
        }
        EXPECT_FALSE(rod->hasCouplings());
    };
    std::vector<NodeCoupling> good = tipCouplings(*rod);
    good[0].nodes = {good[0].node, n - 2, n - 3};
    good[0].weights = {0.5, 0.25, 0.25};
    rod->beginCouplings({bodies, good});  // a valid triangle point is taken
    rod->endCouplings();
    auto bad = good;
    bad[0].nodes[2] = n;
    refused(bad, "a triangle node out of range");
    bad = good;
    bad[0].weights = {1.25, -0.25, 0.0};
    refused(bad, "a triangle weight is negative or not finite");
    bad = good;
    bad[0].weights = {0.5, 0.25, 0.2};
    refused(bad, "triangle weights must sum to 1");
    bad = good;
    bad[0].nodes = {n - 2, good[0].node, n - 3};
    refused(bad, "nodes[0] be the node");
}

}  // namespace
}  // namespace cgarods::test
