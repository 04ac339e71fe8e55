// The implicit integrator's linear system (shared with the Newton step and the static solver),
// and the prefactorised step of the linear model away from contact.
#include <algorithm>
#include <stdexcept>

#include "elastic_model.h"
#include "implicit_system.h"
#include "rod_internal.h"

namespace cgarods {

using detail::inverse;
using detail::turn;

void Rod::LinearSystem::invalidate() {
    factorised = false;
    patternValid = false;
    newtonAnalysed = false;
    held.valid = false;
}

const std::vector<int>& Rod::LinearSystem::freeNodeOrder(const BlockMatrix3& K, const std::vector<char>& fixed) {
    if (nodeOrderFixed == fixed) return nodeOrder;  // an empty one: no nodes, nothing to order
    const std::vector<int>& start = K.rowStart();
    const std::vector<int>& cols = K.columns();
    std::vector<int> rank(fixed.size(), -1), node;
    for (size_t i = 0; i < fixed.size(); ++i)
        if (!fixed[i]) rank[i] = static_cast<int>(node.size()), node.push_back(static_cast<int>(i));
    std::vector<Eigen::Triplet<double>> t;
    for (size_t i = 0; i + 1 < start.size(); ++i) {
        if (rank[i] < 0) continue;
        for (int b = start[i]; b < start[i + 1]; ++b) {
            const int j = rank[static_cast<size_t>(cols[static_cast<size_t>(b)])];
            if (j >= 0) t.emplace_back(rank[i], j, 1.0);
        }
    }
    const Eigen::Index n = static_cast<Eigen::Index>(node.size());
    Eigen::SparseMatrix<double> graph(n, n);
    graph.setFromTriplets(t.begin(), t.end());
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> order;  // new position -> old
    Eigen::AMDOrdering<int>()(graph, order);
    nodeOrder.resize(node.size());
    for (Eigen::Index k = 0; k < n; ++k) nodeOrder[static_cast<size_t>(k)] = node[static_cast<size_t>(order.indices()[k])];
    nodeOrderFixed = fixed;
    return nodeOrder;
}

bool Rod::LinearSystem::factoriseNewton() {
    held.valid = false;  // until the Newton step holds this one
    if (!newtonAnalysed) {
        if (!newtonLdlt.analyse(matrix)) return false;
        newtonAnalysed = true;
    }
    return newtonLdlt.factorise(matrix);
}

double* Rod::LinearSystem::entry(Eigen::Index row, Eigen::Index col, int count) {
    const int* inner = matrix.innerIndexPtr();
    const int* begin = inner + matrix.outerIndexPtr()[col];
    const int* end = inner + matrix.outerIndexPtr()[col + 1];
    const int* it = std::lower_bound(begin, end, static_cast<int>(row));
    // The rows are sorted and distinct: the last in place, so are those between.
    return end - it >= count && it[0] == row && it[count - 1] == row + count - 1 ? matrix.valuePtr() + (it - inner) : nullptr;
}

void Rod::LinearSystem::buildPattern(const Rod& rod, const BlockMatrix3& K) {
    const std::vector<int>& start = K.rowStart();
    const std::vector<int>& cols = K.columns();
    const Eigen::Index nFree = static_cast<Eigen::Index>(3 * rod.m_freeNodes.size());
    // Every entry of every block between two free nodes: f(block entry, row, column in A).
    auto forFreeEntries = [&](const auto& f) {
        for (size_t i = 0; i + 1 < start.size(); ++i) {
            const int fr = rod.m_freeDof[i];
            if (fr < 0) continue;
            for (int b = start[i]; b < start[i + 1]; ++b) {
                const int fc = rod.m_freeDof[static_cast<size_t>(cols[static_cast<size_t>(b)])];
                if (fc < 0) continue;
                for (int r = 0; r < 3; ++r)
                    for (int c = 0; c < 3; ++c) f(static_cast<size_t>(9 * b + 3 * r + c), fr + r, fc + c);
            }
        }
    };
    std::vector<Eigen::Triplet<double>> t;
    forFreeEntries([&](size_t, int row, int col) { t.emplace_back(row, col, 1.0); });
    matrix.resize(nFree, nFree);
    matrix.setFromTriplets(t.begin(), t.end());
    matrix.makeCompressed();
    index.assign(K.values().size(), -1);
    forFreeEntries([&](size_t entry, int row, int col) {
        index[entry] = static_cast<int>(&matrix.coeffRef(row, col) - matrix.valuePtr());
    });
    diagonal.resize(static_cast<size_t>(nFree));
    for (Eigen::Index d = 0; d < nFree; ++d)
        diagonal[static_cast<size_t>(d)] = static_cast<int>(&matrix.coeffRef(d, d) - matrix.valuePtr());
    patternValid = true;
    analysed = false;
}

void Rod::LinearSystem::fill(const Rod& rod, const BlockMatrix3& K, const double* values, double massFactor,
                             double stiffnessFactor) {
    if (!patternValid) buildPattern(rod, K);
    if (!values) values = K.values().data();
    double* a = matrix.valuePtr();
    std::fill(a, a + matrix.nonZeros(), 0.0);
    for (size_t k = 0; k < K.values().size(); ++k)
        if (index[k] >= 0) a[index[k]] += stiffnessFactor * values[k];
    const auto& masses = rod.m_settings->masses();
    for (int i : rod.m_freeNodes)
        for (int r = 0; r < 3; ++r)
            a[diagonal[static_cast<size_t>(rod.m_freeDof[static_cast<size_t>(i)] + r)]] += massFactor * masses[static_cast<size_t>(i)];
}

void Rod::LinearSystem::drivenLoad(const Rod& rod, double beta, bool turnFrame, const double* tangent) {
    const size_t n = rod.m_screws.size();
    const cga::Rotor toFrame = inverse(rod.m_placementRotor);
    z.resize(static_cast<Eigen::Index>(3 * n));
    Kz.resize(z.size());
    z.setZero();
    bool anyDriven = false;
    for (size_t i = 0; i < n; ++i) {
        if (!rod.m_fixed[i]) continue;
        cga::Vec3 d = (rod.m_positions[i] - x0[i]) + beta * rod.m_velocities[i];
        if (turnFrame) d = cga::apply(toFrame, d);
        z.segment<3>(static_cast<Eigen::Index>(3 * i)) << d.x, d.y, d.z;
        anyDriven = anyDriven || cga::dot(d, d) > 0;
    }
    if (anyDriven) {
        rod.m_elasticModel->pattern().multiply(z.data(), Kz.data(), tangent);
    } else {
        Kz.setZero();
    }
}

void Rod::LinearSystem::rightHandSide(const Rod& rod, double dt, bool turnFrame) {
    const auto& masses = rod.m_settings->masses();
    const cga::Rotor toFrame = inverse(rod.m_placementRotor);
    rhs.resize(static_cast<Eigen::Index>(3 * rod.m_freeNodes.size()));
    for (int i : rod.m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        cga::Vec3 b = masses[k] * v0[k] + dt * rod.m_forces[k];
        if (turnFrame) b = cga::apply(toFrame, b);
        const Eigen::Index r = rod.m_freeDof[k], q = static_cast<Eigen::Index>(3 * k);
        rhs.segment<3>(r) << b.x - dt * Kz[q], b.y - dt * Kz[q + 1], b.z - dt * Kz[q + 2];
    }
}

// The linear model away from contact (stepNewton takes every other implicit step): with
// f(x+) = f(x) - K (x+ - x),
//   ((1 + dt alpha) M + (dt^2 + dt beta) K_ff) v+_f = M v_f + dt (f_f - K_fk (dx_k + beta v+_k)),
// f without Rayleigh damping. A is constant: factorised once, while dt and the constraints hold.
void Rod::stepImplicit(double dt) {
    const Material& mat = m_settings->material();
    const double alpha = mat.rayleighAlpha(), beta = mat.rayleighBeta();
    LinearSystem& S = *m_system;

    S.x0 = m_positions;
    S.v0 = m_velocities;
    m_evalAhead = 0;
    computeForces(S.x0, S.v0, m_forces, true, false);

    // The solve's frame: K's rest frame, turned by the placement.
    const bool turnFrame = m_placementTurns;
    advanceDrives(m_time + dt, dt);
    refreshPositions();
    S.drivenLoad(*this, beta, turnFrame, nullptr);
    S.rightHandSide(*this, dt, turnFrame);

    const BlockMatrix3& K = m_elasticModel->pattern();
    if (!S.factorised || dt != S.factorisedDt) {
        S.fill(*this, K, nullptr, 1.0 + dt * alpha, dt * dt + dt * beta);
        S.ldlt.compute(S.matrix);
        if (S.ldlt.info() != Eigen::Success) throw std::domain_error("the implicit system could not be factorised");
        S.factorisedDt = dt;
        S.factorised = true;
    }
    S.vNext = S.ldlt.solve(S.rhs);
    m_newtonIterations = 0;
    m_newtonFactorisations = 0;
    m_newtonConverged = true;

    // eq. (11) with T(t + dt): the free nodes move with their new twists.
    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        const Eigen::Index r = m_freeDof[k];
        cga::Vec3 v{S.vNext[r], S.vNext[r + 1], S.vNext[r + 2]};
        if (turnFrame) v = cga::apply(m_placementRotor, v);
        const cga::Rotor Rinv = inverse(cga::rotorPart(m_screws[k]));
        cga::Vec3 omega = cga::angular(m_twists[k]);
        if (m_hasExternalWrenches) omega = omega + dt * turn(Rinv, m_externalTorques[k]);
        m_twists[k] = cga::twist(omega, turn(Rinv, v));
        m_screws[k] = m_screws[k] * cga::exp(0.5 * dt * m_twists[k]);
    }
    refreshPositions();
    computeForces(m_positions, m_velocities, m_forces, false);  // energies of the new state
}

}  // namespace cgarods
