// An elastic rod (paper, section 4): a tetrahedral mesh under real-time linear FEM whose nodes
// are located by CGA screws, moved by twists and pushed by wrenches, integrated by Iterated
// Commutators (eqs. 10-12), their Verlet variant (eqs. 16-18) or backward Euler.
//
// Settings apart from state (as Jolt does): RodSettings holds what many rods can share, built
// and validated once (mesh, material, integrator, the assembled K and the masses); a Rod holds
// one rod's live state. Units are SI throughout.
//
// Frames. A node's screw S carries its location S e0 ~S and a frame; its twist is in that body
// frame, as eq. (11) S(t+dt) = S(t) exp(1/2 T dt) requires. Forces, velocities and positions
// that the API takes or returns are in the world frame.
//
// Stiffness warping (Mueller et al. 2002) fixes the linear model's spurious forces under large
// rotations: with Warping::PerElement (corotational) each element's forces are computed in its
// rotated frame, f_e = -R_e K_e (R_e^T x_e - x0_e), R_e the rotation of the element's
// deformation gradient (cga::polarRotor); with Warping::PerVertex each row of K is turned by its
// node's rotation. Warping::None is the paper's linear model (rotations are not extracted).
//
// Limitations (stated, not hidden): without warping a rod turned far from its rest orientation
// feels spurious forces; per-vertex warping is not exactly momentum-conserving (its "ghost"
// forces are measured in the tests); the implicit step's Newton iteration converges only
// linearly where many contacts come and go or slide (README, "Game-rate stepping").
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cga/elements.h"
#include "cgarods/rod/fem.h"
#include "cgarods/rod/implicit_settings.h"
#include "cgarods/rod/material.h"
#include "cgarods/rod/mesh.h"

namespace cgarods {

class ElasticModel;

/// Time integration scheme of a rod.
enum class Integrator {
    /// Iterated Commutators, eqs. (10)-(12): first order. The screw is moved with the updated
    /// twist (symplectic Euler): with T(t), as eq. (11) is written, the scheme is forward Euler,
    /// which gains energy at every step in an undamped elastic body.
    ExplicitIC,
    /// The Verlet variant, eqs. (16)-(18): second order, one force evaluation per step.
    VerletIC,
    /// Backward Euler, M (v+ - v) = dt f(x + dt v+, v+) with contacts, friction, attachments and
    /// the coupled bodies inside the solve: Newton iterations (ImplicitSettings). The linear
    /// model away from contact solves (M + dt C + dt^2 K) v+ = M v + dt f with one factorisation
    /// reused while dt and the constraints hold. Stable at any step; damps.
    Implicit,
};

/// Stiffness warping of a rod (see the top of this file).
enum class Warping {
    None,        ///< the paper's linear model: K once, no rotations
    PerVertex,   ///< Mueller et al. 2002: a rotation per node turns its row of K
    PerElement,  ///< corotational: a rotation per element, forces that sum to zero
};

/// What many rods can share: rest mesh, material, integrator, warping, and what is computed
/// from them.
class RodSettings {
public:
    /// Validates the mesh (throws MeshError naming the element or node), assembles the global
    /// stiffness K once and lumps the masses; for PerElement warping keeps each element's
    /// stiffness and shape gradients.
    RodSettings(TetMesh mesh, const Material& material, Integrator integrator = Integrator::Implicit,
                Warping warping = Warping::PerElement);
    /// Out of line, like the constructor: Eigen's storage is freed where it was allocated.
    ~RodSettings();

    const TetMesh& mesh() const { return m_mesh; }
    const Material& material() const { return m_material; }
    Integrator integrator() const { return m_integrator; }
    Warping warping() const { return m_warping; }
    /// The global stiffness K (3n x 3n) in the rest frame of the mesh.
    const StiffnessMatrix& stiffness() const { return m_stiffness; }
    /// The same K in 3 x 3 blocks, as the step loop multiplies it.
    const BlockMatrix3& stiffnessBlocks() const { return m_stiffnessBlocks; }
    /// Lumped node masses in kg (all > 0).
    const std::vector<double>& masses() const { return m_masses; }
    /// Total mass in kg.
    double totalMass() const { return m_totalMass; }
    /// The outward boundary faces of the mesh (for contact, drawing, collision spheres).
    const std::vector<FaceNodes>& boundaryFaces() const { return m_boundaryFaces; }
    /// Largest angular frequency of the free, undamped rod, sqrt(lambda_max(M^-1 K)) in rad/s,
    /// by power iteration (within 1%).
    double maxAngularFrequency() const { return m_omegaMax; }

    /// PerElement data, element e at offset e (3k)^2, e 3k and e k^2 (k nodes per element):
    /// stiffness Ke (row-major), rest shape gradients dN_a/dX at the centroid (k rows of 3),
    /// and the index of each node pair's block in stiffnessBlocks().
    const std::vector<double>& elementStiffness() const { return m_elementStiffness; }
    const std::vector<double>& elementGradients() const { return m_elementGradients; }
    const std::vector<int>& elementBlocks() const { return m_elementBlocks; }
    /// PerElement: each element's rest volume, m^3.
    const std::vector<double>& elementVolumes() const { return m_elementVolumes; }

private:
    TetMesh m_mesh;
    Material m_material;
    Integrator m_integrator;
    Warping m_warping;
    std::vector<double> m_elementStiffness, m_elementGradients, m_elementVolumes;
    std::vector<int> m_elementBlocks;
    StiffnessMatrix m_stiffness;
    BlockMatrix3 m_stiffnessBlocks;
    std::vector<double> m_masses;
    double m_totalMass = 0;
    std::vector<FaceNodes> m_boundaryFaces;
    double m_omegaMax = 0;
};

/// Penalty contact with planes (section 4.2): a node closer to a plane than `threshold` gets the
/// force n eps k of eq. (20), eps = threshold - distance, plus damping and Coulomb friction.
struct ContactSettings {
    /// Hardness k in N/m per node, > 0 (eq. 20). The critical time step shrinks with it:
    /// sqrt(k / m_node) adds to the highest frequency.
    double hardness = 1e4;
    /// Normal and tangential damping in N s/m per node, >= 0. Usually 2 zeta sqrt(k m_node) with
    /// zeta around 0.5; c / m_node also shortens the critical time step.
    double damping = 1.0;
    /// Coulomb friction coefficient, >= 0. A node sticks (a tangential spring of stiffness
    /// `hardness` to where it first touched) until the spring force exceeds friction * normal force.
    double friction = 0.5;
    /// Distance in m at which contact begins, >= 0 (the paper's threshold). Usually 0.
    double threshold = 0.0;
};

class Rod;

/// A point where a coupled body rests on something the rods' steps do not move (the ground,
/// another body: the Bullet plugin takes the contacts that pushed at Bullet's last solve). The
/// rods' steps come before the rigid solver's, which holds the body there; an explicit rod's
/// steps, which kick the body by their impulses, let it fall into its support by g dt^2 a
/// substep and yield to the rod's push, and a rod resting on it followed it in (`rod_on_boxes`:
/// 1.11 mm, 0.38 mm with the supports). The implicit step holds a body whose supports all stick
/// at rest on them, out of its solve, and has any other's supports in its solve as stiff springs.
struct BodySupport {
    cga::Vec3 point{0, 0, 0};     ///< on the body at the batch start, m
    cga::Vec3 normal{0, 0, 0};    ///< unit: the way the support pushes the body
    cga::Vec3 velocity{0, 0, 0};  ///< of the support's own point, m/s
    /// Friction held it at the last solve: it holds the point along the surface too.
    bool sticks = false;
};

/// A body that a rod's couplings push during a batch of steps (the Bullet plugin's rigid bodies).
/// The rod changes the body's velocities by the couplings' impulses at every one of its own steps,
/// so a stiff contact or attachment stays stable at the rod's step however long the rigid
/// solver's step is; the owner advances `displacement` and `rotation` between steps
/// (Rod::advanceCouplingBodies) and applies `impulse` and `angularImpulse` to the body after.
struct CouplingBody {
    double inverseMass = 0;                  ///< 1/kg; 0 for a static or kinematic body
    std::array<double, 9> inverseInertia{};  ///< world frame, row-major, 1/(kg m^2)
    cga::Vec3 centre{0, 0, 0};               ///< centre of mass at the batch start, m
    cga::Vec3 linearVelocity{0, 0, 0};       ///< m/s, updated by the couplings' impulses
    cga::Vec3 angularVelocity{0, 0, 0};      ///< rad/s, updated likewise
    cga::Vec3 displacement{0, 0, 0};         ///< of the centre since the batch start, m
    cga::Vec3 rotation{0, 0, 0};             ///< since the batch start, small-angle vector, rad
    cga::Vec3 impulse{0, 0, 0};              ///< the rods' impulse on the body in this batch, N s
    cga::Vec3 angularImpulse{0, 0, 0};       ///< about the centre, N m s
    /// Where it rests (owned by the batch's owner, valid for the batch): advancing the body
    /// (Rod::advanceCouplingBody) first stops its velocity into them.
    const BodySupport* supports = nullptr;
    size_t supportCount = 0;
};

/// Friction at its Coulomb limit (penaltyForce): the force is scale * |trial| along `direction`,
/// the trial force (the spring to the anchor and the damper) capped, scale = limit / |trial|
/// < 1. An implicit step's tangent takes its derivative, scale (I - n n^T - d d^T) times the
/// trial's stiffness: the cap's change of direction, not of size.
struct FrictionSlide {
    cga::Vec3 direction{0, 0, 0};
    double scale = 0;  ///< 0: sticking (or apart)
    double share = 1;  ///< the friction spring's and damper's share of k, c (ImplicitSettings::frictionStretch)
};

/// A node coupled to a body for a batch of steps: a contact (penalty, eq. 20, against the plane
/// through `point` with normal `normal`, moving with the body) or an attachment (a spring that
/// holds the node at `point`, moving with the body).
struct NodeCoupling {
    enum class Kind { Contact, Attachment };
    Kind kind = Kind::Contact;
    int node = -1;
    /// Contact: a point of the rod's surface between nodes (a surface triangle's point where a
    /// collider's edge or corner presses in): x = sum w_k x_{nodes[k]}, and the force is shared by
    /// the three nodes by the same weights. Unused (the point is `node`) while nodes[1] < 0;
    /// `node` is then nodes[0] too.
    std::array<int, 3> nodes{-1, -1, -1};
    std::array<double, 3> weights{1, 0, 0};
    bool onTriangle() const { return nodes[1] >= 0; }
    /// Contact on a triangle where a body's point presses straight into the triangle's face (a
    /// corner, a round body's support point): the normal is taken at every evaluation as the
    /// face's inward normal from the present nodes, so that a rod turning under the point within
    /// the batch meets it at its true depth (a normal fixed at detection lagged a rod tumbling
    /// over a box's corner by 4 mm).
    bool followsFace = false;
    /// Index into the batch's CouplingBody list, or -1: the point moves with `velocity`.
    int body = -1;
    cga::Vec3 point{0, 0, 0};     ///< world, at the batch start, m
    cga::Vec3 normal{0, 0, 0};    ///< Contact: unit, from the body towards the node
    cga::Vec3 velocity{0, 0, 0};  ///< body < 0: the point's velocity, m/s
    /// Rod-rod: the point is carried by another rod's nodes, read live at every evaluation
    /// (rods step in lockstep): point = sum w_k x_k + offset normal, velocity = sum w_k v_k.
    const Rod* other = nullptr;
    std::array<int, 3> otherNodes{0, 0, 0};
    std::array<double, 3> otherWeights{0, 0, 0};
    double otherOffset = 0;
    /// Contact: the node's contact sphere; it touches while closer than this to the plane, m.
    double radius = 0;
    /// Contact: a depth forgiven at the batch start (the plane moved back along its normal by
    /// this much, m, >= 0), which recedes at `recoverySpeed` (m/s, >= 0) during the batch: the
    /// plane returns to the true surface like a wall moving at that speed, so a rod found inside
    /// a body is pushed out at that speed and no faster.
    double offset = 0, recoverySpeed = 0;
    /// Contact: a normal force it holds at the surface, N, >= 0 (eq. 20 becomes
    /// f = pressure + k eps, reaching pressure / k beyond the sphere so that it stays continuous):
    /// what the contact carried in earlier batches (an augmented Lagrangian, Simo and Laursen
    /// 1992), so that a steady load rests at the surface whatever k is.
    double pressure = 0;
    /// Contact: whether it may touch within the batch. The stable step counts only those: one
    /// farther from its plane than the batch's relative motion can close holds no spring.
    bool reachable = true;
    double hardness = 0;  ///< N/m, > 0
    double damping = 0;   ///< N s/m, >= 0
    double friction = 0;  ///< Contact: Coulomb coefficient, >= 0
    /// Contact: friction anchor (world, at the batch start; it moves with the body).
    cga::Vec3 anchor{0, 0, 0};
    bool anchored = false;
    // Results over the batch.
    cga::Vec3 impulse{0, 0, 0};  ///< on the node, N s (the body gets the opposite)
    cga::Vec3 force{0, 0, 0};    ///< at the last evaluation, N
    double penetration = 0;      ///< deepest, m (Contact); stretch (Attachment)
    double depth = 0;            ///< Contact: eps at the last evaluation, m (< 0: apart), pressure's reach not in it
    double normalSpeed = 0;      ///< Contact: the rod point's speed along the normal against its target then, m/s (< 0: closing)
    bool sliding = false;        ///< Contact: friction at its Coulomb limit at the last evaluation
    FrictionSlide slide;         ///< Contact: how, while sliding
};

/// One batch of couplings for a rod (the Bullet plugin's substep): the bodies, shared by every
/// rod of the batch, and this rod's couplings. A view: the caller owns both vectors and keeps
/// them alive, neither resized nor moved, from Rod::beginCouplings to Rod::endCouplings; the
/// rod writes the couplings' results and the bodies' velocities and impulses.
struct CouplingBatch {
    std::vector<CouplingBody>& bodies;       ///< indexed by NodeCoupling::body
    std::vector<NodeCoupling>& couplings;    ///< this rod's
};

/// Per-step figures of a rod.
struct RodDiagnostics {
    double time = 0;              ///< simulated time in s
    double kineticEnergy = 0;     ///< J: 1/2 m v^2 + 1/2 w^2 (identity inertia, eq. 13)
    double elasticEnergy = 0;     ///< J: 1/2 u^T K u
    double potentialEnergy = 0;   ///< J: gravity (zero at the origin) plus contact springs
    double energyBudget = 0;      ///< J: initial energy plus the work of loads and drives since
    double maxDisplacement = 0;   ///< m: largest |x - x0|
    double maxPenetration = 0;    ///< m: deepest contact, threshold - distance
    int contacts = 0;             ///< nodes touching a plane
    /// Total energy in J.
    double totalEnergy() const { return kineticEnergy + elasticEnergy + potentialEnergy; }
};

/// What Rod::solveStatic did.
struct StaticReport {
    /// The largest residual force at the full load is below the tolerance: nothing else counts.
    bool converged = false;
    /// Newton iterations, over every load stage.
    int iterations = 0;
    /// Largest residual force on a free node at the end, N.
    double residual = 0;
    /// The largest fraction of the loads (gravity, wrenches) at which it converged: 1 when
    /// converged; below, the rod is left at that stage's equilibrium (or, after the full load's
    /// last iteration, at that iterate).
    double loadReached = 0;
};

/// What one step did.
struct StepReport {
    /// False when the rod is (or became) unstable: it is then stopped in an error state with the
    /// last finite state kept, and `message` says why.
    bool ok = true;
    /// The step exceeded the explicit critical time step (explicit integrators only).
    bool exceededCriticalStep = false;
    std::string message;
};

/// One elastic rod: live state on shared settings.
class Rod {
public:
    /// A rod at rest in its mesh's shape, placed by `placement` (turned and moved as a whole,
    /// rest shape included: section 5.1).
    explicit Rod(std::shared_ptr<const RodSettings> settings, const cga::Motor& placement = cga::Motor{});
    ~Rod();
    Rod(const Rod&) = delete;
    Rod& operator=(const Rod&) = delete;

    const RodSettings& settings() const { return *m_settings; }
    int nodeCount() const { return static_cast<int>(m_screws.size()); }

    // --- State ---------------------------------------------------------------------------

    /// Screw (motor) of a node: its location S e0 ~S and frame. Transient: do not store.
    const cga::Motor& screw(int node) const { return m_screws[static_cast<size_t>(node)]; }
    /// Twist of a node, in its body frame.
    const cga::Twist& twist(int node) const { return m_twists[static_cast<size_t>(node)]; }
    /// Position of a node (world, m).
    const cga::Vec3& position(int node) const { return m_positions[static_cast<size_t>(node)]; }
    /// All node positions (world, m). Transient: do not store.
    const std::vector<cga::Vec3>& positions() const { return m_positions; }
    /// Rest position of a node (world, m): the mesh placed by the placement motor.
    const cga::Vec3& restPosition(int node) const { return m_restPositions[static_cast<size_t>(node)]; }
    /// Linear velocity of a node (world, m/s).
    cga::Vec3 velocity(int node) const;
    /// Sets every free node's linear velocity (world, m/s); angular velocities are zeroed.
    void setVelocity(const cga::Vec3& v);
    /// Sets the linear velocity of one free node (world, m/s).
    void setVelocity(int node, const cga::Vec3& v);
    /// Total force on each node in the present state (world, N): elastic, damping, gravity,
    /// external and contact (after endCouplings, until the next step: the last step's, the
    /// batch's couplings included). Transient: do not store.
    const std::vector<cga::Vec3>& forces() const { return m_forces; }
    /// The rotations of the warped model in the present state: per element (PerElement), per
    /// node (PerVertex), none (None). Transient: do not store.
    const std::vector<cga::Rotor>& rotations() const;
    /// Turns and moves nodes (all when `nodes` is empty) by a motor: S <- M S. The rest shape
    /// stays: this deforms the rod, or, applied to all nodes, moves it rigidly (then the linear
    /// model's spurious rotation forces appear).
    void applyMotor(const cga::Motor& M, const std::vector<int>& nodes = {});

    // --- Boundary conditions and loads ----------------------------------------------------

    /// Gravity in m/s^2 (world). Usually (0, 0, -9.81); zero by default.
    void setGravity(const cga::Vec3& g);
    const cga::Vec3& gravity() const { return m_gravity; }
    /// Fixes nodes where they are now.
    void pin(const std::vector<int>& nodes);
    /// Drives nodes kinematically: their screws follow S(t) = motion(t) S(t0), with t the time
    /// since this call (motion(0) should be the identity). A clamp turning about any axis, a
    /// screw motion. Returns the group's index.
    int drive(const std::vector<int>& nodes, std::function<cga::Motor(double t)> motion);
    /// External wrench on a node (world frame, torque about the node), held until cleared.
    void setExternalWrench(int node, const cga::Wrench& W);
    /// External wrench on a set of nodes (a rod's end, a face): W = i tau + e0 f with the torque
    /// about the world origin, spread over the nodes as forces whose resultant is f and whose
    /// moment about the origin is tau (the physical way to twist a rod: a single node has no
    /// extent). Replaces the nodes' wrenches; held until cleared. Throws if the torque has a part
    /// about a line the nodes all lie on.
    void setExternalWrench(const std::vector<int>& nodes, const cga::Wrench& W);
    /// The external force on a node (world, N).
    const cga::Vec3& externalForce(int node) const { return m_externalForces[static_cast<size_t>(node)]; }
    /// Removes every external wrench.
    void clearExternalWrenches();

    // --- Contact --------------------------------------------------------------------------

    /// Adds a plane the rod collides with (normalised, IPNS n + d einf). Returns its index.
    int addPlane(const cga::Plane& plane);
    /// Contact settings for all planes (and the hardness the Bullet plugin gives contacts with
    /// bodies). Throws std::invalid_argument naming a bad field.
    void setContact(const ContactSettings& contact);
    const ContactSettings& contact() const { return m_contact; }
    /// Couples nodes to bodies for the following steps, until endCouplings(). Validates every
    /// coupling once, here (std::invalid_argument naming the coupling and the bad field; the rod
    /// is then unchanged), zeroes their results, and evaluates the forces of the present state
    /// with them (the next explicit step's first kick and the energy budget start there).
    /// Throws std::logic_error while a batch is open.
    void beginCouplings(const CouplingBatch& batch);
    /// Ends the batch: the rod lets go of the batch's vectors (the results stay in them). No
    /// force evaluation: forces() and diagnostics() keep the last step's figures, couplings
    /// included, until the next step, batch or change settles them. Nothing when none is open.
    void endCouplings();
    /// Whether a batch of couplings is open.
    bool hasCouplings() const { return m_couplings != nullptr; }
    /// The implicit step's Newton settings (Integrator::Implicit). Throws std::invalid_argument
    /// naming a bad field.
    void setImplicitSettings(const ImplicitSettings& settings);
    const ImplicitSettings& implicitSettings() const { return m_implicit; }
    /// Newton iterations of the last implicit step (0 for the prefactorised linear step; the
    /// quasi-Newton ones included) and whether it converged to ImplicitSettings::tolerance.
    int lastNewtonIterations() const { return m_newtonIterations; }
    /// Of those, the iterations that assembled and factorised a fresh matrix (the costly ones).
    int lastNewtonFactorisations() const { return m_newtonFactorisations; }
    bool lastStepConverged() const { return m_newtonConverged; }
    /// The pieces the last implicit step was taken in: 1, or 2, 4, ... after a failed attempt
    /// (ImplicitSettings::maxHalvings).
    int lastStepPieces() const { return m_lastStepPieces; }
    /// Whether the last implicit step was BDF2 (ImplicitSettings::scheme).
    bool lastStepBdf2() const { return m_lastStepBdf2; }
    /// Advances the batch's bodies by their velocities over dt (once per step, after every rod
    /// that shares them has stepped).
    static void advanceCouplingBodies(std::vector<CouplingBody>& bodies, double dt);
    /// The same for one body.
    static void advanceCouplingBody(CouplingBody& body, double dt);
    /// The rod's point of a coupling now: its node, or its triangle's point by the weights (m).
    cga::Vec3 couplingPoint(const NodeCoupling& coupling) const;

    // --- Stepping -------------------------------------------------------------------------

    /// The explicit critical time step 2/omega_max (reduced by stiffness-proportional damping,
    /// and by the contact hardness when planes are present), in s. Stepping an explicit rod
    /// past it is reported in StepReport::exceededCriticalStep.
    double criticalTimeStep() const;
    /// The largest step this rod's integrator is stable at: criticalTimeStep() for the explicit
    /// schemes, infinite for the implicit one (contacts and bodies are inside its solve).
    /// `withContact` counts contact even with no plane or coupling present. `bodyRate2` (1/s^2)
    /// and `bodyDampingRate` (1/s) are the largest sum of k and of c over the couplings on one
    /// coupled body, each weighted by that body's inverse mass plus its inverse inertia at the
    /// coupling's lever arm: the body's side of the coupled oscillation (a light body on many
    /// stiff contacts limits the step as a light node does).
    double maxStableTimeStep(bool withContact, double bodyRate2 = 0, double bodyDampingRate = 0) const;
    /// Advances the rod by dt (s, > 0 and finite, else std::invalid_argument).
    StepReport step(double dt);
    /// One step with `integrator` in place of the settings' (the same rod, state and budget
    /// otherwise): a coarser solve for once, as RodSystem takes an implicit step for an explicit
    /// rod whose stable steps would exceed a substep's budget (RodSystem::setMaxRodSteps).
    StepReport step(double dt, Integrator integrator);
    /// Moves the free nodes to static equilibrium under the present loads (gravity, wrenches,
    /// contact springs), with pinned and driven nodes where they are: Newton's method with the
    /// exact tangent (PerElement; K_R for PerVertex, K for None), a backtracking line search, and
    /// load stepping where Newton fails at the full load, until the largest residual nodal force
    /// is below tolerance times the largest nodal load (converged; a tolerance below round-off,
    /// 1e-14 of the largest K entry times the rod's size, is taken at it) or maxIterations Newton
    /// iterations in all. Velocities are zeroed. Plane contacts' springs are in the tangent, a
    /// batch's couplings in the forces only.
    /// Throws std::domain_error, leaving the rod as it was, if no node is fixed (a free rod has
    /// no equilibrium) or the iteration diverges (per-vertex warping far from rest can: its
    /// forces have no potential).
    StaticReport solveStatic(int maxIterations = 200, double tolerance = 1e-9);
    /// How an implicit rod solves its Newton iterations' systems (default: Automatic).
    void setWarpedSolver(WarpedSolver solver) { m_warpedSolver = solver; }
    /// True when the rod stopped in an error state; step() then does nothing.
    bool failed() const { return !m_error.empty(); }
    /// Why the rod stopped, or empty.
    const std::string& error() const { return m_error; }
    /// Puts the rod back where it was made (every node at its placed rest pose, at rest) and
    /// clears a stop, so that a failed rod steps again: a game's respawn. Pins, drives (their
    /// nodes where the drive holds them now), loads, planes, gravity, settings and the time stay;
    /// friction anchors and the energy budget start again. Throws std::logic_error within a
    /// batch of couplings (between beginCouplings and endCouplings).
    void reset();
    /// Figures of the last step (or of the initial state; after endCouplings they still count
    /// the batch's couplings until the next step). Transient: do not store.
    const RodDiagnostics& diagnostics() const { return m_diagnostics; }
    /// How many times the rod has evaluated its forces (for the linear model, each one product
    /// with K): a cost figure for tests and benchmarks.
    std::uint64_t forceEvaluations() const { return m_forceEvaluations; }

private:
    struct Drive {
        std::vector<int> nodes;
        std::vector<cga::Motor> start;  // screws when the drive began
        std::function<cga::Motor(double)> motion;
        double startTime;
    };

    // The implicit and static solvers' system and factorisations (implicit_system.h).
    struct LinearSystem;
    // One static solve's iteration (static_solver.cpp).
    struct StaticIteration;

    double stableStep(bool elastic, bool contact, double bodyRate2 = 0, double bodyDampingRate = 0) const;
    void addPlaneContact(size_t node, const cga::Vec3& x, const cga::Vec3& v, cga::Vec3& force, bool updateAnchors);
    double contactDampingDepth() const;  // ImplicitSettings' in an implicit step, else 0
    double contactDampingDepth(const NodeCoupling& c) const;  // the same, 0 for a moving body's
    double frictionStretch() const;  // ImplicitSettings' in an implicit step, else 0
    double frictionStretch(const NodeCoupling& c) const;  // the same, 0 for a moving body's
    // Its body is dynamic (inverse mass > 0) and not at rest on supports that stick.
    bool couplesMovingBody(const NodeCoupling& c) const;
    void couplingForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v,
                        std::vector<cga::Vec3>& force, bool updateAnchors);
    void couplingTarget(const NodeCoupling& c, double since, cga::Vec3& point, cga::Vec3& velocity) const;
    void stateAtEvaluation(int node, double when, double dt, bool askerImplicit, cga::Vec3& x, cga::Vec3& v) const;
    void kickCouplings(double weight);
    void computeForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v,
                       std::vector<cga::Vec3>& force, bool updateAnchors, bool damping = true,
                       bool extractRotations = true);
    StaticReport solveStaticFrom(int maxIterations, double tolerance);
    void bodyAcceleration(int node, const cga::Vec3& force, const cga::Twist& V, cga::Twist& acceleration) const;
    void advanceDrives(double t, double dt);
    void presentAccelerations(bool extractRotations = true);
    void stepExplicit(double dt, bool verlet);
    void stepImplicit(double dt);
    // The Newton implicit step (implicit_newton.cpp) and its parts.
    struct NewtonStep;
    double implicitStart(double dt);
    void stepNewton(double dt);
    bool needsNewton() const;
    void updateDiagnostics(double dt);
    void refreshPositions();
    void refreshVelocities();
    bool checkState(std::string& why) const;
    void markConstraintsChanged();
    void settleForces(bool extractRotations);

    std::shared_ptr<const RodSettings> m_settings;
    cga::Rotor m_placementRotor;
    bool m_placementTurns = false;

    // Live state: screws, body twists, and what is derived from them each step.
    std::vector<cga::Motor> m_screws;
    std::vector<cga::Twist> m_twists;
    std::vector<cga::Vec3> m_positions, m_velocities;  // world
    std::vector<cga::Vec3> m_restPositions;            // world
    std::vector<cga::Twist> m_accelerations;           // body, for the Verlet half step
    bool m_accelerationsValid = false;
    double m_time = 0;

    // Boundary conditions and loads.
    std::vector<char> m_fixed;  // 1 for pinned and driven nodes
    std::vector<int> m_freeNodes;
    std::vector<int> m_freeDof;  // node -> first free DOF or -1
    std::vector<Drive> m_drives;
    std::vector<cga::Vec3> m_externalForces, m_externalTorques;
    bool m_hasExternalWrenches = false;
    cga::Vec3 m_gravity{0, 0, 0};

    // Contact.
    std::vector<cga::Plane> m_planes;
    ContactSettings m_contact;
    std::vector<std::vector<cga::Vec3>> m_anchors;  // per plane, per node
    std::vector<std::vector<char>> m_anchored;
    std::vector<std::vector<FrictionSlide>> m_planeSlide;  // per plane, per node, at the last evaluation
    std::vector<std::vector<char>> m_planeTouch;  // per plane, per node, at the last evaluation: 0 apart, 1 sticking, 2 sliding
    double m_contactEnergy = 0, m_maxPenetration = 0;
    int m_contactCount = 0;

    // Couplings of the present batch (owned by the caller) and when it began; whether the forces
    // and diagnostics still hold the last batch's couplings (settleForces clears them).
    std::vector<CouplingBody>* m_couplingBodies = nullptr;
    std::vector<NodeCoupling>* m_couplings = nullptr;
    bool m_forcesHoldEndedBatch = false;
    double m_couplingStart = 0, m_couplingPower = 0;
    double m_couplingRate2 = 0, m_couplingDampingRate = 0;  // largest k/m (1/s^2) and c/m (1/s) on a node
    std::vector<std::array<double, 2>> m_nodeCouplingSums;  // per node: sum of k and of c
    double m_evalAhead = 0;  // how far past the bodies' present state a force evaluation is, s

    // The elastic model (elastic_model.h) and the forces of the present state.
    std::unique_ptr<ElasticModel> m_elasticModel;
    std::vector<cga::Vec3> m_elastic;
    std::vector<cga::Vec3> m_forces;
    std::uint64_t m_forceEvaluations = 0;

    // A step's state at its start, to take a failed step again or undo it (rod_step.cpp), and
    // the powers of the energy budget.
    struct StepState;
    void saveStepState(StepState& s) const;
    void restoreStepState(const StepState& s);
    std::string attemptStep(double dt, Integrator integrator);
    std::string retryInPieces(double dt, const StepState& start, std::string why);
    int m_lastStepPieces = 1;
    double m_drivePower = 0, m_loadPower = 0, m_fixedKinetic = 0;

    // Implicit and static solves.
    std::unique_ptr<LinearSystem> m_system;
    WarpedSolver m_warpedSolver = WarpedSolver::Automatic;
    ImplicitSettings m_implicit;
    int m_newtonIterations = 0;
    int m_newtonFactorisations = 0;
    bool m_newtonIterating = false;  // within a Newton step's iterations (rod_contact.cpp)
    double m_loadScale = 1.0;        // the static solver's load stage: gravity and wrenches scaled
    // Within them, per coupling, the normal force that sets its Coulomb limit (lagged by one
    // iterate), or null.
    const std::vector<double>* m_frictionNormals = nullptr;
    bool m_newtonConverged = true;
    Integrator m_stepIntegrator = Integrator::VerletIC;  // of the step in progress, or the last
    // BDF2's history: the nodes at the last Newton step's start, valid while nothing changed the
    // rod from outside and every step since was a Newton step of this dt.
    std::vector<cga::Vec3> m_bdfPositions, m_bdfVelocities;
    double m_bdfDt = 0;
    bool m_bdfValid = false;
    bool m_lastStepBdf2 = false;

    RodDiagnostics m_diagnostics;
    std::string m_error;
};

}  // namespace cgarods
