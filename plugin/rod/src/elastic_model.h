// The elastic model of a rod (private: not installed): what turns the nodes' state into elastic
// forces, an energy and, for the implicit and static solvers, a tangent stiffness. One
// implementation a file:
//   elastic_linear.cpp       Warping::None, the paper's linear model: K once, f = -K (x - x0)
//   elastic_per_vertex.cpp   Warping::PerVertex, stiffness warping (Mueller et al. 2002)
//   elastic_per_element.cpp  Warping::PerElement, corotational elements
//
// A later Cosserat rod fits the same seam. Its nodes are already motors (NodeState::screws
// gives each node's frame with its location), so it reads the rotational DOFs from there; it
// writes torques per node into `torque`, which the rod passes when rotationalDofs() is true
// (today's models have none and never get one; the integrators then add the elastic torque
// to the node's angular acceleration where they add the external torque today: that change is
// the Cosserat issue's, not done here). Its tangent is block-tridiagonal in 6 x 6 node blocks:
// pattern() gives it as a BlockMatrix3 with two block rows per node (translation, rotation),
// each 6 x 6 block four 3 x 3 ones, and tangent() its values in that pattern. The implicit
// solver maps blocks to free DOFs through the pattern, so it needs only the DOF count per node.
#pragma once

#include <memory>
#include <vector>

#include "cga/elements.h"
#include "cgarods/rod/fem.h"

namespace cgarods {

class RodSettings;

/// The nodes' present state as an elastic model reads it (world frame). Transient.
struct NodeState {
    const std::vector<cga::Motor>& screws;  ///< each node's screw: frame and location S e0 ~S
    const std::vector<cga::Vec3>& x;        ///< positions, m
    const std::vector<cga::Vec3>& v;        ///< linear velocities, m/s
};

/// Elastic forces, energy and tangent of a rod (see the top of this file).
class ElasticModel {
public:
    virtual ~ElasticModel() = default;

    /// Elastic forces plus stiffness-proportional damping (beta in s, >= 0; 0 for none) at
    /// `state`, world frame, into `force` (one per node, overwritten, N) and, for a model with
    /// rotational DOFs, torques about the nodes into `torque` (N m; null otherwise). Returns the
    /// elastic energy in J. Extracts the model's rotations at `state` first (each warm-started
    /// from the last), unless `extractRotations` is false: then it uses those of the last
    /// extraction, which must have been at this state (refreshRotations).
    virtual double forces(const NodeState& state, double beta, std::vector<cga::Vec3>& force,
                          std::vector<cga::Vec3>* torque, bool extractRotations) = 0;
    /// The rotation extraction of forces() alone, at `state`: the warm starts move on as if
    /// forces() had run there. A rod whose couplings end calls it instead of evaluating its
    /// forces, so that every later extraction, and so every later state, stays bit for bit what
    /// it was when the batch's end evaluated the forces. Nothing for a model without rotations.
    virtual void refreshRotations(const NodeState&) {}
    /// Whether forces() writes torques: false for the translational models of today.
    virtual bool rotationalDofs() const { return false; }
    /// The block pattern of the tangent (for today's models, K's).
    virtual const BlockMatrix3& pattern() const = 0;
    /// The tangent stiffness at `state`, which must be that of the last forces() call (its
    /// rotations), in pattern()'s blocks, world frame (assembled by this call); nullptr when it is
    /// pattern()'s own constant values, in the placement's rest frame (the linear model).
    /// `exact`: the force's whole derivative, the rotations' included (PerElement; the Newton
    /// solves); otherwise K_R alone, the rotations held (a model without an exact one gives that).
    virtual const double* tangent(const NodeState& state, bool exact) = 0;
    /// The rotations of the last forces() state: per element, per node, or none. Transient.
    virtual const std::vector<cga::Rotor>& rotations() const = 0;
};

/// The model that `settings` ask for, for a rod whose rest positions (world) are `restPositions`
/// and whose placement turns by `placement` (the warm start of every rotation).
std::unique_ptr<ElasticModel> makeElasticModel(const RodSettings& settings, const std::vector<cga::Vec3>& restPositions,
                                               const cga::Rotor& placement);

/// The models, for makeElasticModel (one file each).
std::unique_ptr<ElasticModel> makeLinearModel(const RodSettings& settings, const std::vector<cga::Vec3>& restPositions,
                                              const cga::Rotor& placement);
std::unique_ptr<ElasticModel> makePerVertexModel(const RodSettings& settings, const cga::Rotor& placement);
std::unique_ptr<ElasticModel> makePerElementModel(const RodSettings& settings, const cga::Rotor& placement);

}  // namespace cgarods
