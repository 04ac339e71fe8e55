// The implicit Newton step: stable at a game's 1/60 s for a stiff beam, its total energy never
// rising with contacts in it (undamped, frictionless: backward Euler only takes energy out), and
// its Newton iterations converging.
#include <algorithm>
#include <cstdio>

#include "../rod_test_util.h"

namespace cgarods::test {
namespace {

// A clamped 1 m x 5 cm cantilever, E = 1e8 Pa, at Bullet's default 1/60 s: the explicit rod
// would need about 1,300 steps a substep. The implicit one takes one and settles at the static
// sag (both corotational, the same mesh), with Newton's iterations (a fresh matrix each) and with
// the quasi-Newton ones (the held matrix first, ImplicitSettings::quasiNewton, the default):
// the same sag, from fewer factorisations.
TEST(ImplicitNewton, StiffBeamAtASixtiethOfASecondSettlesAtItsStaticSag) {
    Beam beam;
    beam.width = beam.height = 0.05;
    beam.E = 1e8;
    Material m = beam.material();
    m.setRayleighDamping(2.0, 0.0);
    auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 10, 1), m, Integrator::Implicit, Warping::PerElement);
    Rod reference(s);
    reference.pin(nodesWhere(s->mesh(), atRoot()));
    reference.setGravity({0, 0, -9.81});
    ASSERT_TRUE(reference.solveStatic().converged);
    const double dt = 1.0 / 60;
    // The explicit rod's stable step on this mesh (an implicit rod's own has no limit).
    const Rod verlet(std::make_shared<RodSettings>(s->mesh(), m, Integrator::VerletIC, Warping::PerElement));
    ASSERT_GT(dt, 100 * verlet.criticalTimeStep());
    int factorisations[2] = {0, 0};
    for (bool quasi : {false, true}) {
        Rod rod(s);
        rod.pin(nodesWhere(s->mesh(), atRoot()));
        rod.setGravity({0, 0, -9.81});
        ImplicitSettings settings = rod.implicitSettings();
        settings.quasiNewton = quasi;
        rod.setImplicitSettings(settings);
        int worstIterations = 0, worstFactorisations = 0;
        for (int n = 0; n < 300; ++n) {
            ASSERT_TRUE(rod.step(dt).ok) << rod.error();
            EXPECT_TRUE(rod.lastStepConverged()) << "step " << n;
            worstIterations = std::max(worstIterations, rod.lastNewtonIterations());
            worstFactorisations = std::max(worstFactorisations, rod.lastNewtonFactorisations());
            factorisations[quasi] += rod.lastNewtonFactorisations();
        }
        const int tip = rod.nodeCount() - 1;
        std::printf("  %s: tip z %.6f m, static %.6f m; at most %d iterations (%d factorisations) a step, %d factorisations\n",
                    quasi ? "quasi-Newton" : "Newton", rod.position(tip).z, reference.position(tip).z, worstIterations,
                    worstFactorisations, factorisations[quasi]);
        EXPECT_NEAR(rod.position(tip).z, reference.position(tip).z, 1e-3 * std::abs(reference.position(tip).z));
        // Newton: the first steps from rest; 1 to 2 once it swings. Quasi-Newton: each step ends
        // by the same tolerance and budget of fresh matrices.
        EXPECT_LE(quasi ? worstFactorisations : worstIterations, 6);
        EXPECT_LE(worstIterations, 2 * settings.maxIterations);
    }
    EXPECT_LT(factorisations[1], factorisations[0] / 2);
}

// A rod dropped tilted onto a plane, undamped and frictionless: the total energy (kinetic,
// elastic, gravity, contact springs) of every step is at most the last one's.
TEST(ImplicitNewton, EnergyNeverRisesWithContacts) {
    Beam beam;
    beam.length = 0.5;
    beam.width = beam.height = 0.04;
    beam.E = 1e6;
    for (double dt : {1.0 / 60, 1.0 / 240}) {
        auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 6, 1), beam.material(), Integrator::Implicit,
                                               Warping::PerElement);
        Rod rod(s, cga::toMotor(cga::translator({0, 0, 0.1})) * cga::toMotor(cga::rotor({0, 1, 0}, -0.3)));
        rod.setGravity({0, 0, -9.81});
        ContactSettings contact;
        contact.hardness = 1e4;
        contact.damping = 0;
        contact.friction = 0;
        rod.setContact(contact);
        rod.addPlane(cga::plane({0, 0, 1}, 0.0));
        double last = rod.diagnostics().totalEnergy(), worstRise = 0;
        int touching = 0, unconverged = 0;
        const int steps = static_cast<int>(2.0 / dt);
        for (int n = 0; n < steps; ++n) {
            ASSERT_TRUE(rod.step(dt).ok) << rod.error();
            const double e = rod.diagnostics().totalEnergy();
            unconverged += rod.lastStepConverged() ? 0 : 1;
            worstRise = std::max(worstRise, e - last);
            last = e;
            touching = std::max(touching, rod.diagnostics().contacts);
        }
        std::printf("  dt %.4f s: largest rise of the total energy in a step %.3g J (of %.3g J); up to %d nodes touching; "
                    "%d of %d steps ended unconverged at the iteration limit\n",
                    dt, worstRise, rod.diagnostics().totalEnergy(), touching, unconverged, steps);
        EXPECT_GT(touching, 0);
        EXPECT_LE(worstRise, 1e-9);
        // Where contacts come and go within a step Newton converges linearly (the active set
        // changes between iterates): a few impact steps end at the limit, unconverged.
        EXPECT_LE(unconverged, steps / 25);
    }
}

}  // namespace
}  // namespace cgarods::test
