// What presses on a Cosserat rod during one implicit step from outside it: contacts found by
// collision detection and holds to moving bodies. Both enter the step's Newton solve as springs
// of the end state (backward Euler), so a stiff contact or a hold needs no small steps; a body
// that moves in reply takes part through its compliance (a series spring: the Schur complement
// of its mass, one coupling at a time). No Bullet here: the Bullet body (cgarods/bullet/
// cosserat_body.h) fills these from its collision detection and gives the bodies the impulses.
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include "cga/types.h"

namespace cgarods {

/// A point of the rod's axis pressed by an obstacle during a step.
///
/// With delta the point's normal motion relative to the obstacle over the step,
/// n . (dx - v dt), the normal force on the rod is
///     F = max(0, (held - k gap - (k + c / dt) delta) / (1 + (k + c / dt) dt^2 w))
/// where w is the obstacle's inverse effective mass along the normal (0: immovable): the spring
/// in series with the body's own response to the contact's impulse. `held` is an augmented
/// Lagrangian's carried force (the Bullet body adds half of k times the depth a contact ended
/// with), so a resting contact's spring relaxes to the surface. Friction is Coulomb's, bounded
/// by friction times the normal force the contact has at the step's start (lagged: it keeps the
/// step a minimisation), regularised below a sliding speed `stickSpeed`.
struct CosseratContact {
    int segment = 0;  ///< the point (1 - u) x_s + u x_{s+1} of segment s
    double u = 0;     ///< in [0, 1]
    cga::Vec3 normal{0, 0, 1};    ///< unit, world, from the obstacle towards the rod
    double gap = 0;               ///< the rod's surface from the obstacle at the step's start, m (< 0: overlap)
    cga::Vec3 velocity{0, 0, 0};  ///< the obstacle's velocity at the point, m/s
    double stiffness = 0;         ///< k, N/m, > 0
    double damping = 0;           ///< c, N s/m, >= 0
    double inverseMass = 0;       ///< w, 1/kg, >= 0
    /// The obstacle's inverse effective mass across the normal (the largest over the tangent
    /// plane), 1/kg, >= 0: its reply to friction, in series with friction's spring.
    double tangentInverseMass = 0;
    double held = 0;              ///< N, >= 0
    double friction = 0;          ///< Coulomb's coefficient, >= 0
    double stickSpeed = 1e-3;     ///< m/s, > 0
    // Written by the step:
    double force = 0;             ///< F at the step's end, N
    cga::Vec3 impulse{0, 0, 0};   ///< on the rod over the step (normal and friction), N s
    double endGap = 0;            ///< the gap at the step's end, the obstacle's reply included, m
};

/// A node held to a moving frame, a rigid body's: its location to a point of the body, and with
/// `orientation` its section's frame to the body's frame, by springs in series with the body's
/// compliance, as CosseratContact. The targets are where the body's point and frame are at the
/// step's end if nothing held it (its velocity carried on); the body's reply to the hold's
/// impulse is the compliance's part.
struct CosseratHold {
    int node = 0;
    cga::Vec3 target{0, 0, 0};        ///< world, m
    cga::Rotor targetFrame{};         ///< world; used with `orientation`
    bool orientation = false;
    double stiffness = INFINITY;      ///< N/m; infinite: as stiff as the body's mass allows
    double angularStiffness = INFINITY;  ///< N m/rad
    /// The body's compliance at the point over the step, dt^2 (1/m I - [r]x I^-1 [r]x), m/N, row
    /// major; its angular one, dt^2 I^-1 (world), rad/(N m); and (with `orientation`) the
    /// point's displacement per torque, dt^2 (-[r]x I^-1), m/(N m), whose transpose is the turn
    /// per force: the body's 6 x 6 compliance, with r from its centre of mass to the point.
    /// Zero with an infinite stiffness is refused: nothing would bound the force.
    std::array<double, 9> compliance{};
    std::array<double, 9> angularCompliance{};
    std::array<double, 9> couplingCompliance{};
    // Written by the step:
    cga::Vec3 impulse{0, 0, 0};       ///< on the rod over the step, N s
    cga::Vec3 angularImpulse{0, 0, 0};  ///< on the rod over the step, N m s (world)
};

/// A step's contacts and holds (CosseratRod::step's implicit integrator reads them and writes their
/// results).
struct CosseratCouplings {
    std::vector<CosseratContact> contacts;
    std::vector<CosseratHold> holds;
    bool empty() const { return contacts.empty() && holds.empty(); }
};

}  // namespace cgarods
