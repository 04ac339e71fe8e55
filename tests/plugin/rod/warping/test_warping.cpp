// Stiffness warping: rigid motions are free, large bending keeps the volume, the large-deflection
// cantilever follows the elastica, a spinning rod keeps its shape and its angular momentum.
#include <Eigen/Dense>
#include <cstdio>

#include "../rod_test_util.h"
#include "cgarods_reference/elastica.h"

namespace cgarods::test {
namespace {

const char* name(Warping w) {
    return w == Warping::None ? "None" : w == Warping::PerVertex ? "PerVertex" : "PerElement";
}

// Largest nodal force of a 1% stretch along the rod: the scale of "no force".
double stretchForce(const RodSettings& s) {
    Eigen::VectorXd u(3 * s.mesh().nodeCount()), f(u.size());
    for (int i = 0; i < s.mesh().nodeCount(); ++i) u.segment<3>(3 * i) << 0.01 * s.mesh().nodes[static_cast<size_t>(i)].x, 0, 0;
    f = s.stiffness() * u;
    double m = 0;
    for (int i = 0; i < s.mesh().nodeCount(); ++i) m = std::max(m, f.segment<3>(3 * i).norm());
    return m;
}

double maxForce(const Rod& rod) {
    double m = 0;
    for (const cga::Vec3& f : rod.forces()) m = std::max(m, cga::norm(f));
    return m;
}

TEST(Warping, RigidRotationIsForceFree) {
    Beam beam;
    for (ElementOrder order : {ElementOrder::Linear, ElementOrder::Quadratic}) {
        for (Warping w : {Warping::None, Warping::PerVertex, Warping::PerElement}) {
            auto s = std::make_shared<RodSettings>(beam.mesh(order, 6, 2), beam.material(), Integrator::VerletIC, w);
            const double scale = stretchForce(*s);
            double worst = 0;
            for (double degrees : {0.0, 30.0, 90.0, 135.0, 180.0}) {
                Rod rod(s);
                rod.applyMotor(cga::screwMotion({0.3, -0.7, 0.2}, {1, -2, 0.7}, degrees * M_PI / 180, 0.25));
                const double f = maxForce(rod) / scale;
                worst = std::max(worst, f);
                if (w == Warping::None) {
                    if (degrees >= 30) {
                        EXPECT_GT(f, 0.1) << "the linear model must show its spurious force at " << degrees;
                    }
                } else {
                    EXPECT_LE(f, 1e-9) << name(w) << " at " << degrees << " degrees";
                }
            }
            std::printf("  %-9s %-10s rigid turns 0-180 degrees: largest force %.2e x a 1%% stretch's\n",
                        order == ElementOrder::Linear ? "linear" : "quadratic", name(w), worst);
        }
    }
}

TEST(Warping, PerElementForcesSumToZeroPerVertexGhostForceIsMeasured) {
    Beam beam;
    for (Warping w : {Warping::PerElement, Warping::PerVertex}) {
        auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Linear, 6, 2), beam.material(), Integrator::VerletIC, w);
        Rod rod(s);
        // A rough deformation: every node jolted, then the whole rod turned far.
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const double a = std::sin(7.3 * i), b = std::cos(3.1 * i), c = std::sin(1.7 * i + 0.5);
            rod.applyMotor(cga::toMotor(cga::translator({0.01 * a, 0.01 * b, 0.01 * c})), {i});
        }
        rod.applyMotor(cga::rigidMotion(cga::rotor({1, 1, 0}, 2.0), {0.5, 0, 0}));
        cga::Vec3 sum{0, 0, 0};
        for (const cga::Vec3& f : rod.forces()) sum = sum + f;
        const double ghost = cga::norm(sum) / maxForce(rod);
        std::printf("  %-10s net force of the elastic forces: %.2e of the largest nodal force\n", name(w), ghost);
        if (w == Warping::PerElement) {
            EXPECT_LT(ghost, 1e-12);
        } else {
            EXPECT_GT(ghost, 1e-6);  // it exists: per-vertex rotations turn rows, not elements
            EXPECT_LT(ghost, 1.0);
        }
    }
}

TEST(Warping, ElementRotationsAreThePolarRotationOfF) {
    Beam beam;
    auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 3, 1), beam.material(), Integrator::VerletIC,
                                           Warping::PerElement);
    Rod rod(s);
    for (int i = 0; i < rod.nodeCount(); ++i)
        rod.applyMotor(cga::toMotor(cga::translator({0.02 * std::sin(5.1 * i), 0.02 * std::cos(2.3 * i), 0.0})), {i});
    rod.applyMotor(cga::rigidMotion(cga::rotor({0.2, 1, -0.4}, 2.5), {0, 0, 0}));
    const int k = s->mesh().nodesPerElement();
    for (int e = 0; e < s->mesh().elementCount(); ++e) {
        Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
        for (int a = 0; a < k; ++a) {
            const cga::Vec3& x = rod.position(s->mesh().elements[static_cast<size_t>(e)][static_cast<size_t>(a)]);
            const double* g = s->elementGradients().data() + static_cast<size_t>(e * 3 * k + 3 * a);
            F += Eigen::Vector3d(x.x, x.y, x.z) * Eigen::RowVector3d(g[0], g[1], g[2]);
        }
        Eigen::JacobiSVD<Eigen::Matrix3d> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
        const Eigen::Matrix3d polar = svd.matrixU() * svd.matrixV().transpose();
        const auto m = cga::toMatrix(rod.rotations()[static_cast<size_t>(e)]);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) ASSERT_NEAR(m[static_cast<size_t>(3 * r + c)], polar(r, c), 1e-9) << "element " << e;
    }
}

TEST(Warping, InvertedElementsGiveFiniteForces) {
    Beam beam;
    for (Warping w : {Warping::PerVertex, Warping::PerElement}) {
        auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Linear, 3, 1), beam.material(), Integrator::VerletIC, w);
        Rod rod(s);
        // Push a corner node through the rod, past the opposite side: its elements turn inside out.
        rod.applyMotor(cga::toMotor(cga::translator({0.05, 0.15, 0.12})), {0});
        for (const cga::Vec3& f : rod.forces()) ASSERT_TRUE(cga::isFinite(f));
        EXPECT_GT(maxForce(rod), 0.0);
        // Corotational elements spring back. Per-vertex warping is not conservative, and so far
        // from rest its ghost forces put energy in: the energy check may stop it, with a message
        // and the last finite state.
        for (int k = 0; k < 20; ++k) {
            const StepReport r = rod.step(0.5 * rod.criticalTimeStep());
            if (w == Warping::PerElement) {
                ASSERT_TRUE(r.ok) << name(w) << ": " << r.message;
            } else if (!r.ok) {
                EXPECT_NE(r.message.find("unstable"), std::string::npos) << r.message;
                break;
            }
        }
        for (int i = 0; i < rod.nodeCount(); ++i) ASSERT_TRUE(cga::isFinite(rod.position(i)));
    }
}

// Bends the cantilever into a quarter circle (tip face moved and turned as on the arc of radius
// 2L/pi), solves for equilibrium and returns the deformed volume over the rest volume.
double bentVolumeRatio(Warping w) {
    Beam beam;
    auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 20, 2), beam.material(), Integrator::VerletIC, w);
    Rod rod(s);
    const TetMesh& mesh = s->mesh();
    const double rho = 2 * beam.length / M_PI;
    const cga::Motor tip = cga::toMotor(cga::translator({rho, 0, rho})) * cga::toMotor(cga::rotor({0, -1, 0}, M_PI / 2)) *
                           cga::toMotor(cga::translator({-beam.length, 0, 0}));
    const std::vector<int> tipNodes = nodesWhere(mesh, atTip(beam.length));
    rod.applyMotor(tip, tipNodes);
    std::vector<int> fixed = nodesWhere(mesh, atRoot());
    fixed.insert(fixed.end(), tipNodes.begin(), tipNodes.end());
    rod.pin(fixed);
    // Newton with the exact corotational tangent: 17 iterations (the older iteration with K_R
    // alone, which converged linearly under this much rotation, took about 400).
    const StaticReport r = rod.solveStatic(800, 1e-8);
    EXPECT_TRUE(r.converged) << name(w) << ": residual " << r.residual << " after " << r.iterations;
    TetMesh deformed = mesh;
    for (int i = 0; i < mesh.nodeCount(); ++i) deformed.nodes[static_cast<size_t>(i)] = rod.position(i);
    double v = 0, v0 = 0;
    for (int e = 0; e < mesh.elementCount(); ++e) {
        v += elementVolume(deformed, e);
        v0 += elementVolume(mesh, e);
    }
    std::printf("  %-10s bent 90 degrees: volume %+.3f%% of rest (%d iterations)\n", name(w), 100 * (v / v0 - 1), r.iterations);
    return v / v0;
}

TEST(Warping, LargeBendingKeepsTheVolume) {
    EXPECT_NEAR(bentVolumeRatio(Warping::PerElement), 1.0, 0.01);
    const double gain = bentVolumeRatio(Warping::None) - 1.0;  // the paper's artefact
    EXPECT_GT(gain, 0.02);
}

TEST(Warping, LargeDeflectionCantileverFollowsTheElastica) {
    // The elastica (cgarods_reference/elastica.h; held against Mattiasson's table in
    // tests/tools/reference) at k = P L^2 / (E I) = 1, 2, 5, 10.
    const double ks[4] = {1, 2, 5, 10};
    Beam beam;
    beam.width = beam.height = 0.05;  // slenderness 20
    std::printf("  cantilever 1 x 0.05 x 0.05 m, dead tip load, PerElement warping, tip displacement / L\n");
    std::printf("  | k | elastica (h, v) | quadratic 40x2x2 (h, v) | error | linear 40x2x2 (h, v) | error |\n");
    std::printf("  |---|---|---|---|---|---|\n");
    for (int c = 0; c < 4; ++c) {
        const auto [eh, ev] = reference::elasticaTip(ks[c]);
        double got[2][2];
        int order = 0;
        for (ElementOrder o : {ElementOrder::Quadratic, ElementOrder::Linear}) {
            auto s = std::make_shared<RodSettings>(beam.mesh(o, 40, 2), beam.material(), Integrator::VerletIC,
                                                   Warping::PerElement);
            Rod rod(s);
            rod.pin(nodesWhere(s->mesh(), atRoot()));
            const std::vector<int> tip = nodesWhere(s->mesh(), atTip(beam.length));
            const double P = ks[c] * beam.E * beam.inertia() / (beam.length * beam.length);
            // A force through the tip face's centroid: its torque about the origin is c x F.
            const cga::Vec3 F{0, 0, -P}, centroid{beam.length, 0, 0};
            rod.setExternalWrench(tip, cga::wrench(cga::cross(centroid, F), F));
            const StaticReport r = rod.solveStatic(600, 1e-6);
            EXPECT_TRUE(r.converged) << "k = " << ks[c] << ": residual " << r.residual;
            const cga::Vec3 mean = reference::meanPosition(rod.positions(), tip);
            got[order][0] = (beam.length - mean.x) / beam.length;
            got[order][1] = -mean.z / beam.length;
            ++order;
        }
        std::printf("  | %g | %.4f, %.4f | %.4f, %.4f | %+.1f%%, %+.1f%% | %.4f, %.4f | %+.1f%%, %+.1f%% |\n", ks[c], eh, ev,
                    got[0][0], got[0][1], 100 * (got[0][0] / eh - 1), 100 * (got[0][1] / ev - 1), got[1][0], got[1][1],
                    100 * (got[1][0] / eh - 1), 100 * (got[1][1] / ev - 1));
        EXPECT_NEAR(got[0][0] / eh, 1.0, 0.03) << "k = " << ks[c];
        EXPECT_NEAR(got[0][1] / ev, 1.0, 0.03) << "k = " << ks[c];
    }
}

TEST(Warping, SpinningRodKeepsItsShapeAndAngularMomentum) {
    Beam beam;
    beam.length = 0.2;
    beam.width = beam.height = 0.02;
    beam.E = 5e7;
    for (Warping w : {Warping::PerElement, Warping::PerVertex}) {
        auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Linear, 6, 1), beam.material(), Integrator::VerletIC, w);
        Rod rod(s);
        const cga::Vec3 axis = (50.0 / std::sqrt(14.0)) * cga::Vec3{1, 2, 3};  // 50 rad/s
        const cga::Vec3 c{0.1, 0, 0};
        for (int i = 0; i < rod.nodeCount(); ++i) rod.setVelocity(i, cga::cross(axis, rod.position(i) - c));
        auto angularMomentum = [&] {
            cga::Vec3 L{0, 0, 0};
            for (int i = 0; i < rod.nodeCount(); ++i)
                L = L + s->masses()[static_cast<size_t>(i)] * cga::cross(rod.position(i), rod.velocity(i));
            return L;
        };
        auto maxGreenStrain = [&] {
            double m = 0;
            const int k = s->mesh().nodesPerElement();
            for (int e = 0; e < s->mesh().elementCount(); ++e) {
                Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
                for (int a = 0; a < k; ++a) {
                    const cga::Vec3& x = rod.position(s->mesh().elements[static_cast<size_t>(e)][static_cast<size_t>(a)]);
                    const double* g = s->elementGradients().empty()
                                          ? nullptr
                                          : s->elementGradients().data() + static_cast<size_t>(e * 3 * k + 3 * a);
                    if (!g) return -1.0;
                    F += Eigen::Vector3d(x.x, x.y, x.z) * Eigen::RowVector3d(g[0], g[1], g[2]);
                }
                m = std::max(m, (0.5 * (F.transpose() * F - Eigen::Matrix3d::Identity())).cwiseAbs().maxCoeff());
            }
            return m;
        };
        const cga::Vec3 L0 = angularMomentum();
        const double dt = 0.9 * rod.criticalTimeStep();
        double worstStrain = 0;
        const int steps = static_cast<int>(2.0 / dt);
        for (int k = 0; k < steps; ++k) {
            ASSERT_TRUE(rod.step(dt).ok) << rod.error();
            if (w == Warping::PerElement && k % 200 == 0) worstStrain = std::max(worstStrain, maxGreenStrain());
        }
        const double drift = cga::norm(angularMomentum() - L0) / cga::norm(L0);
        std::printf("  %-10s spinning at 50 rad/s for 2 s: angular momentum drift %.2e, largest strain %s\n", name(w), drift,
                    w == Warping::PerElement ? std::to_string(worstStrain).c_str() : "(not measured)");
        EXPECT_LT(drift, 0.01);
        if (w == Warping::PerElement) {
            EXPECT_LT(worstStrain, 1e-3);
        }
        EXPECT_LT(rod.diagnostics().elasticEnergy, 0.01 * rod.diagnostics().kineticEnergy);
    }
}

// Quadratic corotational elements turn by the polar rotation of their centroid's deformation
// gradient; their forces include that rotation's derivative, so they are the exact gradient of
// the element energy: a free, undamped, spinning and vibrating rod keeps its energy (Verlet's
// bounded error) and its angular momentum (to round-off: the energy is rotation-invariant).
TEST(Warping, QuadraticCorotationalForcesConserveEnergyAndAngularMomentum) {
    Beam beam;
    beam.length = 0.2;
    beam.width = beam.height = 0.02;
    beam.E = 5e7;
    auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 6, 1), beam.material(), Integrator::VerletIC,
                                           Warping::PerElement);
    Rod rod(s);
    const cga::Vec3 axis = (50.0 / std::sqrt(14.0)) * cga::Vec3{1, 2, 3};  // 50 rad/s
    const cga::Vec3 c{0.1, 0, 0};
    for (int i = 0; i < rod.nodeCount(); ++i) {
        const cga::Vec3 x = rod.position(i) - c;
        // The spin, and a bending swing (5 m/s at the ends) that vibrates as the rod turns.
        rod.setVelocity(i, cga::cross(axis, x) + cga::Vec3{0, 0, 5.0 * (x.x * x.x / 0.01 - 1.0 / 3.0)});
    }
    auto angularMomentum = [&] {
        cga::Vec3 L{0, 0, 0};
        for (int i = 0; i < rod.nodeCount(); ++i)
            L = L + s->masses()[static_cast<size_t>(i)] * cga::cross(rod.position(i), rod.velocity(i));
        return L;
    };
    rod.step(1e-9);  // the diagnostics of the start
    const double E0 = rod.diagnostics().totalEnergy();
    const cga::Vec3 L0 = angularMomentum();
    const double dt = 0.9 * rod.criticalTimeStep();
    double worst = 0, peakElastic = 0;
    for (int k = 0; k < static_cast<int>(1.0 / dt); ++k) {
        ASSERT_TRUE(rod.step(dt).ok) << rod.error();
        worst = std::max(worst, std::abs(rod.diagnostics().totalEnergy() - E0));
        peakElastic = std::max(peakElastic, rod.diagnostics().elasticEnergy);
    }
    const double drift = cga::norm(angularMomentum() - L0) / cga::norm(L0);
    std::printf("  quadratic, per element, spinning at 50 rad/s and swinging for 1 s: energy drift %.2e of %.3g J "
                "(elastic up to %.3g J), angular momentum drift %.2e\n",
                worst / E0, E0, peakElastic, drift);
    EXPECT_GT(peakElastic, 1e-3 * E0);  // it does deform
    EXPECT_LT(worst, 1e-3 * E0);
    EXPECT_LT(drift, 1e-9);
}

TEST(Warping, EveryIntegratorAndSolverRunsWarped) {
    Beam beam;
    for (ElementOrder order : {ElementOrder::Linear, ElementOrder::Quadratic}) {
        for (Warping w : {Warping::PerVertex, Warping::PerElement}) {
            double tip[4];
            int n = 0;
            for (Integrator integrator : {Integrator::ExplicitIC, Integrator::VerletIC, Integrator::Implicit, Integrator::Implicit}) {
                Material m = beam.material();
                m.setRayleighDamping(5.0, 0.0);
                auto s = std::make_shared<RodSettings>(beam.mesh(order, 6, 1), m, integrator, w);
                Rod rod(s);
                rod.setWarpedSolver(n == 3 ? WarpedSolver::Refactorize : WarpedSolver::ConjugateGradient);
                rod.pin(nodesWhere(s->mesh(), atRoot()));
                rod.setGravity({0, 0, -9.81});
                const double dt = integrator == Integrator::Implicit ? 5e-3 : 0.5 * rod.criticalTimeStep();
                for (double t = 0; t < 2.0; t += dt) ASSERT_TRUE(rod.step(dt).ok) << rod.error();
                tip[n++] = reference::meanPosition(rod.positions(), nodesWhere(s->mesh(), atTip(1))).z;
            }
            // Damped, all settle near the same sag (the implicit ones have more damping).
            for (int k = 1; k < 4; ++k) EXPECT_NEAR(tip[k], tip[0], 0.1 * std::abs(tip[0])) << name(w);
            EXPECT_NEAR(tip[2], tip[3], 1e-6 * std::abs(tip[2])) << "CG and refactorisation disagree";
            EXPECT_LT(tip[0], -0.01);
        }
    }
}

// A step far longer than the rod's fastest period leaves Jacobi-preconditioned CG short of its
// tolerance within its iterations; that step is then factorised, so the warped implicit rod goes
// on (it used to stop with "the implicit system's CG did not converge") and agrees with the
// refactorising solver.
TEST(Warping, WarpedImplicitStepFarPastTheExplicitLimitIsSolved) {
    Beam beam;
    beam.width = beam.height = 0.05;
    beam.E = 1e7;
    Material m = beam.material();
    m.setRayleighDamping(10.0, 0.0);
    double tip[2];
    for (int k = 0; k < 2; ++k) {
        auto s = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 5, 1), m, Integrator::Implicit, Warping::PerElement);
        Rod rod(s);
        rod.setWarpedSolver(k == 1 ? WarpedSolver::Refactorize : WarpedSolver::ConjugateGradient);
        rod.pin(nodesWhere(s->mesh(), atRoot()));
        rod.setGravity({0, 0, -9.81});
        const double dt = 16e-3;
        ASSERT_GT(dt, 50 * rod.criticalTimeStep());
        for (int n = 0; n < 60; ++n) ASSERT_TRUE(rod.step(dt).ok) << rod.error();
        tip[k] = rod.position(rod.nodeCount() - 1).z;
    }
    EXPECT_NEAR(tip[0], tip[1], 1e-6 * std::abs(tip[1]));
    EXPECT_LT(tip[0], -0.05);
}

}  // namespace
}  // namespace cgarods::test
