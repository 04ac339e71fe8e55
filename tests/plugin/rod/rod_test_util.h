// Shared set-ups of the rod tests: the slenderness-10 cantilever and its beam-theory figures.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "cgarods/rod/fem.h"
#include "cgarods/rod/mesh.h"
#include "cgarods/rod/rod.h"

namespace cgarods::test {

/// The cantilever of the tests: 1 x 0.1 x 0.1 m along +x, clamped at x = 0.
struct Beam {
    double length = 1.0, width = 0.1, height = 0.1;
    double E = 1e7, nu = 0.3, rho = 1000.0;

    double area() const { return width * height; }
    double inertia() const { return width * height * height * height / 12.0; }  // about y
    /// Timoshenko tip deflection under a tip load P (Cowper's shear factor for a rectangle).
    double timoshenkoTip(double P) const {
        const double G = E / (2 * (1 + nu));
        const double kappa = 10 * (1 + nu) / (12 + 11 * nu);
        return P * length * length * length / (3 * E * inertia()) + P * length / (kappa * G * area());
    }
    /// First bending angular frequency of Euler-Bernoulli theory, beta1 L = 1.87510.
    double firstBendingOmega() const {
        const double b = 1.87510;
        return b * b / (length * length) * std::sqrt(E * inertia() / (rho * area()));
    }
    Material material() const {
        Material m;
        m.setYoungsModulus(E).setPoissonRatio(nu).setDensity(rho);
        return m;
    }
    TetMesh mesh(ElementOrder order, int along, int across) const {
        RodMeshSettings s;
        s.length = length;
        s.width = width;
        s.height = height;
        s.cellsAlong = along;
        s.cellsAcross = across;
        s.order = order;
        return generateRod(s);
    }
};

inline std::vector<int> nodesWhere(const TetMesh& mesh, const std::function<bool(const cga::Vec3&)>& pred) {
    std::vector<int> r;
    for (int i = 0; i < mesh.nodeCount(); ++i)
        if (pred(mesh.nodes[static_cast<size_t>(i)])) r.push_back(i);
    return r;
}

/// Consistent nodal forces (3n) of a total force F spread uniformly over the boundary faces that
/// lie in the plane x = xFace: A/3 at each corner of a linear face; 0 at the corners and A/3 at
/// the midside nodes of a quadratic face.
inline Eigen::VectorXd faceLoad(const TetMesh& mesh, double xFace, const cga::Vec3& F) {
    Eigen::VectorXd f = Eigen::VectorXd::Zero(3 * mesh.nodeCount());
    double total = 0;
    std::vector<std::pair<int, double>> shares;
    for (const FaceNodes& face : boundaryFaces(mesh)) {
        bool on = true;
        for (int k = 0; k < 3; ++k) on = on && std::abs(mesh.nodes[static_cast<size_t>(face[static_cast<size_t>(k)])].x - xFace) < 1e-9;
        if (!on) continue;
        const cga::Vec3 &a = mesh.nodes[static_cast<size_t>(face[0])], &b = mesh.nodes[static_cast<size_t>(face[1])],
                        &c = mesh.nodes[static_cast<size_t>(face[2])];
        const double A = 0.5 * cga::norm(cga::cross(b - a, c - a));
        total += A;
        const bool quadratic = mesh.order == ElementOrder::Quadratic;
        for (int k = 0; k < 3; ++k) shares.emplace_back(face[static_cast<size_t>(quadratic ? 3 + k : k)], A / 3.0);
    }
    for (const auto& [node, A] : shares) {
        f[3 * node] += F.x * A / total;
        f[3 * node + 1] += F.y * A / total;
        f[3 * node + 2] += F.z * A / total;
    }
    return f;
}

/// K and M restricted to the DOFs of the nodes not in `fixed`.
struct FreeSystem {
    std::vector<int> dof;  // node -> first free DOF or -1
    Eigen::SparseMatrix<double> K;
    Eigen::VectorXd M;  // lumped, per free DOF

    FreeSystem(const RodSettings& s, const std::vector<int>& fixed) {
        const int n = s.mesh().nodeCount();
        std::vector<char> isFixed(static_cast<size_t>(n), 0);
        for (int i : fixed) isFixed[static_cast<size_t>(i)] = 1;
        dof.assign(static_cast<size_t>(n), -1);
        int next = 0;
        for (int i = 0; i < n; ++i)
            if (!isFixed[static_cast<size_t>(i)]) {
                dof[static_cast<size_t>(i)] = next;
                next += 3;
            }
        std::vector<Eigen::Triplet<double>> t;
        const StiffnessMatrix& K0 = s.stiffness();
        for (int r = 0; r < K0.outerSize(); ++r) {
            const int fr = dof[static_cast<size_t>(r / 3)];
            if (fr < 0) continue;
            for (StiffnessMatrix::InnerIterator it(K0, r); it; ++it) {
                const int fc = dof[static_cast<size_t>(it.col() / 3)];
                if (fc >= 0) t.emplace_back(fr + r % 3, fc + static_cast<int>(it.col() % 3), it.value());
            }
        }
        K.resize(next, next);
        K.setFromTriplets(t.begin(), t.end());
        M.resize(next);
        for (int i = 0; i < n; ++i)
            if (dof[static_cast<size_t>(i)] >= 0) M.segment<3>(dof[static_cast<size_t>(i)]).setConstant(s.masses()[static_cast<size_t>(i)]);
    }
    Eigen::VectorXd restrict(const Eigen::VectorXd& full) const {
        Eigen::VectorXd r(K.rows());
        for (size_t i = 0; i < dof.size(); ++i)
            if (dof[i] >= 0) r.segment<3>(dof[i]) = full.segment<3>(static_cast<Eigen::Index>(3 * i));
        return r;
    }
    Eigen::VectorXd expand(const Eigen::VectorXd& free) const {
        Eigen::VectorXd r = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(3 * dof.size()));
        for (size_t i = 0; i < dof.size(); ++i)
            if (dof[i] >= 0) r.segment<3>(static_cast<Eigen::Index>(3 * i)) = free.segment<3>(dof[i]);
        return r;
    }
};

/// Mean z displacement of the nodes at x = L.
inline double tipDeflection(const TetMesh& mesh, const Eigen::VectorXd& u, double L) {
    double sum = 0;
    int count = 0;
    for (int i = 0; i < mesh.nodeCount(); ++i)
        if (std::abs(mesh.nodes[static_cast<size_t>(i)].x - L) < 1e-9) {
            sum += u[3 * i + 2];
            ++count;
        }
    return sum / count;
}

}  // namespace cgarods::test
