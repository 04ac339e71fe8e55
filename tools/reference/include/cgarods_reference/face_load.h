// Loads on a face of a rod: a total force spread evenly over the face as the consistent nodal
// forces of a uniform traction, the way the beam references (beam.h, elastica.h) apply an end load.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "cga/elements.h"
#include "cgarods/rod/mesh.h"
#include "nodes.h"

namespace cgarods::reference {

/// Consistent nodal forces (node, force in N) of a total force F (N) spread uniformly by area
/// over the boundary faces whose three corners satisfy `onFace`: a third of each face's share at
/// each corner of a linear (3-node) triangle; none at the corners and a third at each midside
/// node of a quadratic (6-node) one (O. C. Zienkiewicz, R. L. Taylor, "The Finite Element
/// Method", vol. 1, the consistent load of a uniform traction). In increasing node order.
std::vector<std::pair<int, cga::Vec3>> faceForces(const TetMesh& mesh, const NodePredicate& onFace, const cga::Vec3& F);

/// faceForces on the tip face x = L (atTip).
std::vector<std::pair<int, cga::Vec3>> tipFaceForces(const TetMesh& mesh, double length, const cga::Vec3& F);

/// Nodal forces as one vector of 3 n entries (x, y, z of node 0, then node 1, ...).
Eigen::VectorXd forceVector(const TetMesh& mesh, const std::vector<std::pair<int, cga::Vec3>>& forces);

}  // namespace cgarods::reference
