// The accuracy sweep's reference problems, run by a cgarods rod or by one of Bullet's own
// deformables on the same mesh, material and loads (see accuracy.cpp for the sweep).
//
// The beam: 1 m long, 5 x 5 cm, E = 1e7 Pa, nu = 0, rho = 1000 kg/m^3, clamped at x = 0
// (every node of the root face fixed). nu = 0 makes the beam theories exact references for the
// 3D solid (no anticlastic bending, no Poisson restraint at the clamp).
//   static     tip load P (consistent nodal forces on the tip face) giving a 1% of L Timoshenko
//              deflection, mass damping alpha = 2 omega_1 (critical for the first mode: every
//              mode decays as exp(-omega_1 t)), 3 s; error: the tip face's mean deflection
//              against Timoshenko's.
//   frequency  a uniform load (a weak gravity, 1% of L Timoshenko sag) switched on at t = 0
//              (from rest, undamped), 2.25 first periods; error:
//              the first angular frequency from the tip's crossings of its mid-level against
//              Timoshenko's (shear and rotary inertia); also the amplitude lost a period, from
//              the tip's first two troughs below its static sag (the integrator's damping).
//   elastica   dead vertical tip load with k = P L^2 / (E I) = 10, alpha = 2 omega_1, 4 s;
//              error: |tip displacement - elastica's| / |elastica's| (the linear model cannot).
//   rest       the same beam lying free on the plane z = 0 under gravity, 1 s; error: the drift
//              of its centroid from the exact rest height (h/2) and from where it was laid,
//              over its thickness h.
#pragma once

#include <cmath>
#include <string>

#include "bullet_peers.h"
#include "cgarods/rod/cosserat.h"
#include "cgarods/rod/rod.h"
#include "cgarods_reference/beam.h"

namespace cgarods::accuracy {

enum class Problem { Static, Frequency, Elastica, Rest };
const char* name(Problem p);
/// Simulated seconds of a problem's run.
double duration(Problem p);

/// A mesh of the beam: order, cells along, cells across (each of y and z).
struct MeshChoice {
    ElementOrder order;
    int along, across;
};
std::string describe(const MeshChoice& m);

/// A cgarods configuration. Explicit integrators step at `dtFactor` times the rod's stable step;
/// the implicit one at `dt` (capped by the contact's stable step where there is contact).
struct RodChoice {
    Integrator integrator;
    Warping warping;
    double dtFactor = 0.9;
    double dt = 0;
    ImplicitScheme scheme = ImplicitScheme::BackwardEuler;  // the implicit one's
};
std::string describe(const RodChoice& c);

/// A Cosserat rod of the beam (issue 16): its segments, integrator and step: `dt`, or for the
/// explicit ones `dtFactor` (> 0) times the rod's stable step.
struct CosseratChoice {
    int segments;
    CosseratIntegrator integrator;
    double dt;
    double dtFactor = 0;
};
std::string describe(const CosseratChoice& c);

/// What a run measured.
struct Outcome {
    bool ok = true;
    std::string message;     // why not ok
    double error = 0;        // relative, >= 0
    double wallPerSecond = 0;  // wall seconds per simulated second (stepping only)
    double dt = 0;           // the step used, s
    double decay = NAN;      // frequency: the amplitude lost a period (its first two troughs)
    long steps = 0;
    int nodes = 0;
};

/// The beam (1 x 0.05 x 0.05 m, nu = 0; its reference values in cgarods_reference/beam.h).
const reference::Beam& beam();

Outcome runRod(Problem p, const MeshChoice& mesh, const RodChoice& choice);
/// The beam as a Cosserat rod: its root node clamped, the tip face's load on its tip node. Not
/// the rest problem (the Cosserat rod has no contact yet): not ok.
Outcome runCosserat(Problem p, const CosseratChoice& choice);
/// Bullet's own deformable at step dt (linear meshes only).
Outcome runPeer(Problem p, const MeshChoice& mesh, peers::PeerModel model, double dt);

}  // namespace cgarods::accuracy
