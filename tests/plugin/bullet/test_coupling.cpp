// Two-way coupling of rods and rigid bodies: momentum, a ball at rest on a rod against the static
// solution, fast bodies, rod-rod contact, attachments.
#include "bullet_test_util.h"
#include "cgarods/bullet/penetration.h"

namespace cgarods::test {
namespace {

// A strip 0.6 x 0.12 x 0.03 m (E = 1e7 Pa), to be pinned at both ends; `across` cells over its
// width and thickness.
std::shared_ptr<RodSettings> strip(int along = 6, int across = 1) {
    auto settings = softRod(0.6, 0.03, along, Integrator::VerletIC, Warping::None, 1e7, 0.0, 2.0,
                            ElementOrder::Quadratic, across);
    TetMesh mesh = settings->mesh();
    for (cga::Vec3& x : mesh.nodes) x.y *= 4;
    return std::make_shared<RodSettings>(std::move(mesh), settings->material(), settings->integrator(),
                                         settings->warping());
}

std::vector<int> ends(const Rod& rod) {
    return restNodesWhere(rod, [](const cga::Vec3& x) { return std::abs(std::abs(x.x) - 0.3) < 1e-9; });
}

// Zero gravity: a free ball hits a free rod off its middle, with friction. The contact passes
// linear and angular momentum exactly (the impulse acts on the ball along the node's line of
// force), so what is left is the rod's own error: corotational elements conserve both, linear
// and quadratic ones (whose forces include their rotation's derivative).
TEST(BulletCoupling, MomentumIsConservedWhenABallHitsAFreeRod) {
    for (const auto& [order, cells] : {std::pair{ElementOrder::Linear, 24}, std::pair{ElementOrder::Quadratic, 8}}) {
        Scene scene(0.0);
        RodBody* rod =
            scene.rod(softRod(0.6, 0.04, cells, Integrator::VerletIC, Warping::PerElement, 1e6, 1e-4, 0.0, order, 2), at(0, 0, 0));
        btRigidBody* ball = scene.body(scene.shape<btSphereShape>(btScalar(0.05)), 0.5, btVector3(0.15, 0.01, 0.2));
        ball->setLinearVelocity(btVector3(0, 0, -2));
        ball->setActivationState(DISABLE_DEACTIVATION);
        Momentum before;
        before.add(rod->rod());
        before.add(*ball);
        bool touched = false;
        scene.run(0.5, 1.0 / 240, [&] { touched = touched || !rod->contacts().empty(); });
        ASSERT_TRUE(touched);
        ASSERT_FALSE(rod->rod().failed()) << rod->rod().error();
        Momentum after;
        after.add(rod->rod());
        after.add(*ball);
        const double p0 = cga::norm(before.linear), L0 = cga::norm(before.angular);
        std::printf("%s: linear momentum drift %.2e of %.3g, angular %.2e of %.3g; ball v %.4g\n",
                    order == ElementOrder::Linear ? "linear" : "quadratic", cga::norm(after.linear - before.linear) / p0, p0,
                    cga::norm(after.angular - before.angular) / L0, L0, double(ball->getLinearVelocity().z()));
        EXPECT_GT(double(ball->getLinearVelocity().z()), -1.9);  // the ball gave the rod momentum
        EXPECT_LT(cga::norm(after.linear - before.linear), 0.01 * p0);
        EXPECT_LT(cga::norm(after.angular - before.angular), 0.01 * L0);
    }
}

// A ball dropped on a rod pinned at both ends comes to rest on it; the rod's sag under the ball
// matches the static solution of the same rod under its own weight and the ball's, spread over
// the nodes the ball rests on in proportion to their contact forces. The rod is a strip (12 x 3 cm)
// so that the ball's dent holds it (on a narrow rod a ball balances on a line and rolls off).
TEST(BulletCoupling, BallRestsOnPinnedRodWithTheStaticSag) {
    Scene scene;
    auto settings = strip(12, 2);  // nodes 2.5 cm apart along and 3 cm across: the ball rests on several
    RodBody* rod = scene.rod(settings, at(0, 0, 0));
    rod->rod().pin(ends(rod->rod()));
    const double mass = 1.0;
    btRigidBody* ball = scene.body(scene.shape<btSphereShape>(btScalar(0.05)), mass, btVector3(0, 0, 0.08));
    // Rolling friction is not modelled: Bullet's angular damping stands in for it, so that the
    // ball stops rolling about in its dent (damping changes no static figure).
    ball->setDamping(btScalar(0.5), btScalar(2.0));
    // Settled by 2 s (the ball under 1 cm/s); 3 s, for the suite's time under ASan (the mid sag is
    // then 1.18% of the ball's part off the static one, 0.73% at 6 s).
    scene.run(3.0, 1.0 / 240);
    ASSERT_FALSE(rod->rod().failed()) << rod->rod().error();
    EXPECT_LT(ball->getLinearVelocity().length(), 2e-2);  // (float Bullet: 1 cm/s of chatter)

    // The static reference: the ball's weight on the touched nodes, by their last impulses (a
    // contact on a surface triangle shares its impulse by the triangle's weights).
    std::vector<int> nodes;
    std::vector<double> share;
    double total = 0;
    for (const RodContact& c : rod->contacts())
        if (c.object == ball)
            for (size_t k = 0; k < 3; ++k) {
                if (c.nodes[k] < 0) continue;
                nodes.push_back(c.nodes[k]);
                share.push_back(c.weights[k] * double(c.impulse.z()));
                total += c.weights[k] * double(c.impulse.z());
            }
    ASSERT_FALSE(nodes.empty());
    Rod reference(settings, cga::Motor{});
    reference.pin(ends(reference));
    reference.setGravity({0, 0, -9.81});
    for (size_t k = 0; k < nodes.size(); ++k)
        reference.setExternalWrench(nodes[k], cga::wrench({0, 0, 0}, {0, 0, -mass * 9.81 * share[k] / total}));
    ASSERT_TRUE(reference.solveStatic().converged);
    Rod ownWeight(settings, cga::Motor{});
    ownWeight.pin(ends(ownWeight));
    ownWeight.setGravity({0, 0, -9.81});
    ASSERT_TRUE(ownWeight.solveStatic().converged);

    const int mid = restNodesWhere(rod->rod(), [](const cga::Vec3& x) {
        return std::abs(x.x) < 1e-9 && std::abs(x.y) < 1e-9 && x.z < -0.0149;
    }).at(0);
    const double simulated = rod->rod().position(mid).z, expected = reference.position(mid).z;
    const double ballPart = expected - ownWeight.position(mid).z;
    std::printf("mid sag: simulated %.5g m, static %.5g m (ball's part %.5g m, %zu nodes), error %.2f%% of the ball's part\n",
                simulated, expected, ballPart, nodes.size(), 100 * std::abs(simulated - expected) / std::abs(ballPart));
    EXPECT_LT(std::abs(simulated - expected), 0.05 * std::abs(ballPart));
    // It rests on the rod's surface: every contact point on the rod (a node, or a point of a
    // triangle) no more than 0.1 mm into the ball and at most 0.5 mm from it (the rest gap).
    for (const RodContact& c : rod->contacts()) {
        if (c.object != ball) continue;
        cga::Vec3 x{0, 0, 0};
        for (size_t k = 0; k < 3; ++k)
            if (c.nodes[k] >= 0) x = x + c.weights[k] * rod->rod().position(c.nodes[k]);
        const double d = cga::norm(v3(ball->getCenterOfMassPosition()) - x);
        EXPECT_GT(d, 0.05 - 1e-4);
        EXPECT_LT(d, 0.05 + 5e-4);
    }
}

// A ball at 20 m/s against a thin stiff rod does not pass through: a substep of 1/2000 s keeps its
// travel per substep (1 cm) below the rod's thickness (2 cm), as rod_world.h says.
TEST(BulletCoupling, FastBallDoesNotPassThroughThinRod) {
    Scene scene(0.0);
    auto settings = softRod(0.6, 0.02, 12, Integrator::VerletIC, Warping::None, 1e9, 0.0, 0.0);
    RodBody* rod = scene.rod(settings, at(0, 0, 0));
    rod->rod().pin(ends(rod->rod()));
    ContactSettings hard = rod->rod().contact();
    hard.hardness = 1e5;
    rod->rod().setContact(hard);
    btRigidBody* ball = scene.body(scene.shape<btSphereShape>(btScalar(0.02)), 0.1, btVector3(0.02, 0, 0.1));
    ball->setLinearVelocity(btVector3(0, 0, -20));
    const int mid = restNodesWhere(rod->rod(), [](const cga::Vec3& x) { return std::abs(x.x) < 1e-9 && x.z > 0.009; }).at(0);
    double lowestGap = INFINITY;
    scene.run(0.1, 1.0 / 2000, [&] {
        lowestGap = std::min(lowestGap, double(ball->getCenterOfMassPosition().z()) - rod->rod().position(mid).z);
    });
    ASSERT_FALSE(rod->rod().failed()) << rod->rod().error();
    std::printf("fast ball: closest centre-to-rod-top gap %.4g m (ball radius 0.02), ball vz after %.3g m/s, rod steps %d\n",
                lowestGap, double(ball->getLinearVelocity().z()), scene.world.rodSystem().lastRodSteps());
    EXPECT_GT(lowestGap, 0.0);                                // never past the rod's top surface
    EXPECT_GT(double(ball->getLinearVelocity().z()), 0.0);    // it came back
}

// A rod dropped onto a pinned strip rests along it: contact through both sphere trees, each
// rod's nodes against the other's surface triangles; the strip carries the rod's weight.
TEST(BulletCoupling, RodRestsOnAnotherRod) {
    Scene scene;
    auto settings = strip();
    RodBody* lower = scene.rod(settings, at(0, 0, 0));
    lower->rod().pin(ends(lower->rod()));
    // Laid on it from 1 cm (a stiff pinned strip is a trampoline: from higher, it throws the rod).
    RodBody* upper = scene.rod(softRod(0.5, 0.04, 5, Integrator::VerletIC, Warping::None, 1e7), at(0, 0, 0.045));
    scene.run(3.0, 1.0 / 240);
    ASSERT_FALSE(lower->rod().failed()) << lower->rod().error();
    ASSERT_FALSE(upper->rod().failed()) << upper->rod().error();
    // Gap between the upper rod's bottom and the lower rod's top at the middle.
    auto at0 = [](const Rod& r, double z) {
        // (1e-6: a float Bullet places the rod by a float transform)
        return restNodesWhere(r, [&](const cga::Vec3& x) { return std::abs(x.x) < 1e-6 && std::abs(x.y) < 1e-6 && std::abs(x.z - z) < 1e-6; }).at(0);
    };
    const double gap = upper->rod().position(at0(upper->rod(), 0.045 - 0.02)).z - lower->rod().position(at0(lower->rod(), 0.015)).z;
    const cga::Vec3 c = meanPosition(upper->rod());
    int touching = 0;
    for (const RodContact& contact : upper->contacts()) touching += contact.object == lower ? 1 : 0;
    // The lower rod carries the upper one: the contact forces on the two are equal and opposite
    // and add up to the upper rod's weight, and the lower rod's sag is the static solution under
    // its own weight and those forces.
    double onUpper = 0, onLower = 0;
    Rod reference(settings, cga::Motor{});
    reference.pin(ends(reference));
    reference.setGravity({0, 0, -9.81});
    std::vector<cga::Vec3> loads(static_cast<size_t>(reference.nodeCount()), cga::Vec3{0, 0, 0});
    for (const RodContact& contact : upper->contacts()) onUpper += double(contact.impulse.z()) * 240;
    for (const RodContact& contact : lower->contacts()) {
        onLower += double(contact.impulse.z()) * 240;
        loads[static_cast<size_t>(contact.node)] = loads[static_cast<size_t>(contact.node)] + 240.0 * v3(contact.impulse);
    }
    for (int i = 0; i < reference.nodeCount(); ++i)
        if (cga::norm(loads[static_cast<size_t>(i)]) > 0)
            reference.setExternalWrench(i, cga::wrench({0, 0, 0}, loads[static_cast<size_t>(i)]));
    ASSERT_TRUE(reference.solveStatic().converged);
    const double weight = upper->rod().settings().totalMass() * 9.81;
    const int mid = at0(lower->rod(), -0.015);
    const double sag = lower->rod().position(mid).z, expected = reference.position(mid).z;
    // The least distance of the two surfaces (GJK between their triangles): where it rests.
    const double rest = surfaceGap(*upper, *lower);
    std::printf("rod on rod: surfaces %.3g mm apart (contact radius %.3g mm; %.3g mm at the middle nodes, the strip curved "
                "under the straighter rod), centre (%.3g %.3g), %d nodes touching; contact force on the upper %.4g N, on "
                "the lower %.4g N (weight %.4g N); lower sag %.5g m, static %.5g m\n",
                1e3 * rest, 1e3 * upper->contactRadius(), 1e3 * gap, c.x, c.y, touching, onUpper, onLower, weight, sag, expected);
    EXPECT_GT(gap, 0.0);
    EXPECT_GT(rest, 0.0);
    EXPECT_LE(rest, std::max(5e-4, 0.02 * 0.04));  // it rests on the surface: the bound
    EXPECT_GT(touching, 5);
    EXPECT_LT(std::hypot(c.x, c.y), 0.06);
    EXPECT_NEAR(onUpper, weight, 0.01 * weight);
    EXPECT_NEAR(onLower, -weight, 0.01 * weight);
    EXPECT_NEAR(sag, expected, 0.02 * std::abs(expected));
}

// Zero gravity, no mass-proportional damping: a thinner, stiffer, lighter rod falls onto a thick
// soft free one (different sections, stiffnesses, node masses, contact hardnesses): flat, its
// bottom face within the other's top face (nodes against faces), and across it at right angles
// between their nodes (edges against faces). The contact is equal and opposite: each rod sees the
// other at the time and velocity of its own force evaluation (Rod::stateAtEvaluation), and both
// sides of a contact take the same spring, damping and damping limit. What the two rods report in
// every substep adds up to round-off, and their total linear momentum stays what the falling rod
// brought. (Before: 3% and 1% with nodes against faces, read at each rod's own time; 11% and 8%
// once the edges' contacts made the contact stiffer.)
TEST(BulletCoupling, RodRodContactIsEqualAndOpposite) {
    for (const bool across : {false, true}) {
        Scene scene(0.0);
        RodBody* lower = scene.rod(softRod(0.6, 0.04, 6, Integrator::VerletIC, Warping::None, 1e6, 1e-4, 0.0), at(0, 0, 0));
        const btTransform place = across ? at(0.075, 0.025, 0.035, btQuaternion(btVector3(0, 0, 1), btScalar(M_PI / 2)))
                                         : at(0, 0.0075, 0.035);
        RodBody* upper = scene.rod(softRod(0.4, 0.025, 4, Integrator::VerletIC, Warping::None, 3e6, 1e-4, 0.0), place);
        ASSERT_NE(lower->rod().contact().hardness, upper->rod().contact().hardness);
        ASSERT_NE(lower->rod().settings().masses()[0], upper->rod().settings().masses()[0]);
        upper->rod().setVelocity(cga::Vec3{0, 0, -0.5});
        Momentum before;
        before.add(lower->rod());
        before.add(upper->rod());
        double worstMismatch = 0, largest = 0;  // of the two rods' reported impulses in one substep, N s
        cga::Vec3 onUpper{0, 0, 0};
        scene.run(0.1, 1.0 / 1000, [&] {
            cga::Vec3 up{0, 0, 0}, down{0, 0, 0};
            for (const RodContact& c : upper->contacts())
                if (c.object == lower) up = up + v3(c.impulse);
            for (const RodContact& c : lower->contacts())
                if (c.object == upper) down = down + v3(c.impulse);
            worstMismatch = std::max(worstMismatch, cga::norm(up + down));
            largest = std::max(largest, cga::norm(up));
            onUpper = onUpper + up;
        });
        ASSERT_FALSE(lower->rod().failed()) << lower->rod().error();
        ASSERT_FALSE(upper->rod().failed()) << upper->rod().error();
        Momentum after;
        after.add(lower->rod());
        after.add(upper->rod());
        const double p0 = cga::norm(before.linear);
        std::printf("rod %s free rod: impulse on the upper %.4g N s (z), largest in a substep %.3g N s, worst mismatch of "
                    "the two rods' %.3g N s; momentum %.6g -> (%.3g %.3g %.6g) N s\n",
                    across ? "across a" : "on a", onUpper.z, largest, worstMismatch, before.linear.z, after.linear.x,
                    after.linear.y, after.linear.z);
        EXPECT_GT(onUpper.z, 0.5 * p0);  // it was stopped or thrown back
        // Round-off: in float Bullet (rods placed by a float transform, contact planes kept in
        // float) 1.9e-9 of the momentum was measured, below float's epsilon (1.2e-7).
        const double tolerance = sizeof(btScalar) == sizeof(double) ? 1e-9 : 1e-7;
        EXPECT_LT(worstMismatch, tolerance * largest);
        EXPECT_LT(cga::norm(after.linear - before.linear), tolerance * p0);
    }
}

// The same impact between two implicit rods, which step in turn (block Gauss-Seidel): the lower
// one steps first and holds the upper where it is (Rod::stateAtEvaluation), the upper then meets
// the lower's new state and is stopped. No momentum is made: when the lower saw the upper in free
// flight (x + dt v) the pair ended with four times the momentum the falling rod brought (-0.50
// against -0.125 N s in 0.3 s, 1/240 s). The impact's momentum is not all passed on either (the lower rod feels the
// upper's push only through the overlap left after its stop): what the lower rod takes is
// printed, not bound (README, limits).
TEST(BulletCoupling, ImplicitRodRodImpactMakesNoMomentum) {
    Scene scene(0.0);
    RodBody* lower = scene.rod(softRod(0.6, 0.04, 6, Integrator::Implicit, Warping::None, 1e6, 0.0, 0.0), at(0, 0, 0));
    RodBody* upper = scene.rod(softRod(0.4, 0.025, 4, Integrator::Implicit, Warping::None, 3e6, 0.0, 0.0),
                               at(0.075, 0.025, 0.035, btQuaternion(btVector3(0, 0, 1), btScalar(M_PI / 2))));
    upper->rod().setVelocity(cga::Vec3{0, 0, -0.5});
    Momentum before;
    before.add(upper->rod());
    scene.run(0.3, 1.0 / 240);
    ASSERT_FALSE(lower->rod().failed()) << lower->rod().error();
    ASSERT_FALSE(upper->rod().failed()) << upper->rod().error();
    Momentum onLower, onUpper;
    onLower.add(lower->rod());
    onUpper.add(upper->rod());
    std::printf("implicit rods: momentum %.4g -> lower %.4g, upper %.4g N s (z)\n", before.linear.z, onLower.linear.z,
                onUpper.linear.z);
    EXPECT_GT(onUpper.linear.z, 0.5 * before.linear.z);  // stopped (or thrown back)
    EXPECT_LE(cga::norm(onLower.linear + onUpper.linear), 1.01 * cga::norm(before.linear));
    EXPECT_LE(onLower.linear.z, 0.0);  // pushed down, if at all, not pulled up
}

}  // namespace
}  // namespace cgarods::test
