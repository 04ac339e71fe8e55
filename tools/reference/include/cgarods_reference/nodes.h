// Node selectors of the rods that tests and tools make: the clamped root face, the tip face,
// a plane, a box; by rest position, so a selection does not move with the rod.
#pragma once

#include <functional>
#include <vector>

#include "cga/elements.h"
#include "cgarods/rod/mesh.h"
#include "cgarods/rod/rod.h"

namespace cgarods::reference {

/// Whether a rest position is selected.
using NodePredicate = std::function<bool(const cga::Vec3&)>;

/// How far from a face's plane a node on it may lie, m: generated meshes put them on it exactly,
/// so any small number does.
constexpr double kFaceTolerance = 1e-9;

/// The root face of a rod along +x from x = 0: x < eps.
NodePredicate atRoot(double eps = kFaceTolerance);
/// The tip face of a rod along +x of length L: x > L - eps.
NodePredicate atTip(double length, double eps = kFaceTolerance);
/// The plane x = x0: |x - x0| < eps.
NodePredicate onPlaneX(double x0, double eps = kFaceTolerance);
/// The closed box lo <= p <= hi (componentwise).
NodePredicate inBox(const cga::Vec3& lo, const cga::Vec3& hi);

/// The mesh's nodes whose position satisfies `pred`, in increasing order.
std::vector<int> nodesWhere(const TetMesh& mesh, const NodePredicate& pred);
/// The rod's nodes whose rest position (Rod::restPosition, world) satisfies `pred`, in order.
std::vector<int> restNodesWhere(const Rod& rod, const NodePredicate& pred);

/// The mean of some of the positions x (nodes not empty).
cga::Vec3 meanPosition(const std::vector<cga::Vec3>& x, const std::vector<int>& nodes);

}  // namespace cgarods::reference
