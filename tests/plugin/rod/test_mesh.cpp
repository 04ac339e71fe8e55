// Tests of the rod meshes (cgarods/rod/mesh.h): the generator against exact volumes and closed
// surfaces, the TetGen loader against round trips and a real `tetgen` run, and every rejected
// input against the message it must give.
#include "cgarods/rod/mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cga/elements.h"

namespace {

using namespace cgarods;
using cga::Vec3;
namespace fs = std::filesystem;

const double kPi = std::acos(-1.0);

// Local corners of the midside nodes 4..9 (mesh.h's order).
constexpr int kEdges[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};

// TetGen's -o2 slots 4..9 hold the midsides of (2,3), (0,3), (0,1), (1,2), (1,3), (0,2): our
// midside node 4 + m goes to slot kToTetGen[m].
constexpr int kToTetGen[6] = {6, 7, 9, 5, 8, 4};

fs::path scratchDir() {
    static const fs::path dir = [] {
        const fs::path d = fs::path(CGAROD_TEST_TMP) / "mesh";
        fs::create_directories(d);
        return d;
    }();
    return dir;
}

// Writes a text file in the scratch directory and returns its path.
std::string writeFile(const std::string& name, const std::vector<std::string>& lines) {
    const fs::path path = scratchDir() / name;
    std::ofstream out(path);
    for (const std::string& line : lines) out << line << '\n';
    return path.string();
}

// Writes NAME.node and NAME.ele as TetGen does (10-node elements in TetGen's order), with
// indices from `first`, a comment, attributes and boundary markers.
void writeTetGen(const TetMesh& mesh, const std::string& name, int first) {
    char buf[128];
    std::vector<std::string> node = {"# written by test_mesh.cpp",
                                     std::to_string(mesh.nodeCount()) + " 3 1 1"};
    for (int i = 0; i < mesh.nodeCount(); ++i) {
        const Vec3& x = mesh.nodes[i];
        std::snprintf(buf, sizeof buf, "%d %.17g %.17g %.17g 0.5 %d", first + i, x.x, x.y, x.z, i % 2);
        node.push_back(buf);
    }
    writeFile(name + ".node", node);

    const int npe = mesh.nodesPerElement();
    std::vector<std::string> ele = {"# written by test_mesh.cpp",
                                    std::to_string(mesh.elementCount()) + " " + std::to_string(npe) + " 1"};
    for (int e = 0; e < mesh.elementCount(); ++e) {
        const TetNodes& n = mesh.elements[e];
        TetNodes file = n;
        if (npe == 10) {
            for (int m = 0; m < 6; ++m) file[kToTetGen[m]] = n[4 + m];
        }
        std::string line = std::to_string(first + e);
        for (int k = 0; k < npe; ++k) line += " " + std::to_string(first + file[k]);
        ele.push_back(line + " 7  # region");
    }
    writeFile(name + ".ele", ele);
}

TetMesh loadScratch(const std::string& name) {
    return loadTetGen((scratchDir() / (name + ".node")).string(), (scratchDir() / (name + ".ele")).string());
}

// Runs f and checks that it throws MeshError with every one of `parts` in its message.
void expectMeshError(const std::function<void()>& f, const std::vector<std::string>& parts) {
    try {
        f();
        ADD_FAILURE() << "no MeshError thrown";
    } catch (const MeshError& e) {
        const std::string what = e.what();
        for (const std::string& p : parts)
            EXPECT_NE(what.find(p), std::string::npos) << "message: " << what << "\nlacks: " << p;
    }
}

void expectInvalidArgument(const RodMeshSettings& s, const std::vector<std::string>& parts) {
    try {
        generateRod(s);
        ADD_FAILURE() << "no std::invalid_argument thrown";
    } catch (const std::invalid_argument& e) {
        const std::string what = e.what();
        for (const std::string& p : parts)
            EXPECT_NE(what.find(p), std::string::npos) << "message: " << what << "\nlacks: " << p;
    }
}

double meshVolume(const TetMesh& mesh) {
    double v = 0;
    for (int e = 0; e < mesh.elementCount(); ++e) v += cornerVolume(mesh, e);
    return v;
}

double minVolume(const TetMesh& mesh) {
    double v = INFINITY;
    for (int e = 0; e < mesh.elementCount(); ++e) v = std::min(v, cornerVolume(mesh, e));
    return v;
}

bool allNodesUsed(const TetMesh& mesh) {
    std::vector<char> used(mesh.nodes.size(), 0);
    for (const TetNodes& n : mesh.elements)
        for (int k = 0; k < mesh.nodesPerElement(); ++k) used[n[k]] = 1;
    return std::all_of(used.begin(), used.end(), [](char u) { return u != 0; });
}

double maxMidsideError(const TetMesh& mesh) {
    double err = 0;
    for (const TetNodes& n : mesh.elements)
        for (int m = 0; m < 6; ++m) {
            const Vec3 mid = 0.5 * (mesh.nodes[n[kEdges[m][0]]] + mesh.nodes[n[kEdges[m][1]]]);
            err = std::max(err, cga::norm(mesh.nodes[n[4 + m]] - mid));
        }
    return err;
}

// The boundary is a closed, outward surface: its area vectors cancel and the divergence
// theorem, V = 1/3 sum (centroid . n) A, gives back the mesh volume.
void expectClosedOutwardSurface(const TetMesh& mesh, double size) {
    const std::vector<FaceNodes> faces = boundaryFaces(mesh);
    ASSERT_FALSE(faces.empty());
    Vec3 areaSum;
    double divergenceVolume = 0;
    double midsideErr = 0;
    for (const FaceNodes& f : faces) {
        const Vec3& a = mesh.nodes[f[0]];
        const Vec3& b = mesh.nodes[f[1]];
        const Vec3& c = mesh.nodes[f[2]];
        const Vec3 area = 0.5 * cga::cross(b - a, c - a);
        areaSum = areaSum + area;
        divergenceVolume += cga::dot((1.0 / 3.0) * (a + b + c), area) / 3.0;
        if (mesh.order == ElementOrder::Quadratic) {
            midsideErr = std::max(midsideErr, cga::norm(mesh.nodes[f[3]] - 0.5 * (a + b)));
            midsideErr = std::max(midsideErr, cga::norm(mesh.nodes[f[4]] - 0.5 * (b + c)));
            midsideErr = std::max(midsideErr, cga::norm(mesh.nodes[f[5]] - 0.5 * (c + a)));
        } else {
            EXPECT_EQ(f[3], -1);
            EXPECT_EQ(f[4], -1);
            EXPECT_EQ(f[5], -1);
        }
    }
    EXPECT_LT(cga::norm(areaSum), 1e-13 * size * size);
    const double volume = meshVolume(mesh);
    EXPECT_NEAR(divergenceVolume, volume, 1e-12 * volume);
    EXPECT_LT(midsideErr, 1e-15 * size);
}

// Edges of a grid of a x c x c cells split by Kuhn: 3 axis, 3 face diagonal and 1 body
// diagonal families.
long long kuhnEdgeCount(long long a, long long c) {
    const long long axis = a * (c + 1) * (c + 1) + 2 * (a + 1) * c * (c + 1);
    const long long faces = (a + 1) * c * c + 2 * a * c * (c + 1);
    return axis + faces + a * c * c;
}

RodMeshSettings rod(CrossSection section, ElementOrder order, int along, int across) {
    RodMeshSettings s;
    s.length = 0.8;
    s.width = 0.06;
    s.height = 0.04;
    s.section = section;
    s.order = order;
    s.cellsAlong = along;
    s.cellsAcross = across;
    return s;
}

// --- generateRod ------------------------------------------------------------------------------

TEST(GenerateRod, RectangleLinearCountsVolumeAndSurface) {
    const RodMeshSettings s = rod(CrossSection::Rectangle, ElementOrder::Linear, 5, 3);
    const TetMesh mesh = generateRod(s);
    EXPECT_EQ(mesh.order, ElementOrder::Linear);
    EXPECT_EQ(mesh.nodeCount(), 6 * 4 * 4);
    EXPECT_EQ(mesh.elementCount(), 6 * 5 * 3 * 3);
    EXPECT_NO_THROW(validate(mesh));
    EXPECT_TRUE(allNodesUsed(mesh));
    EXPECT_GT(minVolume(mesh), 0);
    for (const TetNodes& n : mesh.elements)
        for (int k = 4; k < 10; ++k) EXPECT_EQ(n[k], -1);
    EXPECT_NEAR(meshVolume(mesh), s.length * s.width * s.height, 1e-12 * s.length * s.width * s.height);

    // Each of the 2 ends has c^2 squares, each of the 4 sides a*c, and every square 2 triangles:
    // 2 * 2 * (2 a c + c^2).
    EXPECT_EQ(boundaryFaces(mesh).size(), 2u * 2u * (5u * 3u * 2u + 3u * 3u));
    expectClosedOutwardSurface(mesh, s.length);

    // the extent is the box of the settings
    double lo[3] = {INFINITY, INFINITY, INFINITY};
    double hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (const Vec3& x : mesh.nodes) {
        const double c[3] = {x.x, x.y, x.z};
        for (int d = 0; d < 3; ++d) {
            lo[d] = std::min(lo[d], c[d]);
            hi[d] = std::max(hi[d], c[d]);
        }
    }
    EXPECT_DOUBLE_EQ(lo[0], 0.0);
    EXPECT_DOUBLE_EQ(hi[0], s.length);
    EXPECT_DOUBLE_EQ(lo[1], -0.5 * s.width);
    EXPECT_DOUBLE_EQ(hi[1], 0.5 * s.width);
    EXPECT_DOUBLE_EQ(lo[2], -0.5 * s.height);
    EXPECT_DOUBLE_EQ(hi[2], 0.5 * s.height);
}

TEST(GenerateRod, RectangleQuadraticSharesMidsideNodes) {
    const RodMeshSettings s = rod(CrossSection::Rectangle, ElementOrder::Quadratic, 4, 2);
    const TetMesh mesh = generateRod(s);
    EXPECT_EQ(mesh.order, ElementOrder::Quadratic);
    // one node per grid point and one per edge: no edge gets two midside nodes
    EXPECT_EQ(mesh.nodeCount(), 5 * 3 * 3 + kuhnEdgeCount(4, 2));
    EXPECT_EQ(mesh.elementCount(), 6 * 4 * 2 * 2);
    EXPECT_NO_THROW(validate(mesh));
    EXPECT_TRUE(allNodesUsed(mesh));
    EXPECT_GT(minVolume(mesh), 0);
    EXPECT_LT(maxMidsideError(mesh), 1e-15);
    EXPECT_NEAR(meshVolume(mesh), s.length * s.width * s.height, 1e-12 * s.length * s.width * s.height);
    EXPECT_EQ(boundaryFaces(mesh).size(), 2u * 2u * (4u * 2u * 2u + 2u * 2u));
    expectClosedOutwardSurface(mesh, s.length);

    // the corner mesh is the linear one
    RodMeshSettings linear = s;
    linear.order = ElementOrder::Linear;
    const TetMesh corners = generateRod(linear);
    ASSERT_EQ(corners.elementCount(), mesh.elementCount());
    for (int e = 0; e < mesh.elementCount(); ++e)
        for (int k = 0; k < 4; ++k) EXPECT_EQ(mesh.elements[e][k], corners.elements[e][k]);
}

TEST(GenerateRod, GridIsConformingByEulerCharacteristic) {
    // V - E + F - T = 1 for a triangulated ball: fails if neighbouring cells split a shared
    // face along different diagonals (extra edges and faces).
    for (CrossSection section : {CrossSection::Rectangle, CrossSection::Circle}) {
        const TetMesh mesh = generateRod(rod(section, ElementOrder::Linear, 3, 4));
        std::set<std::pair<int, int>> edges;
        std::map<std::array<int, 3>, int> faces;
        for (const TetNodes& n : mesh.elements) {
            for (const auto& e : kEdges) edges.insert(std::minmax(n[e[0]], n[e[1]]));
            for (int f = 0; f < 4; ++f) {
                std::array<int, 3> key;
                for (int k = 0, j = 0; k < 4; ++k)
                    if (k != f) key[j++] = n[k];
                std::sort(key.begin(), key.end());
                ++faces[key];
            }
        }
        int single = 0;
        for (const auto& f : faces) {
            EXPECT_LE(f.second, 2);
            single += f.second == 1;
        }
        EXPECT_EQ(static_cast<long long>(edges.size()), kuhnEdgeCount(3, 4));
        EXPECT_EQ(mesh.nodeCount() - static_cast<int>(edges.size()) + static_cast<int>(faces.size()) -
                      mesh.elementCount(),
                  1);
        EXPECT_EQ(static_cast<size_t>(single), boundaryFaces(mesh).size());
    }
}

TEST(GenerateRod, CircleVolumeConvergesToCylinder) {
    // The section is a polygon inscribed in the circle, so the volume is below pi r^2 L and
    // the error shrinks as the grid is refined.
    const double r = 0.03;
    const double exact = kPi * r * r * 0.8;
    double previousError = 1;
    for (int across : {2, 4, 8, 16, 32}) {
        const RodMeshSettings s = rod(CrossSection::Circle, ElementOrder::Linear, 2, across);
        const TetMesh mesh = generateRod(s);
        const double error = (exact - meshVolume(mesh)) / exact;
        RecordProperty("circle_volume_rel_error_cellsAcross_" + std::to_string(across),
                       std::to_string(error));
        EXPECT_GT(error, 0) << "cellsAcross " << across;
        EXPECT_LT(error, previousError) << "cellsAcross " << across;
        if (across == 8) {
            EXPECT_LT(error, 0.03);
        }
        previousError = error;

        EXPECT_EQ(mesh.nodeCount(), 3 * (across + 1) * (across + 1));
        EXPECT_EQ(mesh.elementCount(), 6 * 2 * across * across);
        EXPECT_GT(minVolume(mesh), 0);
        EXPECT_NO_THROW(validate(mesh));
        for (const Vec3& x : mesh.nodes) EXPECT_LE(std::hypot(x.y, x.z), r * (1 + 1e-14));
        EXPECT_EQ(boundaryFaces(mesh).size(), 2u * 2u * (2u * across * 2u + across * across));
        expectClosedOutwardSurface(mesh, s.length);
    }
    EXPECT_LT(previousError, 0.002);
}

TEST(GenerateRod, CircleQuadratic) {
    const RodMeshSettings s = rod(CrossSection::Circle, ElementOrder::Quadratic, 3, 4);
    const TetMesh mesh = generateRod(s);
    EXPECT_EQ(mesh.nodeCount(), 4 * 5 * 5 + kuhnEdgeCount(3, 4));
    EXPECT_EQ(mesh.elementCount(), 6 * 3 * 4 * 4);
    EXPECT_NO_THROW(validate(mesh));
    EXPECT_TRUE(allNodesUsed(mesh));
    EXPECT_LT(maxMidsideError(mesh), 1e-15);
    expectClosedOutwardSurface(mesh, s.length);
    // same corners as the linear mesh, so the same volume
    RodMeshSettings linear = s;
    linear.order = ElementOrder::Linear;
    EXPECT_NEAR(meshVolume(mesh), meshVolume(generateRod(linear)), 1e-15);
}

TEST(GenerateRod, SingleCellAcross) {
    for (CrossSection section : {CrossSection::Rectangle, CrossSection::Circle}) {
        const TetMesh mesh = generateRod(rod(section, ElementOrder::Linear, 1, 1));
        EXPECT_EQ(mesh.nodeCount(), 8);
        EXPECT_EQ(mesh.elementCount(), 6);
        EXPECT_NO_THROW(validate(mesh));
        EXPECT_EQ(boundaryFaces(mesh).size(), 12u);
        expectClosedOutwardSurface(mesh, 0.8);
    }
    // a circle on one cell is the inscribed square, side r sqrt(2)
    const double r = 0.03;
    const TetMesh square = generateRod(rod(CrossSection::Circle, ElementOrder::Linear, 1, 1));
    EXPECT_NEAR(meshVolume(square), 2 * r * r * 0.8, 1e-15);
}

TEST(GenerateRod, DeterministicNumbering) {
    const RodMeshSettings s = rod(CrossSection::Rectangle, ElementOrder::Quadratic, 3, 2);
    const TetMesh a = generateRod(s);
    const TetMesh b = generateRod(s);
    ASSERT_EQ(a.nodeCount(), b.nodeCount());
    for (int i = 0; i < a.nodeCount(); ++i) {
        EXPECT_EQ(a.nodes[i].x, b.nodes[i].x);
        EXPECT_EQ(a.nodes[i].y, b.nodes[i].y);
        EXPECT_EQ(a.nodes[i].z, b.nodes[i].z);
    }
    EXPECT_EQ(a.elements, b.elements);
    // grid node (i, j, k) is i (c+1)^2 + j (c+1) + k, with i along x, j along y, k along z
    const Vec3& x = a.nodes[2 * 9 + 1 * 3 + 2];
    EXPECT_DOUBLE_EQ(x.x, 2 * s.length / 3);
    EXPECT_DOUBLE_EQ(x.y, 0.0);
    EXPECT_DOUBLE_EQ(x.z, 0.5 * s.height);
}

TEST(GenerateRod, RejectsBadSettings) {
    const RodMeshSettings good = rod(CrossSection::Rectangle, ElementOrder::Linear, 2, 2);
    RodMeshSettings s = good;
    s.length = 0;
    expectInvalidArgument(s, {"RodMeshSettings.length", "> 0", "got 0"});
    s.length = NAN;
    expectInvalidArgument(s, {"RodMeshSettings.length", "got nan"});
    s = good;
    s.width = -1;
    expectInvalidArgument(s, {"RodMeshSettings.width", "> 0", "got -1"});
    s.width = INFINITY;
    expectInvalidArgument(s, {"RodMeshSettings.width", "finite", "got inf"});
    s = good;
    s.height = -0.5;
    expectInvalidArgument(s, {"RodMeshSettings.height", "got -0.5"});
    s.section = CrossSection::Circle;  // a circle has no height
    EXPECT_NO_THROW(generateRod(s));
    s = good;
    s.cellsAlong = 0;
    expectInvalidArgument(s, {"RodMeshSettings.cellsAlong", ">= 1", "got 0"});
    s = good;
    s.cellsAcross = -3;
    expectInvalidArgument(s, {"RodMeshSettings.cellsAcross", ">= 1", "got -3"});
    s = good;
    s.section = static_cast<CrossSection>(7);
    expectInvalidArgument(s, {"RodMeshSettings.section"});
    s = good;
    s.order = static_cast<ElementOrder>(3);
    expectInvalidArgument(s, {"RodMeshSettings.order"});
    s = good;
    s.cellsAlong = 100000;
    s.cellsAcross = 100000;
    expectInvalidArgument(s, {"too many cells"});
}

// --- toQuadratic, boundaryFaces, cornerVolume --------------------------------------------------

// Two positive tetrahedra sharing the face (1, 2, 3).
TetMesh twoTets() {
    TetMesh m;
    m.nodes = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
    TetNodes a, b;
    a.fill(-1);
    b.fill(-1);
    a[0] = 0, a[1] = 1, a[2] = 2, a[3] = 3;
    b[0] = 1, b[1] = 2, b[2] = 3, b[3] = 4;
    m.elements = {a, b};
    return m;
}

TEST(ToQuadratic, OneNodePerEdgeInOrderOfFirstAppearance) {
    const TetMesh linear = twoTets();
    const TetMesh q = toQuadratic(linear);
    EXPECT_EQ(q.order, ElementOrder::Quadratic);
    EXPECT_EQ(q.nodeCount(), 5 + 9);  // 6 + 6 edges, 3 of them shared
    // element 0 numbers its edges first, in the order (0,1), (1,2), (0,2), (0,3), (1,3), (2,3)
    for (int m = 0; m < 6; ++m) EXPECT_EQ(q.elements[0][4 + m], 5 + m);
    // element 1 = (1, 2, 3, 4): edges (1,2), (2,3), (1,3) exist, (1,4), (2,4), (3,4) are new
    const TetNodes expected1 = {1, 2, 3, 4, 6, 10, 9, 11, 12, 13};
    EXPECT_EQ(q.elements[1], expected1);
    EXPECT_LT(maxMidsideError(q), 1e-16);
    EXPECT_NO_THROW(validate(q));
    // already quadratic: unchanged
    EXPECT_EQ(toQuadratic(q).elements, q.elements);

    TetMesh bad = linear;
    bad.elements[1][3] = 5;
    expectMeshError([&] { toQuadratic(bad); }, {"element 1 (0-based)", "node 5 out of range [0, 4]"});
}

TEST(BoundaryFaces, TwoTetsOutwardWithMidsideNodes) {
    const TetMesh linear = twoTets();
    const auto faces = boundaryFaces(linear);
    EXPECT_EQ(faces.size(), 6u);  // the shared face is interior
    for (const FaceNodes& f : faces) {
        std::array<int, 3> key = {f[0], f[1], f[2]};
        std::sort(key.begin(), key.end());
        EXPECT_NE(key, (std::array<int, 3>{1, 2, 3}));
    }
    expectClosedOutwardSurface(linear, 1.0);
    expectClosedOutwardSurface(toQuadratic(linear), 1.0);

    // an inverted element still gets outward faces (the test is geometric)
    TetMesh one;
    one.nodes = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    TetNodes n;
    n.fill(-1);
    n[0] = 0, n[1] = 2, n[2] = 1, n[3] = 3;
    one.elements = {n};
    for (const FaceNodes& f : boundaryFaces(one)) {
        const Vec3 normal = cga::cross(one.nodes[f[1]] - one.nodes[f[0]], one.nodes[f[2]] - one.nodes[f[0]]);
        const Vec3 centre = {0.25, 0.25, 0.25};
        EXPECT_LT(cga::dot(normal, centre - one.nodes[f[0]]), 0);
    }
}

TEST(CornerVolume, SignedSixthOfDeterminant) {
    TetMesh m = twoTets();
    EXPECT_DOUBLE_EQ(cornerVolume(m, 0), 1.0 / 6.0);
    EXPECT_DOUBLE_EQ(cornerVolume(m, 1), 2.0 / 6.0);
    std::swap(m.elements[0][1], m.elements[0][2]);
    EXPECT_DOUBLE_EQ(cornerVolume(m, 0), -1.0 / 6.0);
}

// --- validate ----------------------------------------------------------------------------------

TEST(Validate, RejectsBadMeshesNamingTheElementOrNode) {
    EXPECT_NO_THROW(validate(twoTets()));
    expectMeshError([] { validate(TetMesh{}); }, {"no elements"});

    TetMesh m = twoTets();
    m.nodes[3].y = NAN;
    expectMeshError([&] { validate(m); }, {"node 3 (0-based)", "non-finite", "nan"});

    m = twoTets();
    m.elements[1][2] = 7;
    expectMeshError([&] { validate(m); }, {"element 1 (0-based)", "node 7 out of range [0, 4]"});
    m.elements[1][2] = -1;
    expectMeshError([&] { validate(m); }, {"element 1 (0-based)", "node -1 out of range"});

    m = twoTets();
    // node 4 almost on the edge (1, 2)
    m.nodes[4] = 0.5 * (m.nodes[1] + m.nodes[2]) + 1e-15 * m.nodes[3];
    expectMeshError([&] { validate(m); }, {"element 1 (0-based)", "degenerate", "volume"});

    m = twoTets();
    std::swap(m.elements[1][0], m.elements[1][1]);
    expectMeshError([&] { validate(m); }, {"element 1 (0-based)", "inverted", "volume -0.333333 m^3"});

    m = twoTets();
    m.nodes.push_back({5, 5, 5});
    expectMeshError([&] { validate(m); }, {"node 5 (0-based)", "not used"});
}

TEST(Validate, RejectsFoldedQuadraticElements) {
    const TetMesh q = toQuadratic(twoTets());
    EXPECT_NO_THROW(validate(q));

    // midside node of edge (0,1) of element 0 slid to 1/5 of the edge: the map folds at corner 0
    TetMesh m = q;
    const int mid01 = q.elements[0][4];
    m.nodes[mid01] = 0.8 * q.nodes[0] + 0.2 * q.nodes[1];
    expectMeshError([&] { validate(m); }, {"element 0 (0-based)", "Jacobian det", "<= 0 at corner 0"});

    // two midside nodes moved across the element: the corners are fine, a Gauss point is not
    m = q;
    m.nodes[q.elements[0][5]] = {0.2, 0.9, 0.0};
    m.nodes[q.elements[0][6]] = {-0.4, 1.0, 1.0};
    expectMeshError([&] { validate(m); }, {"element 0 (0-based)", "Jacobian det", "<= 0 at Gauss point"});
}

// --- loadTetGen --------------------------------------------------------------------------------

void expectSameMesh(const TetMesh& a, const TetMesh& b) {
    EXPECT_EQ(a.order, b.order);
    ASSERT_EQ(a.nodeCount(), b.nodeCount());
    for (int i = 0; i < a.nodeCount(); ++i) {
        EXPECT_EQ(a.nodes[i].x, b.nodes[i].x);
        EXPECT_EQ(a.nodes[i].y, b.nodes[i].y);
        EXPECT_EQ(a.nodes[i].z, b.nodes[i].z);
    }
    EXPECT_EQ(a.elements, b.elements);
}

TEST(LoadTetGen, RoundTripOfGeneratedRods) {
    for (CrossSection section : {CrossSection::Rectangle, CrossSection::Circle})
        for (ElementOrder order : {ElementOrder::Linear, ElementOrder::Quadratic})
            for (int first : {0, 1}) {
                const TetMesh mesh = generateRod(rod(section, order, 3, 2));
                const std::string name = "roundtrip" + std::to_string(static_cast<int>(section)) +
                                         std::to_string(static_cast<int>(order)) + std::to_string(first);
                writeTetGen(mesh, name, first);
                expectSameMesh(loadScratch(name), mesh);
            }
}

// A valid pair of files with two tetrahedra; the line numbers are in the comments.
std::vector<std::string> nodeLines() {
    return {"# five points",  // 1
            "5 3 0 0",        // 2
            "1 0 0 0",        // 3
            "2 1 0 0",        // 4
            "",               // 5
            "3 0 1 0",        // 6
            "4 0 0 1",        // 7
            "5 1 1 1"};       // 8
}

std::vector<std::string> eleLines() {
    return {"2 4 0",       // 1
            "# first",     // 2
            "1 1 2 3 4",   // 3
            "2 2 3 4 5"};  // 4
}

// Writes NAME.node and NAME.ele and checks that loading them fails with all of `parts`.
void expectLoadError(const std::string& name, const std::vector<std::string>& node,
                     const std::vector<std::string>& ele, const std::vector<std::string>& parts) {
    const std::string nodeFile = writeFile(name + ".node", node);
    const std::string eleFile = writeFile(name + ".ele", ele);
    expectMeshError([&] { loadTetGen(nodeFile, eleFile); }, parts);
}

TEST(LoadTetGen, ReadsCommentsAttributesMarkersAndZeroBase) {
    const std::string node = writeFile("zero.node", {"5 3 2 1  # two attributes, markers", "0 0 0 0 1.5 2 -1",
                                                     "1 1 0 0 0 0 1", "2 0 1 0 0 0 1", "3 0 0 1 0 0 1 # c",
                                                     "4 +1 1e0 1.0 0 0 0"});
    const std::string ele = writeFile("zero.ele", {"2 4 1", "0 0 1 2 3 5", "1 1 2 3 4 5", "# end"});
    const TetMesh m = loadTetGen(node, ele);
    EXPECT_EQ(m.order, ElementOrder::Linear);
    EXPECT_EQ(m.nodeCount(), 5);
    expectSameMesh(m, twoTets());
}

TEST(LoadTetGen, RejectsMissingFiles) {
    const std::string ele = writeFile("missing.ele", eleLines());
    const std::string absent = (scratchDir() / "absent.node").string();
    expectMeshError([&] { loadTetGen(absent, ele); }, {absent, "cannot open"});
    const std::string node = writeFile("missing.node", nodeLines());
    const std::string absentEle = (scratchDir() / "absent.ele").string();
    expectMeshError([&] { loadTetGen(node, absentEle); }, {"absent.ele", "cannot open"});
}

TEST(LoadTetGen, RejectsMalformedHeaders) {
    auto node = nodeLines();
    node[1] = "five 3 0 0";
    expectLoadError("hdr1", node, eleLines(), {"hdr1.node:2:", "malformed header", "'five'"});
    node[1] = "5 3 0 0 9";
    expectLoadError("hdr2", node, eleLines(), {"hdr2.node:2:", "malformed header"});
    node[1] = "5 3 -1 0";
    expectLoadError("hdr3", node, eleLines(), {"hdr3.node:2:", "malformed header"});
    expectLoadError("hdr4", {"# only a comment", ""}, eleLines(), {"hdr4.node:2:", "no header"});

    auto ele = eleLines();
    ele[0] = "2 4 x";
    expectLoadError("hdr5", nodeLines(), ele, {"hdr5.ele:1:", "malformed header", "'x'"});
}

TEST(LoadTetGen, RejectsWrongDimension) {
    auto node = nodeLines();
    node[1] = "5 2 0 0";
    expectLoadError("dim", node, eleLines(), {"dim.node:2:", "dimension 2, expected 3"});
}

TEST(LoadTetGen, RejectsWrongNodesPerTetrahedron) {
    auto ele = eleLines();
    ele[0] = "2 8 0";
    expectLoadError("npe", nodeLines(), ele, {"npe.ele:1:", "8 nodes per tetrahedron"});
}

TEST(LoadTetGen, RejectsFewerOrMoreRecordsThanDeclared) {
    auto node = nodeLines();
    node[1] = "6 3 0 0";
    expectLoadError("short1", node, eleLines(), {"short1.node:8:", "end of file", "5 of the 6 points"});
    auto ele = eleLines();
    ele[0] = "3 4 0";
    expectLoadError("short2", nodeLines(), ele, {"short2.ele:4:", "end of file", "2 of the 3 tetrahedra"});
    ele = eleLines();
    ele[3] = "2 2 3 4";
    expectLoadError("short3", nodeLines(), ele, {"short3.ele:4:", "malformed tetrahedron", "4 fields"});
    node = nodeLines();
    node[6] = "4 0 0";
    expectLoadError("short4", node, eleLines(), {"short4.node:7:", "malformed node", "3 fields"});

    ele = eleLines();
    ele.push_back("3 1 2 3 5");
    expectLoadError("long", nodeLines(), ele, {"long.ele:5:", "more records than the 2 tetrahedra"});
}

TEST(LoadTetGen, RejectsBadCoordinates) {
    auto node = nodeLines();
    node[5] = "3 0 abc 0";
    expectLoadError("coord1", node, eleLines(), {"coord1.node:6:", "node 3", "'abc' is not a number"});
    node[5] = "3 0 1,5 0";
    expectLoadError("coord2", node, eleLines(), {"coord2.node:6:", "node 3", "'1,5'"});
    node[5] = "3 0 nan 0";
    expectLoadError("coord3", node, eleLines(), {"coord3.node:6:", "node 3", "non-finite", "nan"});
    node = nodeLines();
    node[7] = "5 1 1 -inf";
    expectLoadError("coord4", node, eleLines(), {"coord4.node:8:", "node 5", "non-finite", "-inf"});
}

TEST(LoadTetGen, RejectsBadNodeIndices) {
    auto node = nodeLines();
    node[2] = "2 0 0 0";
    expectLoadError("idx1", node, eleLines(), {"idx1.node:3:", "first node index is 2"});
    node = nodeLines();
    node[6] = "7 0 0 1";
    expectLoadError("idx2", node, eleLines(), {"idx2.node:7:", "node index 7, expected 4"});
}

TEST(LoadTetGen, RejectsElementNodeOutOfRange) {
    auto ele = eleLines();
    ele[3] = "2 2 3 4 812";
    expectLoadError("range1", nodeLines(), ele, {"range1.ele:4: element 2: node 812 out of range [1, 5]"});
    ele[3] = "2 0 3 4 5";
    expectLoadError("range2", nodeLines(), ele, {"range2.ele:4: element 2: node 0 out of range [1, 5]"});
    ele[3] = "2 2 3 4 x5";
    expectLoadError("range3", nodeLines(), ele, {"range3.ele:4:", "element 2", "'x5' is not an integer"});

    // 0-based files: the range is [0, 4]
    const std::vector<std::string> node0 = {"5 3 0 0", "0 0 0 0", "1 1 0 0", "2 0 1 0", "3 0 0 1", "4 1 1 1"};
    expectLoadError("range4", node0, {"2 4 0", "0 0 1 2 3", "1 1 2 3 5"},
                    {"range4.ele:3: element 1: node 5 out of range [0, 4]"});
}

TEST(LoadTetGen, RejectsDegenerateAndInvertedElements) {
    auto node = nodeLines();
    node[7] = "5 0.5 0.5 0";  // in the plane z = 0 with nodes 2 and 3, and on their edge
    auto ele = eleLines();
    ele[3] = "2 2 3 5 1";
    expectLoadError("degen", node, ele, {"degen.ele:4: element 2: degenerate", "volume 0 m^3"});

    ele = eleLines();
    ele[2] = "1 2 1 3 4";
    expectLoadError("inverted", nodeLines(), ele,
                    {"inverted.ele:3: element 1: inverted (volume -0.166667 m^3)"});
}

TEST(LoadTetGen, RejectsUnusedNode) {
    auto node = nodeLines();
    node[1] = "6 3 0 0";
    node.push_back("# one more");
    node.push_back("6 9 9 9");
    expectLoadError("unused", node, eleLines(), {"unused.node:10: node 6: not used by any element"});
}

TEST(LoadTetGen, RejectsFoldedQuadraticElements) {
    const TetMesh q = toQuadratic(twoTets());
    writeTetGen(q, "quadok", 1);
    expectSameMesh(loadScratch("quadok"), q);

    // records start at line 3 of files written by writeTetGen
    TetMesh m = q;
    m.nodes[q.elements[1][8]] = 0.8 * q.nodes[2] + 0.2 * q.nodes[4];  // edge (1,3) of element 1
    writeTetGen(m, "quadcorner", 1);
    expectMeshError([&] { loadScratch("quadcorner"); },
                    {"quadcorner.ele:4: element 2: Jacobian det", "<= 0 at corner 1"});

    m = q;
    m.nodes[q.elements[0][5]] = {0.2, 0.9, 0.0};
    m.nodes[q.elements[0][6]] = {-0.4, 1.0, 1.0};
    writeTetGen(m, "quadgauss", 0);
    expectMeshError([&] { loadScratch("quadgauss"); },
                    {"quadgauss.ele:3: element 0: Jacobian det", "<= 0 at Gauss point"});
}

// The box [0, 1] x [0, 0.1] x [0, 0.1] as a TetGen piecewise linear complex.
void writeBoxPoly(const fs::path& path) {
    fs::create_directories(path.parent_path());
    std::ofstream out(path);
    out << "8 3 0 0\n"
           "1 0 0 0\n2 1 0 0\n3 1 0.1 0\n4 0 0.1 0\n5 0 0 0.1\n6 1 0 0.1\n7 1 0.1 0.1\n8 0 0.1 0.1\n"
           "6 0\n"
           "1\n4 1 2 3 4\n1\n4 5 6 7 8\n1\n4 1 2 6 5\n1\n4 2 3 7 6\n1\n4 3 4 8 7\n1\n4 4 1 5 8\n"
           "0\n0\n";
}

TetMesh runTetgen(const std::string& dir, const std::string& flags) {
    const fs::path poly = scratchDir() / dir / "box.poly";
    fs::remove_all(poly.parent_path());
    writeBoxPoly(poly);
    const std::string command = "/usr/bin/tetgen " + flags + " '" + poly.string() + "' > /dev/null 2>&1";
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    const fs::path base = scratchDir() / dir / "box.1";
    return loadTetGen(base.string() + ".node", base.string() + ".ele");
}

TEST(LoadTetGen, RealTetgenBoxLinearAndQuadratic) {
    if (!fs::exists("/usr/bin/tetgen")) GTEST_SKIP() << "/usr/bin/tetgen not installed";
    const TetMesh linear = runTetgen("tetgen_linear", "-pq1.4a0.0005 -Q");
    const TetMesh quadratic = runTetgen("tetgen_quadratic", "-pq1.4a0.0005 -o2 -Q");

    EXPECT_EQ(linear.order, ElementOrder::Linear);
    EXPECT_EQ(quadratic.order, ElementOrder::Quadratic);
    EXPECT_GE(linear.elementCount(), 20);  // volume bound 0.0005 on a volume of 0.01
    EXPECT_EQ(quadratic.elementCount(), linear.elementCount());
    for (const TetMesh* m : {&linear, &quadratic}) {
        EXPECT_NO_THROW(validate(*m));
        EXPECT_GT(minVolume(*m), 0);
        EXPECT_NEAR(meshVolume(*m), 0.01, 1e-12 * 0.01);
        expectClosedOutwardSurface(*m, 1.0);
    }
    // our midside order matches TetGen's after the mapping: every one sits on its own edge
    EXPECT_LT(maxMidsideError(quadratic), 1e-15);
    std::set<std::pair<int, int>> edges;
    for (const TetNodes& n : linear.elements)
        for (const auto& e : kEdges) edges.insert(std::minmax(n[e[0]], n[e[1]]));
    EXPECT_EQ(quadratic.nodeCount(), linear.nodeCount() + static_cast<int>(edges.size()));
}

}  // namespace
