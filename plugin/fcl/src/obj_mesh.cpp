// Triangle meshes from Wavefront OBJ files (tinyobjloader), as FCL geometry.
#include <tiny_obj_loader.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "cgarods/fcl/environment.h"

namespace cgarods {

namespace {

std::string firstLine(const std::string& text) {
    const size_t end = text.find_first_of("\r\n");
    return end == std::string::npos ? text : text.substr(0, end);
}

}  // namespace

TriangleMesh loadObj(const std::string& path, double scale) {
    if (!std::isfinite(scale) || !(scale > 0)) {
        std::ostringstream msg;
        msg << "loadObj: scale must be finite and > 0, got " << scale;
        throw std::invalid_argument(msg.str());
    }
    auto fail = [&](const std::string& what) { throw std::runtime_error(path + ": " + what); };
    std::ifstream in(path);
    if (!in) fail("cannot be opened");
    // tinyobjloader reads past statements it does not know without a word; a mesh that is not
    // what the file says is worse than none, so they are rejected here, naming the line.
    static const char* const known[] = {"v", "vt", "vn", "vp", "f", "l", "p", "g", "o", "s", "usemtl", "mtllib",
                                        "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm", "trim",
                                        "hole", "scrv", "sp", "end", "con", "mg", "lod", "bevel", "c_interp",
                                        "d_interp", "shadow_obj", "trace_obj", "ctech", "stech"};
    std::string line;
    for (int number = 1; std::getline(in, line); ++number) {
        std::istringstream words(line);
        std::string keyword;
        if (!(words >> keyword) || keyword[0] == '#') continue;
        if (std::find(std::begin(known), std::end(known), keyword) == std::end(known))
            fail("line " + std::to_string(number) + ": unknown statement '" + keyword + "'");
    }
    tinyobj::ObjReaderConfig config;
    config.triangulate = true;
    tinyobj::ObjReader reader;
    if (!reader.ParseFromFile(path, config))
        fail(reader.Error().empty() ? "not a readable OBJ file" : firstLine(reader.Error()));
    // tinyobjloader reads past lines it does not understand and says so in its warnings; a mesh
    // that is not what the file says is worse than none.
    if (!reader.Warning().empty()) fail(firstLine(reader.Warning()));

    TriangleMesh mesh;
    const std::vector<tinyobj::real_t>& v = reader.GetAttrib().vertices;
    const int nv = static_cast<int>(v.size() / 3);
    for (int i = 0; i < nv; ++i) {
        const cga::Vec3 x{scale * double(v[static_cast<size_t>(3 * i)]), scale * double(v[static_cast<size_t>(3 * i + 1)]),
                          scale * double(v[static_cast<size_t>(3 * i + 2)])};
        if (!cga::isFinite(x)) fail("vertex " + std::to_string(i + 1) + " is not finite");
        mesh.vertices.push_back(x);
    }
    for (const tinyobj::shape_t& shape : reader.GetShapes()) {
        const auto& indices = shape.mesh.indices;
        size_t offset = 0;
        for (size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
            const size_t n = shape.mesh.num_face_vertices[f];
            if (n != 3) fail("shape '" + shape.name + "' face " + std::to_string(f + 1) + " has " + std::to_string(n) + " vertices");
            std::array<int, 3> t{};
            for (size_t k = 0; k < 3; ++k) {
                t[k] = indices[offset + k].vertex_index;
                if (t[k] < 0 || t[k] >= nv)
                    fail("shape '" + shape.name + "' face " + std::to_string(f + 1) + ": vertex index out of range [1, " +
                         std::to_string(nv) + "]");
            }
            offset += n;
            const cga::Vec3 &a = mesh.vertices[static_cast<size_t>(t[0])], &b = mesh.vertices[static_cast<size_t>(t[1])],
                            &c = mesh.vertices[static_cast<size_t>(t[2])];
            if (!(cga::norm(cga::cross(b - a, c - a)) > 0))
                fail("shape '" + shape.name + "' face " + std::to_string(f + 1) + " is degenerate (zero area)");
            mesh.triangles.push_back(t);
        }
    }
    if (mesh.triangles.empty()) fail("has no triangles");
    return mesh;
}

std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> fclMesh(const TriangleMesh& mesh) {
    if (mesh.triangles.empty()) throw std::invalid_argument("fclMesh: the mesh has no triangles");
    std::vector<Eigen::Vector3d> points;
    for (const cga::Vec3& x : mesh.vertices) points.emplace_back(x.x, x.y, x.z);
    std::vector<fcl::Triangle> triangles;
    for (const auto& t : mesh.triangles) {
        for (int i : t)
            if (i < 0 || i >= static_cast<int>(points.size())) throw std::invalid_argument("fclMesh: a triangle's vertex is out of range");
        triangles.emplace_back(static_cast<size_t>(t[0]), static_cast<size_t>(t[1]), static_cast<size_t>(t[2]));
    }
    auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(points.size()));
    model->addSubModel(points, triangles);
    model->endModel();
    return model;
}

}  // namespace cgarods
