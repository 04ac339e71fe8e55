// The stress suite, short (label stress): every family of tools/stress/stress_cases.h at ctest
// lengths. Each test runs its family's cases from the one table, asserts the invariant (never a
// NaN or Inf, no undetected instability) and each case's expected outcome, then concrete figures
// of the family.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "stress_cases.h"

namespace cgarods::stress {
namespace {

// Runs the short suite's cases of one family, checks the invariant and the expectations, and
// returns the results by name.
std::map<std::string, CaseResult> runFamily(const std::string& family) {
    std::map<std::string, CaseResult> results;
    for (const StressCase& c : stressSuite(SuiteLength::Short)) {
        if (familyOf(c) != family) continue;
        CaseResult r = runCase(c);
        std::printf("  %-34s %-8s drift %+.2e strain %.3g detected at %d of %d; %s%s%s\n", r.name.c_str(),
                    toString(r.outcome), r.energyDrift, r.maxStrain, r.detectionStep, r.stepsRun, r.notes.c_str(),
                    r.message.empty() ? "" : "; ", r.message.c_str());
        for (const std::string& v : r.violations) ADD_FAILURE() << r.name << ": " << v;
        EXPECT_TRUE(r.expectationMet()) << r.name << ": expected " << toString(r.expect) << ", got "
                                        << toString(r.outcome) << " (" << r.message << ", " << r.notes << ")";
        results.emplace(r.name, std::move(r));
    }
    EXPECT_FALSE(results.empty()) << "no case of family " << family;
    return results;
}

const CaseResult& get(const std::map<std::string, CaseResult>& results, const std::string& name) {
    const auto it = results.find(name);
    if (it == results.end()) throw std::logic_error("no stress case " + name);
    return it->second;
}

TEST(Stress, TimeStepAroundTheCriticalStep) {
    const auto results = runFamily("dt");
    for (const char* integrator : {"ExplicitIC", "VerletIC"})
        for (const char* damping : {"undamped", "damped"}) {
            const std::string base = std::string("dt/") + integrator + "/" + damping + "/";
            // Below the prediction: stable, never reported past it.
            for (const char* f : {"x0.50", "x0.75", "x0.90"}) {
                const CaseResult& r = get(results, base + f);
                EXPECT_EQ(r.outcome, Outcome::Stable) << r.name << ": " << r.message;
                EXPECT_FALSE(r.exceededCriticalStep) << r.name;
            }
            // Past it: reported at the first step and stopped within 100 steps.
            for (const char* f : {"x1.10", "x1.25", "x1.50"}) {
                const CaseResult& r = get(results, base + f);
                EXPECT_TRUE(r.exceededCriticalStep) << r.name;
                EXPECT_EQ(r.outcome, Outcome::Detected) << r.name;
                EXPECT_GE(r.detectionStep, 1) << r.name;
                EXPECT_LE(r.detectionStep, 100) << r.name;
                EXPECT_NE(r.message.find("unstable"), std::string::npos) << r.name << ": " << r.message;
            }
        }
    // Undamped Verlet conserves a shadow energy; the measured one oscillates about it, most in
    // the highest modes that the jolt fills, by up to (h w)^2/4 / (1 - (h w)^2/4) of theirs
    // (4.3x at 0.9 dt_crit). Bounded: within 2% at 0.5 dt_crit and 5% at 0.9 here (the smoothly
    // loaded cantilevers of the nu and long families stay within 1%).
    EXPECT_LT(get(results, "dt/VerletIC/undamped/x0.50").maxAbsDrift, 0.02);
    EXPECT_LT(get(results, "dt/VerletIC/undamped/x0.90").maxAbsDrift, 0.05);
    // The implicit integrator far past the explicit limit: stable and dissipative.
    for (const char* f : {"x1.50", "x10.00", "x100.00"}) {
        const CaseResult& r = get(results, std::string("dt/Implicit/undamped/") + f);
        EXPECT_EQ(r.outcome, Outcome::Stable) << r.name;
        EXPECT_LE(r.energyDrift, 1e-9) << r.name;
    }
}

TEST(Stress, MeasuredCriticalFactorMatchesThePrediction) {
    // Bisection on the dt family's cantilever: the real limit of both explicit schemes, undamped
    // and damped, is the predicted one within 1% (power iteration's claim for omega_max).
    for (Integrator integrator : {Integrator::ExplicitIC, Integrator::VerletIC})
        for (double zeta : {0.0, 0.05}) {
            const CriticalFactor c = measureCriticalFactor(integrator, zeta, 400, 2e-3, 0.5, 1.5);
            std::printf("  %s, zeta %.2f: measured critical dt / predicted = %.4f (detected from %.4f)\n",
                        toString(integrator), zeta, c.measured, c.unstable);
            EXPECT_GT(c.measured, 0.99) << toString(integrator) << " zeta " << zeta;
            EXPECT_LT(c.unstable, 1.01) << toString(integrator) << " zeta " << zeta;
        }
}

TEST(Stress, YoungsModulusInABulletWorld) {
    const auto results = runFamily("E");
    // The rod takes more of its own steps per substep the stiffer it is (steps ~ sqrt(E)).
    int previous = 0;
    for (const char* E : {"1e+04", "1e+06", "1e+08", "1e+10", "2e+11"}) {
        const CaseResult& r = get(results, std::string("E/VerletIC/") + E);
        EXPECT_GE(r.maxRodStepsPerSubstep, previous) << r.name;
        previous = r.maxRodStepsPerSubstep;
    }
    EXPECT_GT(previous, 1000) << "steel needs more than the default cap of rod steps per substep";
    // With the default cap steel would need more than its budget: it takes one implicit step a
    // substep instead (a coarser solve, not a stopped rod), and holds the box as the implicit
    // rod does.
    const CaseResult& capped = get(results, "E/VerletIC/2e+11/cap1000");
    EXPECT_EQ(capped.maxRodStepsPerSubstep, 1);
    EXPECT_TRUE(capped.exceededCriticalStep);  // its stable steps would exceed the budget
    EXPECT_EQ(capped.outcome, Outcome::Stable);
    const double implicitDrift = get(results, "E/Implicit/2e+11").maxAbsDrift;
    EXPECT_NEAR(capped.maxAbsDrift, implicitDrift, 1e-4 * implicitDrift);  // 1.2e-7 apart, measured
}

TEST(Stress, PoissonRatioUpTo049) {
    const auto results = runFamily("nu");
    // Near-incompressibility stiffens the volumetric modes: the critical step shrinks with nu.
    EXPECT_LT(get(results, "nu/VerletIC/0.49").criticalStep, 0.5 * get(results, "nu/VerletIC/0.00").criticalStep);
    for (const char* nu : {"0.00", "0.25", "0.40", "0.45", "0.49"})
        EXPECT_LT(get(results, std::string("nu/VerletIC/") + nu).maxAbsDrift, 0.01) << nu;
}

TEST(Stress, ImpactsFrom1To50MetresASecond) {
    const auto results = runFamily("impact");
    // With the substep rod_world.h asks for, slow balls are held by the rod (stopped or thrown
    // back), and so they are even at 1/60 s thanks to the contact look-ahead.
    for (const char* v : {"1m_s", "5m_s", "10m_s"}) {
        EXPECT_EQ(get(results, std::string("impact/fine/") + v).ballState, 1) << v;
        EXPECT_EQ(get(results, std::string("impact/coarse/") + v).ballState, 1) << v;
    }
    // Every ball was either held or went through; the table shows which.
    for (const auto& [name, r] : results) EXPECT_NE(r.ballState, 0) << name;
}

TEST(Stress, SpinUpTo200RadiansASecond) {
    const auto results = runFamily("spin");
    // Corotational warping: a rigid spin stays rigid up to the centrifugal stretch
    // rho omega^2 L^2 / 8E (4.5% at 200 rad/s: allow 3x), and energy is conserved.
    for (const char* omega : {"10", "50", "100", "200"}) {
        const CaseResult& r = get(results, std::string("spin/PerElement/") + omega);
        EXPECT_LT(r.maxStrain, 0.15) << r.name;
        EXPECT_LT(r.maxAbsDrift, 0.01) << r.name;
    }
    // The linear model turns a spin into spurious strain that the warped one does not show.
    EXPECT_GT(get(results, "spin/None/200").maxStrain, 2.0 * get(results, "spin/PerElement/200").maxStrain);
    // ... and that is no numerical instability: rotation is a zero-energy mode of the linear
    // model, energy is conserved to round-off while the nodes drift apart.
    for (const char* omega : {"10", "50", "100", "200"})
        EXPECT_LT(get(results, std::string("spin/None/") + omega).maxAbsDrift, 1e-6) << omega;
    // Per-vertex warping's ghost forces feed a fast spin: caught, never NaN (the invariant).
    EXPECT_EQ(get(results, "spin/PerVertex/200").outcome, Outcome::Detected);
    // At rest, nothing moves.
    for (const char* w : {"None", "PerVertex", "PerElement"})
        EXPECT_LT(get(results, std::string("spin/") + w + "/0").maxStrain, 1e-12) << w;
}

TEST(Stress, GameRateImplicitRodsAtBulletsDefaultSubstep) {
    const auto results = runFamily("game");
    // Implicit corotational rods at 1/60 s: one rod step a substep at any stiffness, the box held
    // where it rests on the skin (the soft rod bends under it: 2.1 mm; the others 0.20-0.22 mm),
    // the steel bar lying on the static box under boxes of 0.01 to 10 kg and one thrown down at
    // 1 m/s too (these were stopped, 58-60 of 60 steps unconverged, while static friction held
    // with the contacts' k and c: ImplicitSettings::frictionStretch), and the box thrown at 3 m/s,
    // whose first contact step fails and is taken again in two pieces (ImplicitSettings::
    // maxHalvings; it was stopped).
    for (const char* name : {"game/E/1e+04", "game/E/1e+06", "game/E/1e+08", "game/E/1e+10", "game/E/2e+11", "game/box/0.01kg",
                             "game/box/1kg", "game/box/10kg", "game/drop/1m_s", "game/drop/3m_s"}) {
        const CaseResult& r = get(results, name);
        EXPECT_EQ(r.maxRodStepsPerSubstep, 1) << name;
        EXPECT_GT(r.boxSink, 0.0) << name;
        EXPECT_LT(r.boxSink, std::string(name) == "game/E/1e+04" ? 3e-3 : 1e-3) << name;
        // Newton converges in most steps (0-2 of 15 unconverged, measured).
        EXPECT_LE(5 * r.unconvergedSteps, r.stepsRun) << name;
    }
    EXPECT_GE(get(results, "game/drop/3m_s").maxStepPieces, 2);
    EXPECT_EQ(get(results, "game/drop/1m_s").maxStepPieces, 1);
    // Balls at 1 and 10 m/s are held by the implicit rod at 1/60 s, as by the Verlet one (the
    // 10 m/s one's first contact step in pieces: it stopped the rod before).
    for (const char* v : {"1m_s", "10m_s"}) EXPECT_EQ(get(results, std::string("game/impact/") + v).ballState, 1) << v;
    EXPECT_GE(get(results, "game/impact/10m_s").maxStepPieces, 2);
    // Not yet held, measured (the table's rows): the 20 m/s ball stops the rod even in 8 pieces,
    // and the 5 m/s ball, knocked sideways by its unconverged first contact step, falls past it
    // after the short run's 0.08 s (the Verlet rod at 1/60 s holds it). A refused step leaves the
    // bodies as it found them (ImplicitCoupling.AnImpactTheStepCannotFollowIsTakenAgainInPieces).
}

TEST(Stress, TenThousandVerletStepsAt09OfTheCriticalStep) {
    const auto results = runFamily("long");
    const CaseResult& r = get(results, "long/1e4");
    EXPECT_EQ(r.stepsRun, 10000);
    EXPECT_LT(r.maxAbsDrift, 0.01);
}

TEST(Stress, InvertedElementsRecoverOrAreDetected) {
    const auto results = runFamily("inverted");
    for (const auto& [name, r] : results) EXPECT_GT(r.invertedAtStart, 0) << name << ": the set-up inverts no element";
    // The explicit rods recover with every warping, and so do the implicit linear and
    // corotational ones.
    for (const char* name : {"inverted/None/VerletIC", "inverted/PerVertex/VerletIC", "inverted/PerElement/VerletIC",
                             "inverted/None/Implicit", "inverted/PerElement/Implicit"}) {
        const CaseResult& r = get(results, name);
        EXPECT_EQ(r.outcome, Outcome::Stable) << name << ": " << r.message;
        EXPECT_EQ(r.invertedAtEnd, 0) << name;
    }
}

}  // namespace
}  // namespace cgarods::stress
