// Shared set-ups of the rod tests: the slenderness-10 cantilever (the reference library's beam),
// its loads and its free system.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <cmath>
#include <memory>
#include <vector>

#include "cgarods/rod/fem.h"
#include "cgarods/rod/mesh.h"
#include "cgarods/rod/rod.h"
#include "cgarods_reference/beam.h"
#include "cgarods_reference/face_load.h"
#include "cgarods_reference/nodes.h"

namespace cgarods::test {

/// The cantilever of the tests: 1 x 0.1 x 0.1 m along +x, clamped at x = 0 (the reference
/// library's beam, with its beam-theory figures in cgarods_reference/beam.h).
using reference::Beam;
using reference::atRoot;
using reference::atTip;
using reference::nodesWhere;
using reference::onPlaneX;

/// Consistent nodal forces (3n) of a total force F spread uniformly over the boundary faces that
/// lie in the plane x = xFace (cgarods_reference/face_load.h).
inline Eigen::VectorXd faceLoad(const TetMesh& mesh, double xFace, const cga::Vec3& F) {
    return reference::forceVector(mesh, reference::faceForces(mesh, onPlaneX(xFace), F));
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
    const std::vector<int> tip = nodesWhere(mesh, onPlaneX(L));
    double sum = 0;
    for (int i : tip) sum += u[3 * i + 2];
    return sum / static_cast<double>(tip.size());
}

}  // namespace cgarods::test
