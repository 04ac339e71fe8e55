// Tetrahedral meshes of rods: a generator for straight rods and a loader for TetGen files.
//
// Node order of a quadratic (10-node) tetrahedron: the corners 0-3, then the midside nodes of
// the edges (0,1), (1,2), (0,2), (0,3), (1,3), (2,3) (VTK's order). Every element is positively
// oriented: det[x1 - x0, x2 - x0, x3 - x0] > 0.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "cga/types.h"

namespace cgarods {

/// Element order: linear 4-node or quadratic 10-node tetrahedra.
enum class ElementOrder { Linear = 1, Quadratic = 2 };

/// Nodes of one element: the first 4 or 10 are used (TetMesh::nodesPerElement), the rest ignored.
using TetNodes = std::array<int, 10>;

/// A tetrahedral mesh: rest positions (m) and elements.
struct TetMesh {
    /// Order of every element.
    ElementOrder order = ElementOrder::Linear;
    /// Rest positions of the nodes, m.
    std::vector<cga::Vec3> nodes;
    /// Node indices (0-based) of each element.
    std::vector<TetNodes> elements;

    /// 4 or 10.
    int nodesPerElement() const { return order == ElementOrder::Linear ? 4 : 10; }
    int nodeCount() const { return static_cast<int>(nodes.size()); }
    int elementCount() const { return static_cast<int>(elements.size()); }
};

/// A mesh file or mesh that cannot be used. what() names the file and line, the element or
/// the node: "rod.1.ele:7: element 5: node 812 out of range [1, 811]".
class MeshError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Cross-section of a generated rod.
enum class CrossSection { Rectangle, Circle };

/// Settings of a straight rod along +x from the origin, centred on the x axis.
struct RodMeshSettings {
    /// Length along x in m, > 0. Usually 1.
    double length = 1.0;
    /// Section size along y in m, > 0; the diameter of a Circle.
    double width = 0.1;
    /// Section size along z in m, > 0 (Rectangle only; a Circle ignores it).
    double height = 0.1;
    CrossSection section = CrossSection::Rectangle;
    /// Cells (hexahedra) along x, >= 1.
    int cellsAlong = 20;
    /// Cells across each of y and z, >= 1 (a Circle's square grid is mapped onto the disk).
    int cellsAcross = 2;
    ElementOrder order = ElementOrder::Linear;
};

/// Generates a rod: a grid of hexahedra, each split into 6 tetrahedra along its diagonal from
/// the lowest to the highest corner (Kuhn's split, conforming between neighbours). Quadratic
/// meshes get midside nodes at the edge midpoints. Throws std::invalid_argument naming the bad
/// field.
TetMesh generateRod(const RodMeshSettings& settings);

/// Loads TetGen's NAME.node and NAME.ele (4-node, or 10-node from `tetgen -o2`; 0- or 1-based
/// indices; '#' comments; attributes and boundary markers are read past). Throws MeshError
/// naming the file and line on: a malformed line, a non-finite coordinate, a node index out of
/// range, a degenerate or inverted element, a node that no element uses.
TetMesh loadTetGen(const std::string& nodeFile, const std::string& eleFile);

/// Checks a mesh (at least one element, index ranges, unused nodes, non-finite coordinates,
/// degenerate or inverted elements, for quadratic elements at the corners and the 4 Gauss points
/// of the element's Jacobian). Throws MeshError naming the element or node (0-based).
void validate(const TetMesh& mesh);

/// The same mesh with quadratic elements: one new node at the midpoint of every edge, appended
/// after the corners in order of first appearance. A quadratic mesh is returned unchanged.
TetMesh toQuadratic(const TetMesh& linear);

/// A boundary face: 3 corner nodes ordered so that the normal (right hand) points out of the
/// mesh, then for quadratic meshes the midside nodes of the edges (0,1), (1,2), (2,0) (else -1).
using FaceNodes = std::array<int, 6>;

/// The faces that belong to exactly one element, outward oriented.
std::vector<FaceNodes> boundaryFaces(const TetMesh& mesh);

/// Signed volume of the corner tetrahedron of element e: det[x1 - x0, x2 - x0, x3 - x0] / 6.
double cornerVolume(const TetMesh& mesh, int e);

}  // namespace cgarods
