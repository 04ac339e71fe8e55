// Rod dynamics: integrator accuracy and stability, energy, boundary conditions, loads, plane
// contact with friction, failure detection, rejected input.
#include <cstdio>

#include "rod_test_util.h"

namespace cgarods::test {
namespace {

std::vector<int> rootNodes(const TetMesh& mesh) {
    return nodesWhere(mesh, atRoot());
}

// Lowest mode of the clamped cantilever (mass-normalised) and its angular frequency.
Eigen::VectorXd firstMode(const RodSettings& s, double* omega) {
    FreeSystem sys(s, rootNodes(s.mesh()));
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(sys.K);
    Eigen::VectorXd x = Eigen::VectorXd::Ones(sys.K.rows());
    for (int it = 0; it < 300; ++it) {
        const Eigen::VectorXd Mx = sys.M.cwiseProduct(x);  // not aliased with x in the solve
        x = ldlt.solve(Mx);
        x /= std::sqrt(x.dot(sys.M.cwiseProduct(x)));
    }
    *omega = std::sqrt(x.dot(sys.K * x));
    return sys.expand(x);
}

// Displaces every node by u (3n): S <- T(u_i) S.
void displace(Rod& rod, const Eigen::VectorXd& u) {
    for (int i = 0; i < rod.nodeCount(); ++i)
        rod.applyMotor(cga::toMotor(cga::translator({u[3 * i], u[3 * i + 1], u[3 * i + 2]})), {i});
}

double maxDeviation(const Rod& rod, const Eigen::VectorXd& u) {
    double e = 0;
    for (int i = 0; i < rod.nodeCount(); ++i) {
        const cga::Vec3 want = rod.restPosition(i) + cga::Vec3{u[3 * i], u[3 * i + 1], u[3 * i + 2]};
        e = std::max(e, cga::norm(rod.position(i) - want));
    }
    return e;
}

// 1 x 0.1 x 0.06 m: the section is not square, so the two first bending modes have distinct
// frequencies and the lowest one is a clean single mode.
std::shared_ptr<RodSettings> smallCantilever(Integrator integrator, ElementOrder order = ElementOrder::Quadratic) {
    Beam beam;
    beam.height = 0.06;
    return std::make_shared<RodSettings>(beam.mesh(order, 5, 1), beam.material(), integrator, Warping::None);
}

// A node of the free end (the first with the largest x).
int rod0TipNode(const RodSettings& s) {
    const auto& nodes = s.mesh().nodes;
    int tip = 0;
    for (size_t i = 1; i < nodes.size(); ++i)
        if (nodes[i].x > nodes[static_cast<size_t>(tip)].x + 1e-12) tip = static_cast<int>(i);
    return tip;
}

// Error at time T of a rod released from its first mode shape, against u0 cos(omega t).
double modeError(Integrator integrator, double dt, double T) {
    auto s = smallCantilever(integrator);
    double omega;
    const Eigen::VectorXd mode = firstMode(*s, &omega);
    const Eigen::VectorXd u0 = (1e-3 / mode.cwiseAbs().maxCoeff()) * mode;
    Rod rod(s);
    rod.pin(rootNodes(s->mesh()));
    displace(rod, u0);
    const int steps = static_cast<int>(std::lround(T / dt));
    for (int k = 0; k < steps; ++k) EXPECT_TRUE(rod.step(dt).ok);
    return maxDeviation(rod, std::cos(omega * steps * dt) * u0);
}

TEST(Integrators, ConvergenceOrderInTime) {
    auto s = smallCantilever(Integrator::VerletIC);
    const double dt0 = 0.8 * Rod(s).criticalTimeStep(), T = 0.25;
    std::printf("  convergence in dt, first mode of the clamped cantilever over %.2f s (dt0 = %.3g s)\n", T, dt0);
    for (Integrator integrator : {Integrator::VerletIC, Integrator::ExplicitIC}) {
        double e[3];
        for (int k = 0; k < 3; ++k) e[k] = modeError(integrator, dt0 / (1 << k), T);
        const double order = std::log2(e[1] / e[2]);
        const char* name = integrator == Integrator::VerletIC ? "Verlet IC (16-18)" : "explicit IC (10-12)";
        std::printf("  %-20s errors %.3g %.3g %.3g m, order %.2f\n", name, e[0], e[1], e[2], order);
        if (integrator == Integrator::VerletIC) {
            EXPECT_GE(order, 1.8);
        } else {
            EXPECT_NEAR(order, 1.0, 0.3);
        }
    }
}

TEST(Integrators, UndampedVerletConservesEnergy) {
    auto s = smallCantilever(Integrator::VerletIC);
    Rod rod(s);
    rod.pin(rootNodes(s->mesh()));
    // Released from the static deflection under a tip load: every mode a little.
    FreeSystem sys(*s, rootNodes(s->mesh()));
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(sys.K);
    displace(rod, sys.expand(ldlt.solve(sys.restrict(faceLoad(s->mesh(), 1.0, {0, 0, -50.0})))));
    const double E0 = rod.diagnostics().totalEnergy();
    ASSERT_GT(E0, 0.0);
    const double dt = 0.5 * rod.criticalTimeStep();
    double drift = 0;
    for (int k = 0; k < 10000; ++k) {
        ASSERT_TRUE(rod.step(dt).ok);
        drift = std::max(drift, std::abs(rod.diagnostics().totalEnergy() / E0 - 1.0));
    }
    std::printf("  Verlet, 10^4 steps at dt = %.3g s (0.5 dt_crit): max energy drift %.2e (relative)\n", dt, drift);
    EXPECT_LT(drift, 0.005);
}

TEST(Integrators, ImplicitIsStableFarPastTheCriticalStep) {
    auto s = smallCantilever(Integrator::Implicit);
    Rod rod(s);
    rod.pin(rootNodes(s->mesh()));
    double omega;
    const Eigen::VectorXd mode = firstMode(*s, &omega);
    displace(rod, (1e-3 / mode.cwiseAbs().maxCoeff()) * mode);
    // Stir the high modes too: a jolt on the tip nodes.
    for (int i : nodesWhere(s->mesh(), atTip(1)))
        rod.applyMotor(cga::toMotor(cga::translator({1e-4, -2e-4, 3e-4})), {i});
    const double dt = 50.0 * rod.criticalTimeStep();
    double previous = rod.diagnostics().totalEnergy();
    for (int k = 0; k < 200; ++k) {
        const StepReport r = rod.step(dt);
        ASSERT_TRUE(r.ok) << r.message;
        const double E = rod.diagnostics().totalEnergy();
        ASSERT_LE(E, previous * (1 + 1e-12)) << "step " << k;
        previous = E;
    }
    EXPECT_LT(previous, rod.diagnostics().energyBudget);
}

// Numerical damping you can choose (ImplicitSettings::scheme): the cantilever released from its
// first mode, undamped, at 20 implicit steps a period. Backward Euler damps the swing by about
// (omega dt)^2 / 2 a step; BDF2 keeps it.
TEST(Integrators, Bdf2KeepsTheFirstModeSwingingWhereBackwardEulerDampsIt) {
    auto s = smallCantilever(Integrator::Implicit);
    double omega;
    const Eigen::VectorXd mode = firstMode(*s, &omega);
    const Eigen::VectorXd u0 = (1e-3 / mode.cwiseAbs().maxCoeff()) * mode;
    const double period = 2 * M_PI / omega, dt = period / 20;
    const int tip = rod0TipNode(*s);
    double decay[2];
    for (int scheme = 0; scheme < 2; ++scheme) {
        Rod rod(s);
        rod.pin(rootNodes(s->mesh()));
        ImplicitSettings implicit;
        implicit.scheme = scheme ? ImplicitScheme::BDF2 : ImplicitScheme::BackwardEuler;
        rod.setImplicitSettings(implicit);
        displace(rod, u0);
        const double z0 = rod.restPosition(tip).z;
        // The swing's amplitude in the first and in the fifth period.
        double first = 0, fifth = 0;
        int bdf2Steps = 0;
        for (int n = 0; n < 100; ++n) {
            ASSERT_TRUE(rod.step(dt).ok) << rod.error();
            bdf2Steps += rod.lastStepBdf2() ? 1 : 0;
            const double a = std::abs(rod.position(tip).z - z0);
            if (n < 20) first = std::max(first, a);
            if (n >= 80) fifth = std::max(fifth, a);
        }
        decay[scheme] = 1.0 - std::pow(fifth / first, 0.25);  // the amplitude lost a period
        EXPECT_EQ(bdf2Steps, scheme ? 99 : 0);                 // the first step has no history
    }
    std::printf("  20 steps a period: amplitude lost a period, backward Euler %.1f%%, BDF2 %.1f%%\n", 100 * decay[0], 100 * decay[1]);
    EXPECT_GT(decay[0], 0.4);            // (1 + (omega dt)^2)^-10 = 0.39 kept a period
    EXPECT_LT(decay[1], 0.2 * decay[0]);
}

TEST(Integrators, BadImplicitSettingsAreRefusedByName) {
    auto s = smallCantilever(Integrator::Implicit);
    Rod rod(s);
    const auto refused = [&](const ImplicitSettings& bad, const std::string& field) {
        try {
            rod.setImplicitSettings(bad);
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
            return;
        }
        ADD_FAILURE() << field << " accepted";
    };
    ImplicitSettings bad;
    bad.maxIterations = 0;
    refused(bad, "maxIterations");
    bad = ImplicitSettings{};
    bad.tolerance = std::nan("");
    refused(bad, "tolerance");
    bad = ImplicitSettings{};
    bad.contactDampingDepth = -1e-4;
    refused(bad, "contactDampingDepth");
    bad.contactDampingDepth = INFINITY;
    refused(bad, "contactDampingDepth");
    bad = ImplicitSettings{};
    bad.frictionStretch = -1e-5;
    refused(bad, "frictionStretch");
    bad.frictionStretch = std::nan("");
    refused(bad, "frictionStretch");
    bad = ImplicitSettings{};
    bad.maxHalvings = -1;
    refused(bad, "maxHalvings");
    bad.maxHalvings = 11;
    refused(bad, "maxHalvings");
    EXPECT_DOUBLE_EQ(rod.implicitSettings().contactDampingDepth, ImplicitSettings{}.contactDampingDepth);  // nothing half-done
}

TEST(Integrators, ExplicitPastTheCriticalStepIsReportedAndStopped) {
    for (Integrator integrator : {Integrator::VerletIC, Integrator::ExplicitIC}) {
        auto s = smallCantilever(integrator);
        Rod rod(s);
        rod.pin(rootNodes(s->mesh()));
        double omega;
        const Eigen::VectorXd mode = firstMode(*s, &omega);
        displace(rod, (1e-3 / mode.cwiseAbs().maxCoeff()) * mode);
        const double dt = 1.5 * rod.criticalTimeStep();
        StepReport r;
        int k = 0;
        for (; k < 2000 && r.ok; ++k) {
            r = rod.step(dt);
            if (k == 0) {
                EXPECT_TRUE(r.exceededCriticalStep);
            }
        }
        ASSERT_FALSE(r.ok) << "an unstable rod was not stopped";
        EXPECT_NE(r.message.find("unstable"), std::string::npos) << r.message;
        EXPECT_TRUE(rod.failed());
        for (int i = 0; i < rod.nodeCount(); ++i) ASSERT_TRUE(cga::isFinite(rod.position(i)));
        EXPECT_FALSE(rod.step(dt).ok);  // stays stopped
        std::printf("  %s at 1.5 dt_crit stopped after %d steps: %s\n",
                    integrator == Integrator::VerletIC ? "Verlet" : "explicit", k, r.message.c_str());
    }
}

// A game's respawn: a rod stopped as unstable, reset, is back at its placed rest pose, at rest,
// with a fresh budget, and steps stably again; a driven node is where its drive holds it now.
TEST(Rod, ResetBringsAFailedRodBackToWhereItWasMade) {
    auto s = smallCantilever(Integrator::VerletIC);
    const cga::Motor placement = cga::toMotor(cga::translator({0.3, -0.2, 1.0})) * cga::toMotor(cga::rotor({0, 0, 1}, 0.7));
    Rod rod(s, placement);
    const Rod made(s, placement);
    const std::vector<int> root = rootNodes(s->mesh());
    rod.drive(root, [](double t) { return cga::toMotor(cga::translator({0, 0, 0.01 * t})); });
    rod.setGravity({0, 0, -9.81});
    rod.setVelocity({0.5, 0, 0});
    const double dt = 1.5 * rod.criticalTimeStep();
    for (int k = 0; k < 2000 && !rod.failed(); ++k) rod.step(dt);
    ASSERT_TRUE(rod.failed()) << "the rod did not fail at 1.5 dt_crit";
    const double t = rod.diagnostics().time;

    rod.reset();
    EXPECT_FALSE(rod.failed());
    EXPECT_EQ(rod.diagnostics().time, t);  // time goes on
    std::vector<char> driven(static_cast<size_t>(rod.nodeCount()), 0);
    for (int i : root) driven[static_cast<size_t>(i)] = 1;
    double worst = 0, fastest = 0;
    for (int i = 0; i < rod.nodeCount(); ++i) {
        const cga::Vec3 expect = made.position(i) + cga::Vec3{0, 0, driven[static_cast<size_t>(i)] ? 0.01 * t : 0.0};
        worst = std::max(worst, cga::norm(rod.position(i) - expect));
        fastest = std::max(fastest, cga::norm(rod.velocity(i)));
    }
    EXPECT_LT(worst, 1e-12);
    EXPECT_EQ(fastest, 0.0);
    EXPECT_NEAR(rod.diagnostics().energyBudget, rod.diagnostics().totalEnergy(), 1e-12);

    // And it steps again, stably, below its critical step.
    for (int k = 0; k < 400; ++k) ASSERT_TRUE(rod.step(0.5 * rod.criticalTimeStep()).ok) << rod.error();
    double sag = 0;
    for (int i = 0; i < rod.nodeCount(); ++i) sag = std::max(sag, cga::norm(rod.position(i) - made.position(i)));
    EXPECT_GT(sag, 0.0);
    EXPECT_LT(sag, 0.05);  // m: a cantilever sagging under gravity, not a blow-up
    std::printf("  reset at t = %.4f s: nodes %.2g m from where they were made, then 400 stable steps, largest move %.3g mm\n", t, worst,
                1e3 * sag);
}

TEST(Rod, FreeFallUnderGravity) {
    auto s = smallCantilever(Integrator::VerletIC);
    Rod rod(s);
    rod.setGravity({0, 0, -9.81});
    const double dt = 0.5 * rod.criticalTimeStep();
    const int steps = 2000;
    for (int k = 0; k < steps; ++k) ASSERT_TRUE(rod.step(dt).ok);
    const double t = steps * dt;
    for (int i = 0; i < rod.nodeCount(); ++i) {
        EXPECT_NEAR(rod.position(i).z - rod.restPosition(i).z, -0.5 * 9.81 * t * t, 1e-9);
        EXPECT_NEAR(rod.velocity(i).z, -9.81 * t, 1e-9);
    }
    // Only round-off strains a rigidly falling rod (u is a large translation in K u).
    EXPECT_LT(rod.diagnostics().elasticEnergy, 1e-10 * rod.diagnostics().kineticEnergy);
}

TEST(Rod, ForceOnANodeGivesTheImpulse) {
    auto s = smallCantilever(Integrator::VerletIC);
    Rod rod(s);
    const cga::Vec3 F{0.5, -1.0, 2.0};
    rod.setExternalWrench(7, cga::wrench({0, 0, 0}, F));
    const double dt = 0.5 * rod.criticalTimeStep();
    const int steps = 500;
    for (int k = 0; k < steps; ++k) ASSERT_TRUE(rod.step(dt).ok);
    cga::Vec3 p{0, 0, 0};
    for (int i = 0; i < rod.nodeCount(); ++i) p = p + s->masses()[static_cast<size_t>(i)] * rod.velocity(i);
    const double t = steps * dt;
    EXPECT_LT(cga::norm(p - t * F), 1e-9 * cga::norm(t * F));  // momentum = impulse
}

TEST(Rod, TorqueOnANodeSpinsItsFrameOnly) {
    auto s = smallCantilever(Integrator::VerletIC);
    Rod rod(s);
    rod.setExternalWrench(3, cga::wrench({0, 0, 3.0}, {0, 0, 0}));
    const double dt = 0.5 * rod.criticalTimeStep();
    const int steps = 500;
    for (int k = 0; k < steps; ++k) ASSERT_TRUE(rod.step(dt).ok);
    // Identity inertia (eq. 13): w = tau t; a mass point's location does not move.
    EXPECT_NEAR(cga::angular(rod.twist(3)).z, 3.0 * steps * dt, 1e-9);
    EXPECT_LT(rod.diagnostics().maxDisplacement, 1e-15);
}

TEST(Rod, WrenchOnANodeSetHasTheWrenchAsResultant) {
    auto s = smallCantilever(Integrator::VerletIC);
    Rod rod(s);
    const std::vector<int> tip = nodesWhere(s->mesh(), atTip(1));
    const cga::Vec3 tau{0.7, -0.2, 0.4}, F{0.1, 0.2, -0.3};
    rod.setExternalWrench(tip, cga::wrench(tau, F));  // about the world origin
    cga::Vec3 sumF{0, 0, 0}, sumM{0, 0, 0};
    for (int i : tip) {
        const cga::Vec3 f = rod.externalForce(i);
        sumF = sumF + f;
        sumM = sumM + cga::cross(rod.position(i), f);
    }
    EXPECT_LT(cga::norm(sumF - F), 1e-12);
    EXPECT_LT(cga::norm(sumM - tau), 1e-12);
}

TEST(Rod, PlacementTurnsTheRestShapeApplyMotorDoesNot) {
    auto s = smallCantilever(Integrator::VerletIC);
    const cga::Motor P = cga::screwMotion({0.3, -0.2, 0.5}, {1, 2, -1}, 1.2, 0.4);
    Rod placed(s, P);
    for (int i = 0; i < placed.nodeCount(); ++i)
        EXPECT_LT(cga::norm(placed.restPosition(i) - cga::apply(P, s->mesh().nodes[static_cast<size_t>(i)])), 1e-12);
    const double dt = 0.5 * placed.criticalTimeStep();
    for (int k = 0; k < 100; ++k) ASSERT_TRUE(placed.step(dt).ok);
    EXPECT_LT(placed.diagnostics().maxDisplacement, 1e-12);  // at rest where it was placed
    // The same turn applied to a rod at rest is a rigid rotation away from the rest shape: the
    // linear model (without warping) pushes back with spurious forces.
    Rod turned(s);
    turned.applyMotor(P);
    EXPECT_GT(turned.diagnostics().elasticEnergy, 1.0);
}

TEST(Rod, ClampTurningAboutAnArbitraryAxis) {
    auto s = smallCantilever(Integrator::VerletIC);
    Rod rod(s);
    const std::vector<int> root = rootNodes(s->mesh());
    const cga::Vec3 c{0, 0.02, -0.01}, axis{1, 0.3, 0.2};
    // A smooth, slow turn of 0.05 rad over 2 s (the first mode's period is 0.4 s), with a slide.
    const double angle = 0.05, T = 2.0;
    auto motion = [&](double t) {
        const double r = t < T ? 0.5 * (1 - std::cos(M_PI * t / T)) : 1.0;
        return cga::screwMotion(c, axis, angle * r, 0.01 * r);
    };
    rod.drive(root, motion);
    const double dt = 0.5 * rod.criticalTimeStep();
    const int steps = static_cast<int>(T / dt);
    for (int k = 0; k < steps; ++k) ASSERT_TRUE(rod.step(dt).ok) << rod.error();
    const cga::Motor M = motion(steps * dt);
    for (int i : root) EXPECT_LT(cga::norm(rod.position(i) - cga::apply(M, rod.restPosition(i))), 1e-12);
    // The rest of the rod follows the clamp, up to the linear model's error for a small turn
    // (about angle^2 L / 2 = 1.3 mm) and what is left of the vibration.
    double worst = 0;
    for (int i : nodesWhere(s->mesh(), atTip(1)))
        worst = std::max(worst, cga::norm(rod.position(i) - cga::apply(M, rod.restPosition(i))));
    std::printf("  clamp turned 0.05 rad: the tip is %.2f mm from the rigidly turned tip\n", 1e3 * worst);
    EXPECT_LT(worst, 0.004);
}

// A rod dropped on a plane tilted 30 degrees about the horizontal axis (1, 1, 0).
struct SlopeRun {
    double slideAcceleration;  // m/s^2 down the slope, measured
    double crawl;              // m the rod moved from 0.75 s to the end (1.5 s)
    double penetration;        // m, deepest at the end
    double kinetic;            // J at the end
};

SlopeRun slope(double friction) {
    const double thickness = 0.02;
    Beam beam;
    beam.length = 0.2;
    beam.width = beam.height = thickness;
    beam.E = 1e6;
    Material mat = beam.material();
    mat.setRayleighDamping(0.0, 2e-4);  // stiffness-proportional: calms vibrations, not sliding
    auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Linear, 10, 2), mat, Integrator::VerletIC);
    const cga::Rotor tilt = cga::rotor({1, 1, 0}, M_PI / 6);
    const cga::Vec3 n = cga::apply(tilt, cga::Vec3{0, 0, 1});
    // The rod lies parallel to the plane, 5 mm above it.
    Rod rod(s, cga::rigidMotion(tilt, (0.5 * thickness + 0.005) * n));
    rod.setGravity({0, 0, -9.81});
    rod.addPlane(cga::plane(n, 0.0));
    ContactSettings c;
    c.hardness = 2000;
    c.damping = 1.0;
    c.friction = friction;
    rod.setContact(c);
    const cga::Vec3 g{0, 0, -9.81};
    const cga::Vec3 down = (1.0 / cga::norm(g - cga::dot(g, n) * n)) * (g - cga::dot(g, n) * n);
    auto centroid = [&] {
        cga::Vec3 x{0, 0, 0}, v{0, 0, 0};
        for (int i = 0; i < rod.nodeCount(); ++i) {
            x = x + s->masses()[static_cast<size_t>(i)] * rod.position(i);
            v = v + s->masses()[static_cast<size_t>(i)] * rod.velocity(i);
        }
        return std::make_pair((1.0 / s->totalMass()) * x, (1.0 / s->totalMass()) * v);
    };
    const double dt = 0.5 * rod.criticalTimeStep();
    SlopeRun run{};
    double v1 = 0, t1 = 0;
    cga::Vec3 x1{};
    for (int k = 0; k * dt < 1.5; ++k) {
        const StepReport r = rod.step(dt);
        EXPECT_TRUE(r.ok) << r.message;
        if (!r.ok) break;
        const double t = (k + 1) * dt;
        if (v1 == 0 && t >= 0.3) {
            v1 = cga::dot(centroid().second, down);
            t1 = t;
        }
        if (x1.x == 0 && t >= 0.75) x1 = centroid().first;
    }
    run.slideAcceleration = (cga::dot(centroid().second, down) - v1) / (rod.diagnostics().time - t1);
    run.crawl = cga::norm(centroid().first - x1);
    run.penetration = rod.diagnostics().maxPenetration;
    run.kinetic = rod.diagnostics().kineticEnergy;
    std::printf("  friction %.1f: slide acceleration %.3f m/s^2, moved %.3g m from 0.75 s to 1.5 s, "
                "penetration %.3g m (%.2f%% of the thickness)\n",
                friction, run.slideAcceleration, run.crawl, run.penetration, 100 * run.penetration / thickness);
    return run;
}

TEST(Contact, RodOnATiltedPlaneSlidesOrSticks) {
    const double g = 9.81, sin30 = 0.5, cos30 = std::sqrt(3.0) / 2;
    const SlopeRun slides = slope(0.3);
    EXPECT_NEAR(slides.slideAcceleration, g * (sin30 - 0.3 * cos30), 0.1 * g * (sin30 - 0.3 * cos30));
    const SlopeRun sticks = slope(0.9);  // tan 30 = 0.577 < 0.9
    EXPECT_LT(sticks.crawl, 1e-4);
    EXPECT_LT(std::abs(sticks.slideAcceleration), 1e-3);
    EXPECT_LT(sticks.penetration, 0.01 * 0.02);
    EXPECT_LT(sticks.kinetic, 1e-7);
}

TEST(Rod, RejectsBadInputNamingIt) {
    auto s = smallCantilever(Integrator::VerletIC);
    Rod rod(s);
    auto expectReject = [](const std::function<void()>& f, const std::string& what) {
        try {
            f();
            ADD_FAILURE() << "accepted: " << what;
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        }
    };
    expectReject([&] { rod.step(0.0); }, "dt must be finite and > 0");
    expectReject([&] { rod.step(-1e-3); }, "dt must be finite and > 0");
    expectReject([&] { rod.step(std::nan("")); }, "dt must be finite and > 0");
    expectReject([&] { rod.pin({0, rod.nodeCount()}); }, "node");
    expectReject([&] { rod.pin({-1}); }, "node -1 out of range");
    expectReject([&] { rod.setExternalWrench(0, cga::wrench({0, 0, 0}, {INFINITY, 0, 0})); }, "wrench is not finite");
    expectReject([&] { rod.setGravity({0, std::nan(""), 0}); }, "gravity");
    expectReject([&] { rod.addPlane(cga::Plane{0, 0, 2, 0}); }, "normalised");
    expectReject([&] { rod.drive({0}, nullptr); }, "motion is empty");
    ContactSettings c;
    c.hardness = 0;
    expectReject([&] { rod.setContact(c); }, "ContactSettings.hardness");
    // A free rod has no static equilibrium; the refusal leaves it as it was.
    try {
        rod.solveStatic();
        ADD_FAILURE() << "solveStatic accepted a free rod";
    } catch (const std::domain_error& e) {
        EXPECT_NE(std::string(e.what()).find("no node is pinned or driven"), std::string::npos) << e.what();
    }
    c = ContactSettings{};
    c.friction = -0.1;
    expectReject([&] { rod.setContact(c); }, "ContactSettings.friction");
    c = ContactSettings{};
    c.damping = std::nan("");
    expectReject([&] { rod.setContact(c); }, "ContactSettings.damping");
    // A drive that produces a non-finite motor stops the rod with a message, state kept.
    rod.drive({1}, [](double t) { return t > 0 ? cga::Motor{std::nan(""), 0, 0, 0, 0, 0, 0, 0} : cga::Motor{}; });
    const StepReport r = rod.step(1e-5);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("non-finite motor"), std::string::npos) << r.message;
    for (int i = 0; i < rod.nodeCount(); ++i) EXPECT_TRUE(cga::isFinite(rod.position(i)));
}

TEST(Couplings, BadCouplingsAreRejectedNamingThem) {
    Rod rod(smallCantilever(Integrator::VerletIC));
    std::vector<CouplingBody> bodies(1);
    auto message = [&](const NodeCoupling& c) {
        std::vector<NodeCoupling> couplings{c};
        try {
            rod.beginCouplings({bodies, couplings});
        } catch (const std::invalid_argument& e) {
            EXPECT_FALSE(rod.hasCouplings());  // a refused batch is not opened
            return std::string(e.what());
        }
        rod.endCouplings();
        return std::string("(accepted)");
    };
    NodeCoupling good;
    good.node = 0;
    good.normal = {0, 0, 1};
    good.hardness = 1e3;
    EXPECT_EQ(message(good), "(accepted)");
    NodeCoupling c = good;
    c.node = 100000;
    EXPECT_EQ(message(c), "Rod::beginCouplings: coupling 0 (node 100000, body -1): node out of range");
    c = good;
    c.body = 1;
    EXPECT_EQ(message(c), "Rod::beginCouplings: coupling 0 (node 0, body 1): body index out of range");
    c = good;
    c.hardness = 0;
    EXPECT_EQ(message(c), "Rod::beginCouplings: coupling 0 (node 0, body -1): hardness must be finite and > 0, got 0");
    c = good;
    c.normal = {0, 0, 2};
    EXPECT_EQ(message(c),
              "Rod::beginCouplings: coupling 0 (node 0, body -1): normal must be of unit length (a contact's), got |normal| = 2");
}

}  // namespace
}  // namespace cgarods::test
