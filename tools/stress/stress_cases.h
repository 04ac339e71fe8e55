// The stress suite: the numerical stability of rods at and past their limits.
//
// One table of cases (stressSuite) and one runner (runCase). A case is a family's parameter set;
// each family builds its scene, steps it and hands every state to a Monitor, which measures the
// figures below and checks the invariant. The same cases run in full in the cgarods_stress tool
// and shortened (small meshes, few steps) in the ctest suite (tests/stress, label stress).
//
// Families (the numbers are the issue's):
//   dt        explicit step 0.5 .. 1.5 x Rod::criticalTimeStep(), ExplicitIC and VerletIC,
//             undamped and lightly damped, on a clamped cantilever jolted at its tip (every mode
//             excited); the implicit integrator far past the explicit limit.
//   E         Young's modulus 1e4 .. 2e11 Pa: a rod on a box under gravity in a RodDynamicsWorld
//             with a small box dropped on it; the world's 1/240 s substep makes the rod take its
//             own stable steps (RodSystem::lastRodSteps), up to a cap (RodSystem::setMaxRodSteps).
//   nu        Poisson's ratio 0 .. 0.49: the cantilever released under gravity (VerletIC at 0.9 of
//             its critical step, which shrinks as nu -> 0.5; the implicit integrator at a fixed step).
//   impact    a rigid ball thrown at 1 .. 50 m/s at a rod held at both ends, the substep chosen as
//             rod_world.h says (below thickness / speed) or coarse (1/60 s).
//   spin      a free rod given a rigid spin of 0 .. 200 rad/s, Warping None, PerVertex, PerElement.
//   long      10^6 VerletIC steps (10^4 short) at 0.9 of the critical step: a small cantilever
//             under gravity.
//   inverted  a tip node pushed through the opposite face of its elements, every warping, VerletIC
//             and the implicit integrator.
//   game      the E and impact families' scenes as a game steps them: implicit, corotational rods
//             at Bullet's default 1/60 s substep; E 1e4 .. 2e11 Pa under the box, the steel bar
//             under boxes of 0.01 .. 10 kg and under the box thrown down at 1 .. 3 m/s, the ball
//             thrown at 1 .. 20 m/s.
//
// Figures of a case (CaseResult):
//   outcome        stable, or detected: the rod stopped itself (StepReport::ok false, Rod::failed(),
//                  RodSystem::errors()); `message` is the rod's.
//   energy drift   (E_total - E_budget) / E_scale at the end, from RodDiagnostics, with E_scale =
//                  max(|E_budget|, the peak of kinetic + elastic energy over the run, 1e-6 J/kg
//                  times the rod's mass, Rod::checkState's floor): the energy the integrator made
//                  (> 0) or lost to damping, contact and error (< 0), as a fraction of the energy
//                  in play. `maxAbsDrift`: the largest |E_total - E_budget| observed over E_scale.
//                  For a detected case the end figure is that of the state the rod refused
//                  (its diagnostics describe it).
//   max strain     the largest engineering strain |l / l0 - 1| of any element edge (corner edges
//                  of linear elements, corner-to-midside half edges of quadratic ones) over the run:
//                  rotation-invariant, so a rigid spin shows zero and a bloating linear model does not.
//   growth         the largest distance of a node from the rest centre over the run, in rod sizes
//                  (the rest bounding box's diagonal).
//   detection step the step (standalone rods) or world substep (Bullet cases) at which the rod
//                  stopped, or -1.
//
// The invariant, checked for every case (CaseResult::violations, empty when it holds):
//   - never a NaN or Inf: every node's position, velocity, screw, twist and force, every warping
//     rotation and every diagnostics figure at the end, positions and diagnostics after every
//     observed step; in Bullet cases every rigid body's position, orientation and velocities;
//   - no undetected instability: a case that ends stable must not have grown past 100 rod sizes
//     nor strained any edge past 1000% (nor, in Bullet cases, thrown a body faster than twice
//     the fastest it could get from its launch and gravity). One exception, stated: the linear
//     model's rigid spin (Warping::None), whose rotation is a zero-energy mode of K, so that the
//     nodes drift apart along their tangents without bound as the exact solution of the linear
//     model; its growth counts as an instability only if the energy also left the budget by
//     more than 0.1%.
// A case also states its expected outcome (Expect); a case that misses it fails too.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include "cgarods/rod/rod.h"

namespace cgarods::stress {

/// How long the suite runs: Full in the tool (minutes), Short in ctest (seconds).
enum class SuiteLength { Short, Full };

/// explicit step as a factor of the predicted critical step (family dt).
struct TimeStepCase {
    Integrator integrator = Integrator::VerletIC;
    double factor = 1.0;        ///< dt / Rod::criticalTimeStep()
    double dampingRatio = 0.0;  ///< Rayleigh beta chosen for this modal damping ratio at omega_max
    int steps = 2000;
};

/// Young's modulus in a Bullet world (family E).
struct StiffnessCase {
    double youngsModulus = 1e6;  ///< Pa
    Integrator integrator = Integrator::VerletIC;
    int maxRodSteps = 1000;      ///< RodSystem::setMaxRodSteps
    double seconds = 0.25;       ///< simulated, in substeps of `substep`
    Warping warping = Warping::None;
    double substep = 1.0 / 240;  ///< s: the world's fixed substep
    double boxMass = 0.1;        ///< kg: the box dropped on the rod
    double dropSpeed = 0;        ///< m/s: the box's downward speed 2 mm above the rod
};

/// Poisson's ratio (family nu).
struct PoissonCase {
    double poissonRatio = 0.3;
    Integrator integrator = Integrator::VerletIC;
    double factor = 0.9;  ///< dt / criticalTimeStep() of this rod (implicit: of the nu = 0 rod)
    int steps = 2000;
};

/// A ball thrown at a rod held at both ends (family impact).
struct ImpactCase {
    double speed = 1.0;            ///< m/s
    bool substepByThickness = true;  ///< substep min(1/240, thickness / (2 speed)), else 1/60 s
    double seconds = 0.3;
    Integrator integrator = Integrator::VerletIC;
    Warping warping = Warping::None;
};

/// A free rod given a rigid spin (family spin).
struct SpinCase {
    double omega = 0.0;  ///< rad/s, about the rod's short axis z through its centre
    Warping warping = Warping::None;
    double seconds = 1.0;
};

/// A long VerletIC run (family long).
struct LongRunCase {
    int steps = 1000000;
    double factor = 0.9;  ///< dt / criticalTimeStep()
};

/// Elements inverted at the start (family inverted).
struct InvertedCase {
    Warping warping = Warping::None;
    Integrator integrator = Integrator::VerletIC;
    int steps = 4000;
};

using CaseParameters =
    std::variant<TimeStepCase, StiffnessCase, PoissonCase, ImpactCase, SpinCase, LongRunCase, InvertedCase>;

/// Outcome of a case.
enum class Outcome { Stable, Detected };
/// What a case must end as. RecoverOrDetect: detected, or stable with no element left inverted.
enum class Expect { Stable, Detected, Either, RecoverOrDetect };

const char* toString(Outcome outcome);
const char* toString(Expect expect);
const char* toString(Integrator integrator);
const char* toString(Warping warping);

/// One row of the table.
struct StressCase {
    std::string name;  ///< unique, "family/..."
    CaseParameters parameters;
    Expect expect = Expect::Either;
};

/// The family of a case: its name up to the first '/' ("dt", "E", "nu", "impact", "spin",
/// "long", "inverted", "game").
std::string familyOf(const StressCase& c);
/// The case's parameters in words ("VerletIC, 1.1 dt_crit, zeta 0").
std::string describe(const CaseParameters& parameters);

/// What a case did (see the top of this file for the figures).
struct CaseResult {
    std::string name, family, parameters;
    Expect expect = Expect::Either;
    Outcome outcome = Outcome::Stable;
    std::string message;        ///< the rod's error when detected
    double energyDrift = 0;     ///< at the end, relative
    double maxAbsDrift = 0;     ///< largest |drift| observed
    double maxStrain = 0;       ///< largest |l / l0 - 1| over edges and steps
    double growth = 0;          ///< largest node distance from the rest centre, in rod sizes
    int detectionStep = -1;     ///< step (or world substep) of detection, -1: none
    int stepsRun = 0;           ///< steps (or world substeps) taken
    bool exceededCriticalStep = false;  ///< some step was past the explicit critical step
    double criticalStep = 0;    ///< s: Rod::criticalTimeStep() at the start (no contact)
    double timeStep = 0;        ///< s: the rod's step (Bullet cases: the world's substep)
    long rodSteps = 0;          ///< rod steps taken in all (Bullet cases: sum of lastRodSteps)
    int maxRodStepsPerSubstep = 0;  ///< Bullet cases: the largest RodSystem::lastRodSteps
    int unconvergedSteps = 0;   ///< Bullet cases, implicit rods: substeps whose Newton solve ended unconverged
    int maxStepPieces = 0;      ///< Bullet cases, implicit rods: the most pieces a substep's step took (Rod::lastStepPieces)
    double boxSink = 0;         ///< E, game: m the box's centre ended below resting on the rod's skin
    int invertedAtStart = 0, invertedAtEnd = 0;  ///< elements with a negative corner volume
    int ballState = 0;          ///< impact: 1 held (ends above the rod), -1 tunnelled, 0 no ball
    std::string notes;          ///< family-specific, in words
    std::vector<std::string> violations;  ///< the invariant's breaches; empty when it holds
    double seconds = 0;         ///< wall time of the case

    /// The expected outcome was met.
    bool expectationMet() const;
    /// The invariant holds and the expectation is met.
    bool passed() const { return violations.empty() && expectationMet(); }
};

/// The suite: every family's cases at the given length.
std::vector<StressCase> stressSuite(SuiteLength length);
/// Runs one case (never throws for a rod that goes unstable; std::exception from the library is
/// recorded as a violation).
CaseResult runCase(const StressCase& c);

/// The measured critical factor of an explicit integrator on the dt family's cantilever: the
/// largest dt / criticalTimeStep() in [lo, hi] that runs `steps` steps undetected, by bisection
/// down to `tolerance`.
struct CriticalFactor {
    Integrator integrator = Integrator::VerletIC;
    double dampingRatio = 0;
    double measured = 0;   ///< largest stable factor found
    double unstable = 0;   ///< smallest detected factor found
    double predictedStep = 0;  ///< s
    int steps = 0;
};
CriticalFactor measureCriticalFactor(Integrator integrator, double dampingRatio, int steps, double tolerance,
                                     double lo = 0.5, double hi = 2.0);

/// The table in Markdown, one row a case.
std::string markdownTable(const std::vector<CaseResult>& results);
/// The same as CSV, with a header row.
std::string csvTable(const std::vector<CaseResult>& results);

}  // namespace cgarods::stress
