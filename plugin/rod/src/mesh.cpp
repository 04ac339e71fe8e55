// Tetrahedral meshes of rods: the straight-rod generator, the TetGen loader, mesh checks,
// midside nodes and boundary faces (see mesh.h for the node order and orientation).
#include "cgarods/rod/mesh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>
#include <unordered_map>
#include <utility>

#include "cga/elements.h"

namespace cgarods {
namespace {

using cga::Vec3;

// Local corners of the midside nodes 4..9, in mesh.h's order.
constexpr int kEdges[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};

// Local index of the midside node between local corners i and j.
constexpr int kMidside[4][4] = {{-1, 4, 6, 7}, {4, -1, 5, 8}, {6, 5, -1, 9}, {7, 8, 9, -1}};

// `tetgen -o2` writes the midside nodes of the edges (2,3), (0,3), (0,1), (1,2), (1,3), (0,2);
// our midside node 4 + m is TetGen's slot kFromTetGen[m].
constexpr int kFromTetGen[6] = {6, 7, 9, 5, 8, 4};

// An element is degenerate when |volume| <= kDegenerate * (mean edge length)^3.
constexpr double kDegenerate = 1e-12;

// Degree-2 Gauss rule of the tetrahedron: 4 points, barycentric (a, b, b, b) and permutations.
constexpr double kGaussA = 0.5854101966249685;
constexpr double kGaussB = 0.1381966011250105;

std::string str(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

std::string str(const Vec3& v) { return "(" + str(v.x) + ", " + str(v.y) + ", " + str(v.z) + ")"; }

double det3(const Vec3& a, const Vec3& b, const Vec3& c) { return cga::dot(a, cga::cross(b, c)); }

// Determinant of the isoparametric map of a quadratic element at the barycentric point l.
double quadraticJacobian(const TetMesh& mesh, const TetNodes& n, const double l[4]) {
    // g[m] = dx/dl_m for N_k = l_k (2 l_k - 1) (corners) and N_ij = 4 l_i l_j (midside)
    Vec3 g[4];
    for (int m = 0; m < 4; ++m) g[m] = (4.0 * l[m] - 1.0) * mesh.nodes[n[m]];
    for (int k = 0; k < 6; ++k) {
        const int i = kEdges[k][0];
        const int j = kEdges[k][1];
        const Vec3& x = mesh.nodes[n[4 + k]];
        g[i] = g[i] + 4.0 * l[j] * x;
        g[j] = g[j] + 4.0 * l[i] * x;
    }
    // l_0 = 1 - l_1 - l_2 - l_3, so the derivative along l_q is g[q] - g[0]
    return det3(g[1] - g[0], g[2] - g[0], g[3] - g[0]);
}

// What is wrong with the shape of an element whose indices are in range; empty if nothing.
std::string elementProblem(const TetMesh& mesh, const TetNodes& n) {
    const Vec3& x0 = mesh.nodes[n[0]];
    const double volume = det3(mesh.nodes[n[1]] - x0, mesh.nodes[n[2]] - x0, mesh.nodes[n[3]] - x0) / 6.0;
    double meanEdge = 0;
    for (const auto& e : kEdges) meanEdge += cga::norm(mesh.nodes[n[e[1]]] - mesh.nodes[n[e[0]]]);
    meanEdge /= 6.0;
    if (!(std::abs(volume) > kDegenerate * meanEdge * meanEdge * meanEdge))
        return "degenerate (volume " + str(volume) + " m^3, mean edge " + str(meanEdge) + " m)";
    if (volume < 0) return "inverted (volume " + str(volume) + " m^3)";
    if (mesh.order != ElementOrder::Quadratic) return {};

    // A midside node far off its edge folds the element although its corners are fine.
    for (int c = 0; c < 4; ++c) {
        double l[4] = {0, 0, 0, 0};
        l[c] = 1;
        const double det = quadraticJacobian(mesh, n, l);
        if (!(det > 0)) return "Jacobian det " + str(det) + " <= 0 at corner " + std::to_string(c);
    }
    for (int p = 0; p < 4; ++p) {
        double l[4] = {kGaussB, kGaussB, kGaussB, kGaussB};
        l[p] = kGaussA;
        const double det = quadraticJacobian(mesh, n, l);
        if (!(det > 0)) return "Jacobian det " + str(det) + " <= 0 at Gauss point " + std::to_string(p);
    }
    return {};
}

// Throws if an element refers to a node that does not exist (the other functions index with it).
void checkIndices(const TetMesh& mesh) {
    const int npe = mesh.nodesPerElement();
    const int count = mesh.nodeCount();
    for (int e = 0; e < mesh.elementCount(); ++e) {
        for (int k = 0; k < npe; ++k) {
            const int node = mesh.elements[e][k];
            if (node < 0 || node >= count)
                throw MeshError("element " + std::to_string(e) + " (0-based): node " + std::to_string(node) +
                                " out of range [0, " + std::to_string(count - 1) + "]");
        }
    }
}

void requirePositive(const char* field, double value) {
    if (!(std::isfinite(value) && value > 0))
        throw std::invalid_argument(std::string("RodMeshSettings.") + field +
                                    " must be finite and > 0 (got " + str(value) + ")");
}

void requireAtLeastOne(const char* field, int value) {
    if (value < 1)
        throw std::invalid_argument(std::string("RodMeshSettings.") + field + " must be >= 1 (got " +
                                    std::to_string(value) + ")");
}

// Whole-token numbers, independent of the C locale; a leading '+' is allowed.
bool parseInteger(const std::string& s, long long& value) {
    const char* begin = s.data();
    const char* end = begin + s.size();
    if (begin != end && *begin == '+') ++begin;
    const auto r = std::from_chars(begin, end, value);
    return r.ec == std::errc() && r.ptr == end;
}

// Returns false unless s is a whole number representable as a double (nan and inf included).
bool parseReal(const std::string& s, double& value) {
    const char* begin = s.data();
    const char* end = begin + s.size();
    if (begin != end && *begin == '+') ++begin;
    const auto r = std::from_chars(begin, end, value);
    return r.ec == std::errc() && r.ptr == end;
}

// The records of a TetGen file: lines split into fields, '#' comments and blank lines skipped.
class RecordReader {
public:
    explicit RecordReader(const std::string& path) : m_path(path), m_in(path) {
        if (!m_in) throw MeshError(path + ": cannot open file");
    }

    // Reads the next record; false at the end of the file.
    bool next() {
        std::string line;
        while (std::getline(m_in, line)) {
            ++m_line;
            const auto hash = line.find('#');
            if (hash != std::string::npos) line.erase(hash);
            std::istringstream fields(line);
            m_fields.clear();
            for (std::string f; fields >> f;) m_fields.push_back(f);
            if (!m_fields.empty()) return true;
        }
        m_fields.clear();
        return false;
    }

    const std::vector<std::string>& fields() const { return m_fields; }
    int line() const { return m_line; }

    // Throws "<path>:<line>: <what>".
    [[noreturn]] void fail(const std::string& what) const {
        throw MeshError(m_path + ":" + std::to_string(m_line) + ": " + what);
    }

    // The header's fields as non-negative ints; fills missing trailing fields with defaults.
    std::vector<int> header(const std::vector<int>& defaults, const std::string& expected) {
        if (!next()) fail("no header, expected '" + expected + "'");
        if (m_fields.size() > defaults.size()) fail("malformed header, expected '" + expected + "'");
        std::vector<int> values = defaults;
        for (size_t i = 0; i < m_fields.size(); ++i) {
            long long v = 0;
            if (!parseInteger(m_fields[i], v) || v < 0 || v > std::numeric_limits<int>::max())
                fail("malformed header: field " + std::to_string(i + 1) + " '" + m_fields[i] +
                     "' is not a count, expected '" + expected + "'");
            values[i] = static_cast<int>(v);
        }
        return values;
    }

    // Parses the index of record i (0-based) and checks it continues the file's numbering.
    int index(int i, int& first, const char* what) {
        long long v = 0;
        if (!parseInteger(m_fields[0], v))
            fail(std::string(what) + " index '" + m_fields[0] + "' is not an integer");
        if (i == 0) {
            if (v != 0 && v != 1)
                fail(std::string("first ") + what + " index is " + m_fields[0] + ", expected 0 or 1");
            first = static_cast<int>(v);
        } else if (v != static_cast<long long>(first) + i) {
            fail(std::string(what) + " index " + m_fields[0] + ", expected " + std::to_string(first + i) +
                 " (indices must be consecutive)");
        }
        return static_cast<int>(v);
    }

    // Fails if a record follows the declared ones.
    void expectEnd(int declared, const char* what) {
        if (next())
            fail("more records than the " + std::to_string(declared) + " " + what +
                 " declared in the header");
    }

private:
    std::string m_path;
    std::ifstream m_in;
    int m_line = 0;
    std::vector<std::string> m_fields;
};

}  // namespace

double cornerVolume(const TetMesh& mesh, int e) {
    const TetNodes& n = mesh.elements.at(static_cast<size_t>(e));
    const Vec3& x0 = mesh.nodes[n[0]];
    return det3(mesh.nodes[n[1]] - x0, mesh.nodes[n[2]] - x0, mesh.nodes[n[3]] - x0) / 6.0;
}

void validate(const TetMesh& mesh) {
    if (mesh.elements.empty()) throw MeshError("mesh has no elements");
    for (int i = 0; i < mesh.nodeCount(); ++i) {
        if (!cga::isFinite(mesh.nodes[i]))
            throw MeshError("node " + std::to_string(i) + " (0-based): non-finite coordinate " +
                            str(mesh.nodes[i]));
    }
    checkIndices(mesh);

    const int npe = mesh.nodesPerElement();
    std::vector<char> used(mesh.nodes.size(), 0);
    for (int e = 0; e < mesh.elementCount(); ++e) {
        const std::string problem = elementProblem(mesh, mesh.elements[e]);
        if (!problem.empty()) throw MeshError("element " + std::to_string(e) + " (0-based): " + problem);
        for (int k = 0; k < npe; ++k) used[mesh.elements[e][k]] = 1;
    }
    for (int i = 0; i < mesh.nodeCount(); ++i) {
        if (!used[i]) throw MeshError("node " + std::to_string(i) + " (0-based): not used by any element");
    }
}

TetMesh toQuadratic(const TetMesh& linear) {
    // already quadratic: nothing to add
    if (linear.order == ElementOrder::Quadratic) return linear;
    checkIndices(linear);

    TetMesh quadratic;
    quadratic.order = ElementOrder::Quadratic;
    quadratic.nodes = linear.nodes;
    quadratic.elements = linear.elements;
    // a tetrahedral mesh has about 1.2 edges per element, plus boundary edges
    std::unordered_map<std::uint64_t, int> midside;
    midside.reserve(2 * linear.elements.size() + 16);
    for (TetNodes& n : quadratic.elements) {
        for (int k = 0; k < 6; ++k) {
            const int a = std::min(n[kEdges[k][0]], n[kEdges[k][1]]);
            const int b = std::max(n[kEdges[k][0]], n[kEdges[k][1]]);
            const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
            const auto inserted = midside.emplace(key, quadratic.nodeCount());
            if (inserted.second) quadratic.nodes.push_back(0.5 * (linear.nodes[a] + linear.nodes[b]));
            n[4 + k] = inserted.first->second;
        }
    }
    return quadratic;
}

std::vector<FaceNodes> boundaryFaces(const TetMesh& mesh) {
    checkIndices(mesh);

    // Local corners of the face opposite corner k.
    static constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
    struct Face {
        std::array<int, 3> key;  // sorted node indices
        int element;
        int face;
    };
    std::vector<Face> faces;
    faces.reserve(4 * mesh.elements.size());
    for (int e = 0; e < mesh.elementCount(); ++e) {
        for (int f = 0; f < 4; ++f) {
            const TetNodes& n = mesh.elements[e];
            std::array<int, 3> key = {n[kFaces[f][0]], n[kFaces[f][1]], n[kFaces[f][2]]};
            std::sort(key.begin(), key.end());
            faces.push_back({key, e, f});
        }
    }
    // Sorting groups equal faces; the ones that occur once are the boundary.
    std::sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) {
        return a.key != b.key ? a.key < b.key : a.element * 4 + a.face < b.element * 4 + b.face;
    });
    std::vector<std::pair<int, int>> single;
    for (size_t i = 0; i < faces.size();) {
        size_t j = i + 1;
        while (j < faces.size() && faces[j].key == faces[i].key) ++j;
        if (j == i + 1) single.emplace_back(faces[i].element, faces[i].face);
        i = j;
    }
    std::sort(single.begin(), single.end());

    const bool quadratic = mesh.order == ElementOrder::Quadratic;
    std::vector<FaceNodes> out;
    out.reserve(single.size());
    for (const auto& [e, f] : single) {
        const TetNodes& n = mesh.elements[e];
        int l[3] = {kFaces[f][0], kFaces[f][1], kFaces[f][2]};
        const Vec3& a = mesh.nodes[n[l[0]]];
        const Vec3 normal = cga::cross(mesh.nodes[n[l[1]]] - a, mesh.nodes[n[l[2]]] - a);
        // the element's 4th corner (local index f) must lie behind the face
        if (cga::dot(normal, mesh.nodes[n[f]] - a) > 0) std::swap(l[1], l[2]);
        FaceNodes face = {n[l[0]], n[l[1]], n[l[2]], -1, -1, -1};
        if (quadratic) {
            face[3] = n[kMidside[l[0]][l[1]]];
            face[4] = n[kMidside[l[1]][l[2]]];
            face[5] = n[kMidside[l[2]][l[0]]];
        }
        out.push_back(face);
    }
    return out;
}

TetMesh generateRod(const RodMeshSettings& settings) {
    requirePositive("length", settings.length);
    requirePositive("width", settings.width);
    if (settings.section == CrossSection::Rectangle) requirePositive("height", settings.height);  // a circle has none
    requireAtLeastOne("cellsAlong", settings.cellsAlong);
    requireAtLeastOne("cellsAcross", settings.cellsAcross);
    if (settings.section != CrossSection::Rectangle && settings.section != CrossSection::Circle)
        throw std::invalid_argument("RodMeshSettings.section must be Rectangle or Circle");
    if (settings.order != ElementOrder::Linear && settings.order != ElementOrder::Quadratic)
        throw std::invalid_argument("RodMeshSettings.order must be Linear or Quadratic");

    const int na = settings.cellsAlong;
    const int nc = settings.cellsAcross;
    const long long side = nc + 1;
    // in double, as the products of two ints overflow 64 bits; quadratic meshes add up to 7
    // edge nodes per grid node
    const double gridNodes = (na + 1.0) * side * side;
    const double maxInt = std::numeric_limits<int>::max();
    if (8.0 * gridNodes > maxInt || 6.0 * na * nc * nc > maxInt)
        throw std::invalid_argument("RodMeshSettings: cellsAlong " + std::to_string(na) +
                                    " and cellsAcross " + std::to_string(nc) +
                                    " are too many cells for int indices");

    TetMesh mesh;
    mesh.nodes.reserve(static_cast<size_t>(gridNodes));
    const double r = 0.5 * settings.width;
    for (int i = 0; i <= na; ++i) {
        const double x = settings.length * i / na;
        for (int j = 0; j <= nc; ++j) {
            for (int k = 0; k <= nc; ++k) {
                const double u = -1.0 + 2.0 * j / nc;
                const double v = -1.0 + 2.0 * k / nc;
                if (settings.section == CrossSection::Rectangle) {
                    mesh.nodes.push_back({x, 0.5 * settings.width * u, 0.5 * settings.height * v});
                } else {
                    // elliptical grid map of the square [-1, 1]^2 onto the unit disk
                    mesh.nodes.push_back(
                        {x, r * u * std::sqrt(1.0 - 0.5 * v * v), r * v * std::sqrt(1.0 - 0.5 * u * u)});
                }
            }
        }
    }

    // Kuhn's split: one tetrahedron per order of the axes, on the path from corner (0,0,0) to
    // (1,1,1) that steps along the axes in that order. Every face diagonal then runs from the
    // face's lowest to its highest corner, so neighbouring cells agree.
    static constexpr int kAxisOrders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                              {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    const long long stride[3] = {side * side, side, 1};
    mesh.elements.reserve(static_cast<size_t>(6LL * na * nc * nc));
    for (int i = 0; i < na; ++i) {
        for (int j = 0; j < nc; ++j) {
            for (int k = 0; k < nc; ++k) {
                const long long base = i * stride[0] + j * stride[1] + k;
                for (const auto& axes : kAxisOrders) {
                    TetNodes n;
                    n.fill(-1);
                    long long node = base;
                    n[0] = static_cast<int>(node);
                    for (int s = 0; s < 3; ++s) {
                        node += stride[axes[s]];
                        n[s + 1] = static_cast<int>(node);
                    }
                    // half of the axis orders are odd permutations: swap two corners
                    mesh.elements.push_back(n);
                    if (cornerVolume(mesh, mesh.elementCount() - 1) < 0)
                        std::swap(mesh.elements.back()[1], mesh.elements.back()[2]);
                }
            }
        }
    }
    if (settings.order == ElementOrder::Quadratic) return toQuadratic(mesh);
    return mesh;
}

namespace {

// TetGen's .node file into mesh.nodes; the line of each node (for messages) into `nodeLines` and
// the file's first index (0 or 1) into `first`. Returns the number of points.
int readTetGenNodes(const std::string& nodeFile, TetMesh& mesh, std::vector<int>& nodeLines, int& first) {
    // .node: "<#points> <dimension> <#attributes> <#boundary markers>", then
    // "<index> x y z [attributes] [marker]"
    RecordReader nodes(nodeFile);
    const std::vector<int> nodeHeader =
        nodes.header({0, 3, 0, 0}, "<#points> <dimension 3> <#attributes> <#boundary markers 0|1>");
    const int pointCount = nodeHeader[0];
    if (pointCount == 0) nodes.fail("no points (points in a .poly file are not supported)");
    if (nodeHeader[1] != 3) nodes.fail("dimension " + std::to_string(nodeHeader[1]) + ", expected 3");
    if (nodeHeader[3] > 1)
        nodes.fail("boundary markers " + std::to_string(nodeHeader[3]) + ", expected 0 or 1");
    const size_t nodeFields = 4 + static_cast<size_t>(nodeHeader[2]) + nodeHeader[3];
    // a corrupt header must not allocate gigabytes up front
    mesh.nodes.reserve(std::min(pointCount, 1 << 20));
    nodeLines.reserve(mesh.nodes.capacity());
    first = 0;
    for (int i = 0; i < pointCount; ++i) {
        if (!nodes.next())
            nodes.fail("end of file after " + std::to_string(i) + " of the " + std::to_string(pointCount) +
                       " points declared in the header");
        const auto& f = nodes.fields();
        if (f.size() < nodeFields)
            nodes.fail("malformed node: " + std::to_string(f.size()) + " fields, expected " +
                       std::to_string(nodeFields) + " (<index> x y z, " + std::to_string(nodeHeader[2]) +
                       " attributes, " + std::to_string(nodeHeader[3]) + " markers)");
        const std::string id = std::to_string(nodes.index(i, first, "node"));
        double c[3];
        for (int d = 0; d < 3; ++d) {
            if (!parseReal(f[1 + d], c[d]))
                nodes.fail("node " + id + ": coordinate " + std::to_string(d + 1) + " '" + f[1 + d] +
                           "' is not a number (or out of the range of double)");
        }
        const Vec3 x = {c[0], c[1], c[2]};
        if (!cga::isFinite(x)) nodes.fail("node " + id + ": non-finite coordinate " + str(x));
        mesh.nodes.push_back(x);
        nodeLines.push_back(nodes.line());
    }
    nodes.expectEnd(pointCount, "points");
    return pointCount;
}

// TetGen's .ele file into mesh.elements and mesh.order, node indices checked against the
// pointCount nodes numbered from `first`; marks the nodes the elements use in `used`.
void readTetGenElements(const std::string& eleFile, TetMesh& mesh, int pointCount, int first, std::vector<char>& used) {
    // .ele: "<#tetrahedra> <nodes per tetrahedron> <#attributes>", then
    // "<index> n1 ... nK [attributes]"
    RecordReader eles(eleFile);
    const std::vector<int> eleHeader =
        eles.header({0, 4, 0}, "<#tetrahedra> <nodes per tetrahedron 4|10> <#attributes>");
    const int elementCount = eleHeader[0];
    const int npe = eleHeader[1];
    if (elementCount == 0) eles.fail("no tetrahedra");
    if (npe != 4 && npe != 10) eles.fail(std::to_string(npe) + " nodes per tetrahedron, expected 4 or 10");
    mesh.order = npe == 4 ? ElementOrder::Linear : ElementOrder::Quadratic;
    const size_t eleFields = 1 + static_cast<size_t>(npe) + eleHeader[2];
    const long long lo = first;
    const long long hi = static_cast<long long>(first) + pointCount - 1;
    const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    mesh.elements.reserve(std::min(elementCount, 1 << 20));
    used.assign(mesh.nodes.size(), 0);
    int firstElement = 0;
    for (int e = 0; e < elementCount; ++e) {
        if (!eles.next())
            eles.fail("end of file after " + std::to_string(e) + " of the " + std::to_string(elementCount) +
                      " tetrahedra declared in the header");
        const auto& f = eles.fields();
        if (f.size() < eleFields)
            eles.fail("malformed tetrahedron: " + std::to_string(f.size()) + " fields, expected " +
                      std::to_string(eleFields) + " (<index>, " + std::to_string(npe) + " nodes, " +
                      std::to_string(eleHeader[2]) + " attributes)");
        const std::string id = std::to_string(eles.index(e, firstElement, "element"));
        TetNodes file;
        file.fill(-1);
        for (int k = 0; k < npe; ++k) {
            long long v = 0;
            if (!parseInteger(f[1 + k], v))
                eles.fail("element " + id + ": node '" + f[1 + k] + "' is not an integer");
            if (v < lo || v > hi)
                eles.fail("element " + id + ": node " + std::to_string(v) + " out of range " + range);
            file[k] = static_cast<int>(v - first);
        }
        TetNodes n = file;
        if (npe == 10) {
            for (int m = 0; m < 6; ++m) n[4 + m] = file[kFromTetGen[m]];
        }
        const std::string problem = elementProblem(mesh, n);
        if (!problem.empty()) eles.fail("element " + id + ": " + problem);
        for (int k = 0; k < npe; ++k) used[n[k]] = 1;
        mesh.elements.push_back(n);
    }
    eles.expectEnd(elementCount, "tetrahedra");
}

}  // namespace

TetMesh loadTetGen(const std::string& nodeFile, const std::string& eleFile) {
    TetMesh mesh;
    std::vector<int> nodeLines;
    int first = 0;
    const int pointCount = readTetGenNodes(nodeFile, mesh, nodeLines, first);
    std::vector<char> used;
    readTetGenElements(eleFile, mesh, pointCount, first, used);
    for (int i = 0; i < pointCount; ++i) {
        if (!used[i])
            throw MeshError(nodeFile + ":" + std::to_string(nodeLines[i]) + ": node " +
                            std::to_string(first + i) + ": not used by any element");
    }
    return mesh;
}

}  // namespace cgarods
