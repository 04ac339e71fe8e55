// Node selectors (see nodes.h).
#include "cgarods_reference/nodes.h"

#include <cmath>

namespace cgarods::reference {

NodePredicate atRoot(double eps) {
    return [eps](const cga::Vec3& p) { return p.x < eps; };
}

NodePredicate atTip(double length, double eps) {
    return [length, eps](const cga::Vec3& p) { return p.x > length - eps; };
}

NodePredicate onPlaneX(double x0, double eps) {
    return [x0, eps](const cga::Vec3& p) { return std::abs(p.x - x0) < eps; };
}

NodePredicate inBox(const cga::Vec3& lo, const cga::Vec3& hi) {
    return [lo, hi](const cga::Vec3& p) {
        return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
    };
}

std::vector<int> nodesWhere(const TetMesh& mesh, const NodePredicate& pred) {
    std::vector<int> r;
    for (int i = 0; i < mesh.nodeCount(); ++i)
        if (pred(mesh.nodes[static_cast<size_t>(i)])) r.push_back(i);
    return r;
}

std::vector<int> restNodesWhere(const Rod& rod, const NodePredicate& pred) {
    std::vector<int> r;
    for (int i = 0; i < rod.nodeCount(); ++i)
        if (pred(rod.restPosition(i))) r.push_back(i);
    return r;
}

cga::Vec3 meanPosition(const std::vector<cga::Vec3>& x, const std::vector<int>& nodes) {
    cga::Vec3 m{0, 0, 0};
    for (int i : nodes) m = m + x[static_cast<size_t>(i)];
    return (1.0 / static_cast<double>(nodes.size())) * m;
}

}  // namespace cgarods::reference
