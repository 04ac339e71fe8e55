// The implicit step's settings (public): how an implicit rod solves each Newton iteration's
// linear system, its time discretisation, and the Newton iteration's tolerances and contact
// regularisations (Rod::setImplicitSettings; the scene format's `implicit` object).
#pragma once

namespace cgarods {

/// How an implicit rod solves each Newton iteration's linear system, which changes every
/// iteration.
enum class WarpedSolver {
    /// Jacobi-preconditioned CG from a zero step; one that does not converge (a step long against
    /// the rod's fastest modes) is factorised instead. Only for a rod coupled to no moving body
    /// (the bodies' Schur complement needs the factorisation).
    ConjugateGradient,
    /// A new LDL^T factorisation every iteration (the pattern analysed once).
    Refactorize,
    /// Refactorize up to 3,000 free DOFs, ConjugateGradient above: the default. Measured at the
    /// ends (README): LDL^T 9 times faster than CG on an 81-node rod (0.3 against 2.6 ms a
    /// solve, many_rods), CG 10-15 times faster on 8,000-10,000 nodes; the crossover between is
    /// a guess.
    Automatic,
};

/// The implicit step's time discretisation. Backward Euler (first order) damps every mode by
/// about (omega dt)^2 / 2 a step; BDF2 (second order, the previous step's state in it) damps by
/// (omega dt)^4-order terms only, so a rod at a game's 1/60 s keeps its low modes swinging.
enum class ImplicitScheme { BackwardEuler, BDF2 };

/// How an implicit rod solves each step: backward Euler, M (v+ - v) = dt f(x + dt v+, v+) (or
/// BDF2's form of it), with elasticity, damping, contacts, friction, attachments and the coupled
/// bodies' velocities all in f, by Newton iterations with a backtracking line search,
/// warm-started from v.
struct ImplicitSettings {
    /// Newton iterations per step, >= 1. One is the linearised step (the cheapest; exact for the
    /// linear model away from contact); the iterations stop once converged, which most steps are
    /// in one to three. An impact at 1/60 s can take ten: with fewer it ends unconverged, and
    /// backward Euler's energy may then rise.
    int maxIterations = 12;
    /// Converged when no free node's (or coupled body's) residual momentum exceeds this
    /// fraction of the step's momentum scale (the largest of m |v| and dt |f| on a node), > 0.
    double tolerance = 1e-6;
    /// The rotations' derivative in the corotational tangent (Warping::PerElement): Newton's
    /// quadratic convergence under large rotations. False: K_R alone (cheaper to assemble).
    bool exactTangent = true;
    /// BDF2 where the rod has the previous step's state at the same dt and no moving body
    /// coupled this step (whose Bullet step is first order); backward Euler for the step otherwise
    /// (the first step, after any change from outside, with a coupled dynamic body).
    ImplicitScheme scheme = ImplicitScheme::BackwardEuler;
    /// Quasi-Newton iterations (L-BFGS) with the last factorised matrix, held across steps,
    /// while they contract the residual 2-fold, before a fresh one: the same tolerance at a
    /// fraction of the factorisations (a stiff beam at 1/60 s: 58 against 324 in 300 steps).
    /// False: Newton, a fresh matrix each iteration (but a chord step with the last one after an
    /// iteration that contracted the residual 20-fold).
    bool quasiNewton = true;
    /// Depth in m over which a contact's normal damper grows from zero at touch, >= 0; 0: eq. (20)'s,
    /// whose jump at touch stalls Newton. Explicit steps, moving bodies' contacts keep eq. (20)'s.
    double contactDampingDepth = 1e-4;
    /// Slip in m over which static friction holds before its Coulomb cap, >= 0 (its spring and
    /// damper softened to reach the cap there); 0: k and c themselves, whose stick range a stiff
    /// contact makes picometres, which no Newton step resolves. For contacts with static
    /// surfaces and other rods; explicit steps, moving bodies' contacts and planes keep k and c.
    double frictionStretch = 3e-5;
    /// A step that fails (the energy check, a non-finite state, a failed factorisation) is taken
    /// again from its start in 2, 4, ... up to 2^maxHalvings pieces before the rod is stopped,
    /// in [0, 10]; 0: stopped at once. The steel bar under a box thrown at 3 m/s fails at 1/60 s
    /// and is held in two pieces.
    int maxHalvings = 3;
};

}  // namespace cgarods
