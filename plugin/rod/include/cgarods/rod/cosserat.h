// The CGA Cosserat rod (issue 16): a chain of nodes, each a unit motor M_i carrying the node's
// location and its cross-section's frame, its velocity a body twist and its forces wrenches, as
// the paper makes every node of the tetrahedral rod (section 4.1), here with a body's real
// generalized mass (eq. 13). The strain of segment i is the logarithm of the relative motor
// ~M_i M_{i+1} against its rest value, over the segment's length (stretch, two shears, twist,
// two bendings): a piecewise-constant-strain discretisation of the geometrically exact rod.
// Usable without Bullet; the rod's body frame has its axis along +x, its section's width
// along y and height along z.
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "cga/types.h"
#include "cgarods/rod/cosserat_couplings.h"
#include "cgarods/rod/material.h"

namespace cgarods {

/// A rod's cross-section: a circle or a rectangle. The constructors check their values and
/// throw std::invalid_argument naming the bad one.
class CosseratSection {
public:
    /// A solid circle of the given diameter, m, > 0.
    static CosseratSection circle(double diameter);
    /// A solid rectangle, width along the body y axis, height along z, m, > 0.
    static CosseratSection rectangle(double width, double height);

    bool isCircle() const { return m_circle; }
    double width() const { return m_width; }
    double height() const { return m_height; }
    /// Area A, m^2.
    double area() const;
    /// Second moments of area about the body y and z axes (bending in z and in y), m^4.
    double inertiaY() const;
    double inertiaZ() const;
    /// Saint-Venant's torsion constant J, m^4: pi d^4 / 32 for the circle; for the rectangle
    /// (a >= b its sides) a b^3 (1/3 - 0.21 (b/a) (1 - b^4 / (12 a^4))) (W. C. Young, R. G.
    /// Budynas, "Roark's Formulas for Stress and Strain", 7th ed., Table 10.7, case 4, within
    /// 0.4% of the series solution).
    double torsionConstant() const;
    /// Timoshenko's shear coefficient k_s for Poisson ratio nu: 6 (1 + nu) / (7 + 6 nu) for the
    /// circle, 10 (1 + nu) / (12 + 11 nu) for the rectangle (G. R. Cowper, J. Appl. Mech. 33
    /// (1966) 335, Table 1).
    double shearCoefficient(double nu) const;

private:
    CosseratSection(bool circle, double width, double height) : m_circle(circle), m_width(width), m_height(height) {}
    bool m_circle = true;
    double m_width = 0, m_height = 0;
};

/// A straight Cosserat rod: its length, its segments, section and material.
struct CosseratSettings {
    double length = 1.0;  ///< m, > 0
    int segments = 20;    ///< >= 1; the rod has segments + 1 nodes
    CosseratSection section = CosseratSection::circle(0.02);
    /// E, nu, density and Rayleigh damping: alpha on the generalized mass (1/s), beta on the
    /// section's stiffness as a strain-rate damping (s).
    Material material;
    /// The implicit step's convergence: no node's residual momentum above this fraction of
    /// the step's momentum scale (the largest nodal momentum at its start, or impulse dt W of
    /// its first iterate); in (0, 1e-2]. At the default 1e-6 the accuracy sweep's errors are
    /// those of 1e-10 to their six printed digits and the Bullet tests' figures to four or
    /// more, for a third fewer iterations.
    double newtonTolerance = 1e-6;
};

/// How a Cosserat rod steps in time.
enum class CosseratIntegrator {
    /// The paper's Iterated Commutators, eqs. (10)-(12), with eq. (13)'s mass: explicit.
    IteratedCommutators,
    /// Their Verlet variant, eqs. (16)-(18): explicit, second order.
    Verlet,
    /// Backward Euler on the motors, M+ = M exp(1/2 dt V+), solved by Newton's method over the
    /// chain's block-tridiagonal system (O(N)): stable at Bullet's 1/60 s for any stiffness.
    Implicit,
};

/// What a static solve reports.
struct CosseratStaticResult {
    bool converged = false;  ///< the residual wrench below the tolerance at the full load
    int iterations = 0;      ///< Newton iterations over all load steps
    int loadSteps = 0;       ///< load increments taken (1: the full load at once)
    double residual = 0;     ///< the largest residual force or torque component at the end, N or N m
};

/// A Cosserat rod (see the top of this file). Its nodes start along the placement's +x from
/// the placement's origin, each frame the placement's.
class CosseratRod {
public:
    /// Throws std::invalid_argument naming a bad setting (length, segments).
    explicit CosseratRod(const CosseratSettings& settings, const cga::Motor& placement = cga::Motor{});
    /// The usual way a game makes a cable: a straight rod from a to b (its length |b - a|, which
    /// replaces settings.length), its first node at a, its section's y axis horizontal (any
    /// horizontal axis for a vertical rod). Throws on a == b or non-finite points.
    static CosseratRod between(const cga::Vec3& a, const cga::Vec3& b, CosseratSettings settings);

    int nodeCount() const { return static_cast<int>(m_motors.size()); }
    int segmentCount() const { return nodeCount() - 1; }
    double segmentLength() const { return m_length; }
    const CosseratSettings& settings() const { return m_settings; }

    /// Each node's motor: its location M e0 ~M and its section's frame (body x the rod's axis).
    const std::vector<cga::Motor>& motors() const { return m_motors; }
    /// Each node's body twist (its velocity in its own frame, eq. 11: M' = 1/2 M V).
    const std::vector<cga::Twist>& twists() const { return m_twists; }
    /// The nodes' locations, m.
    std::vector<cga::Vec3> positions() const;
    /// Sets a node's state (a test's initial condition: a spin, a kick); the motor is
    /// normalised. Throws on a bad node or a non-finite value.
    void setNode(int node, const cga::Motor& M, const cga::Twist& V);

    /// Holds a node's whole motor (position and section angle) where it is: a clamp.
    void clamp(int node);
    /// Holds a node's location where it is; its section turns freely (a ball joint).
    void pin(int node);
    /// Moves a node's whole motor as motion(t - t0) M(t0) from now on (t0 = time(), M(t0) its
    /// motor now): a kinematic holder, a hand on a hose. motion(0) is the identity; each step
    /// takes the node to motion(t + dt - t0) M(t0) with the twist that carries it there. Throws
    /// on a bad node or an empty function; a step throws if the motion returns a non-finite motor.
    void drive(int node, std::function<cga::Motor(double)> motion);
    /// The node's held velocity components, a bit per Plucker component (w then v): 0 free,
    /// 0x38 pinned, 0x3f clamped or driven.
    int held(int node) const { return m_held.at(static_cast<std::size_t>(node)); }
    bool isClamped(int node) const { return held(node) == kAllHeld; }
    /// Uniform gravity, m/s^2 (world).
    void setGravity(const cga::Vec3& g);
    /// A dead load on a node: a world force at the node's location and a world torque, N, N m.
    void setNodeLoad(int node, const cga::Vec3& force, const cga::Vec3& torque);
    /// A dead load spread evenly on a set of nodes (each gets force / n and torque / n, as pure
    /// couples at the nodes), replacing their loads. Throws on a bad or repeated node, an empty
    /// set or a non-finite value.
    void setLoad(const std::vector<int>& nodes, const cga::Vec3& force, const cga::Vec3& torque);
    /// A world impulse on a node at its location, N s: its linear velocity changes by J / m (a
    /// held component does not). What another rod's contact gives it between steps. Throws on a
    /// bad node or a non-finite impulse.
    void applyImpulse(int node, const cga::Vec3& impulse);
    /// A node's lumped mass, kg (half a segment's at the ends).
    double nodeMass(int node) const { return m_mass.at(static_cast<std::size_t>(node)); }
    /// Simulated time, s (the sum of the steps).
    double time() const { return m_time; }

    /// One step of dt seconds (> 0). Throws std::runtime_error when the state becomes
    /// non-finite or the implicit step's Newton iteration fails to converge in its budget
    /// (the rod is left at its step's start).
    void step(double dt, CosseratIntegrator integrator);
    /// The same with contacts and holds (cosserat_couplings.h) in the step, which writes their
    /// results (forces, impulses) back. Only the implicit integrator takes them (others throw
    /// std::invalid_argument when there are any); a bad coupling throws std::invalid_argument
    /// naming it, before anything moves.
    void step(double dt, CosseratIntegrator integrator, CosseratCouplings& couplings);
    /// Newton iterations of the last implicit step.
    int lastNewtonIterations() const { return m_lastIterations; }
    /// Newton matrices assembled and factorised in the last implicit step: 0 when the one kept
    /// from earlier steps served throughout (a simplified Newton iteration, as implicit
    /// Runge-Kutta codes reuse their Jacobian: Hairer and Wanner, Solving ODEs II, IV.8).
    int lastNewtonMatrices() const { return m_lastMatrices; }
    /// The explicit steps' (IC, Verlet) stable step at the present state, s: 2 / omega_max
    /// (less Rayleigh damping's share, as the tetrahedral rod's), omega_max^2 the largest
    /// eigenvalue of M^-1 K by power iteration (K the stiffness blocks at the present motors,
    /// held components left out), as the tetrahedral rod's. For a slender rod it is set by the
    /// section's rotary inertia against its shear stiffness, far below a game's substep.
    double maxStableTimeStep() const;

    /// The equilibrium under the loads and gravity: Newton's method with the exact tangent (the
    /// elastic wrenches' analytic derivative) and a line
    /// search, the load stepped down where a full step fails. Velocities are zeroed. Converged
    /// when no node's residual force or torque exceeds `tolerance` times the largest nodal load
    /// (1 N or N m without loads), nor 1e-13 of the section's axial stiffness E A (the
    /// wrenches' round-off). A rod held nowhere (no clamp, pin or drive) has no equilibrium:
    /// not converged, untouched.
    CosseratStaticResult solveStatic(double tolerance = 1e-9, int maxIterations = 200);

    /// Elastic energy of the present state, J.
    double elasticEnergy() const;
    /// Kinetic energy 1/2 V^T M V over the nodes (eq. 13's M), J.
    double kineticEnergy() const;
    /// Total linear momentum (world), N s, and angular momentum about the world origin, N m s.
    cga::Vec3 linearMomentum() const;
    cga::Vec3 angularMomentum() const;
    /// The strain of segment s, (xi - xi_rest) / l in Plucker order (twist, bending y, bending z,
    /// stretch, shear y, shear z).
    std::array<double, 6> strain(int segment) const;

    // Internals shared by the rod's source files (cosserat_*.cpp): not an interface.
    struct Internals;

private:
    friend struct Internals;
    void step(double dt, CosseratIntegrator integrator, CosseratCouplings* couplings);
    CosseratSettings m_settings;
    double m_length = 0;  // of a segment
    std::vector<cga::Motor> m_motors;
    std::vector<cga::Twist> m_twists;
    static constexpr int kAllHeld = 0x3f, kPinned = 0x38;
    std::vector<int> m_held;  // per node: held Plucker components (held())
    struct Drive {
        int node;
        std::function<cga::Motor(double)> motion;
        double start;
        cga::Motor from;
    };
    std::vector<Drive> m_drives;
    // During a step: each held node's motor and body twist at its end (the clamp's own, a
    // pin's location with a free turn, a drive's target).
    std::vector<cga::Motor> m_heldMotor;
    std::vector<cga::Twist> m_heldTwist;
    double m_time = 0;
    std::vector<double> m_mass;                   // per node, kg
    std::vector<std::array<double, 3>> m_inertia;  // per node, body-diagonal, kg m^2
    std::vector<std::array<double, 6>> m_restStrain;  // per segment, xi_rest / l
    std::array<double, 6> m_stiffness{};          // G J, E I_y, E I_z, E A, k G A, k G A
    cga::Vec3 m_gravity{0, 0, 0};
    std::vector<cga::Vec3> m_loadForces, m_loadTorques;
    double m_loadScale = 1;  // the loads' share in a static solve's load step
    int m_lastIterations = 0;
    int m_lastMatrices = 0;
    // The implicit step's factorised Newton matrix, kept from step to step while it serves
    // (cosserat_solve.cpp); a copy of the rod starts without one.
    struct NewtonMatrix;
    struct NewtonMatrixSlot {
        std::shared_ptr<NewtonMatrix> matrix;
        NewtonMatrixSlot() = default;
        NewtonMatrixSlot(const NewtonMatrixSlot&) {}
        NewtonMatrixSlot& operator=(const NewtonMatrixSlot&) {
            matrix.reset();
            return *this;
        }
        NewtonMatrixSlot(NewtonMatrixSlot&&) noexcept = default;
        NewtonMatrixSlot& operator=(NewtonMatrixSlot&&) noexcept = default;
        ~NewtonMatrixSlot() = default;
    };
    NewtonMatrixSlot m_newton;
};

}  // namespace cgarods
