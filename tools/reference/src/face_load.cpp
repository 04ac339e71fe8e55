// Loads on a face of a rod (see face_load.h).
#include "cgarods_reference/face_load.h"

namespace cgarods::reference {

std::vector<std::pair<int, cga::Vec3>> faceForces(const TetMesh& mesh, const NodePredicate& onFace, const cga::Vec3& F) {
    std::vector<std::pair<int, double>> shares;
    double area = 0;
    for (const FaceNodes& face : boundaryFaces(mesh)) {
        bool on = true;
        for (int k = 0; k < 3; ++k) on = on && onFace(mesh.nodes[static_cast<size_t>(face[static_cast<size_t>(k)])]);
        if (!on) continue;
        const cga::Vec3 &a = mesh.nodes[static_cast<size_t>(face[0])], &b = mesh.nodes[static_cast<size_t>(face[1])],
                        &c = mesh.nodes[static_cast<size_t>(face[2])];
        const double A = 0.5 * cga::norm(cga::cross(b - a, c - a));
        area += A;
        // Linear triangle: a third at each corner; quadratic (6-node) triangle: a third at each
        // midside node and none at the corners (its consistent load).
        for (int k = 0; k < 3; ++k)
            shares.emplace_back(face[static_cast<size_t>(mesh.order == ElementOrder::Quadratic ? 3 + k : k)], A / 3);
    }
    std::vector<double> w(static_cast<size_t>(mesh.nodeCount()), 0.0);
    for (const auto& [node, A] : shares) w[static_cast<size_t>(node)] += A / area;
    std::vector<std::pair<int, cga::Vec3>> out;
    for (int i = 0; i < mesh.nodeCount(); ++i)
        if (w[static_cast<size_t>(i)] > 0) out.emplace_back(i, w[static_cast<size_t>(i)] * F);
    return out;
}

std::vector<std::pair<int, cga::Vec3>> tipFaceForces(const TetMesh& mesh, double length, const cga::Vec3& F) {
    return faceForces(mesh, atTip(length), F);
}

Eigen::VectorXd forceVector(const TetMesh& mesh, const std::vector<std::pair<int, cga::Vec3>>& forces) {
    Eigen::VectorXd f = Eigen::VectorXd::Zero(3 * mesh.nodeCount());
    for (const auto& [node, F] : forces) {
        f[3 * node] += F.x;
        f[3 * node + 1] += F.y;
        f[3 * node + 2] += F.z;
    }
    return f;
}

}  // namespace cgarods::reference
