// The static solver: the free nodes moved to equilibrium under the present loads by Newton-like
// iterations with the (warped) stiffness, sped up by Anderson acceleration.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "elastic_model.h"
#include "implicit_system.h"
#include "rod_internal.h"

namespace cgarods {

using detail::inverse;

// One solve's iterates and the rod they move. Newton-like steps x <- x + K_ff^-1 f(x) with the
// (warped) stiffness but without the geometric stiffness, so they converge only linearly under
// large rotations: sped up by Anderson acceleration over the last few iterates, and halved while
// they would raise the largest residual force. A warped K_R is refactorised every third
// iteration: it changes little from one to the next, and a factorisation costs far more than an
// iteration.
struct Rod::StaticIteration {
    static constexpr int kDepth = 5;  // Anderson's memory

    explicit StaticIteration(Rod& r)
        : rod(r), warped(r.m_settings->warping() != Warping::None), turnFrame(!warped && r.m_placementTurns),
          toFrame(inverse(r.m_placementRotor)), nFree(static_cast<Eigen::Index>(3 * r.m_freeNodes.size())) {}

    // Residual: the forces on the free nodes; the line search uses the largest (kept in
    // `largest`), returned is their 2-norm.
    double residual() {
        rod.computeForces(rod.m_positions, rod.m_velocities, rod.m_forces, false, false);
        double sum = 0;
        largest = 0;
        for (int i : rod.m_freeNodes) {
            const double f2 = cga::dot(rod.m_forces[static_cast<size_t>(i)], rod.m_forces[static_cast<size_t>(i)]);
            sum += f2;
            largest = std::max(largest, f2);
        }
        largest = std::sqrt(largest);
        return std::sqrt(sum);
    }

    // The free nodes' values (positions, forces) in the solve's frame, one vector.
    Eigen::VectorXd freeValues(const std::vector<cga::Vec3>& values) const {
        Eigen::VectorXd p(nFree);
        for (int i : rod.m_freeNodes) {
            cga::Vec3 x = values[static_cast<size_t>(i)];
            if (turnFrame) x = cga::apply(toFrame, x);
            p.segment<3>(rod.m_freeDof[static_cast<size_t>(i)]) << x.x, x.y, x.z;
        }
        return p;
    }

    // The rod's screws `from`, its free nodes moved to p; returns the largest residual there.
    double moveTo(const std::vector<cga::Motor>& from, const Eigen::VectorXd& p) {
        rod.m_screws = from;
        rod.refreshPositions();
        for (int i : rod.m_freeNodes) {
            const Eigen::Index r = rod.m_freeDof[static_cast<size_t>(i)];
            cga::Vec3 x{p[r], p[r + 1], p[r + 2]};
            if (turnFrame) x = cga::apply(rod.m_placementRotor, x);
            rod.m_screws[static_cast<size_t>(i)] =
                cga::toMotor(cga::translator(x - rod.m_positions[static_cast<size_t>(i)])) * rod.m_screws[static_cast<size_t>(i)];
        }
        rod.refreshPositions();
        residual();
        return largest;
    }

    // K_ff (warped by the present rotations) factorised.
    void factorise() {
        const double* tangent = warped ? rod.m_elasticModel->tangent({rod.m_screws, rod.m_positions, rod.m_velocities}, false) : nullptr;
        LinearSystem& S = *rod.m_system;
        S.fill(rod, rod.m_elasticModel->pattern(), tangent, 0.0, 1.0);
        S.ldlt.compute(S.matrix);
        if (S.ldlt.info() != Eigen::Success) throw std::domain_error("Rod::solveStatic: the stiffness is singular");
    }

    // The update g = K_ff^-1 f of the present residual forces.
    Eigen::VectorXd update() const { return rod.m_system->ldlt.solve(freeValues(rod.m_forces)); }

    // Anderson: x + g - (dX + dG) gamma, gamma = argmin |g - dG gamma|, tried from `before`;
    // whether it lowered the largest residual below `worst`.
    bool anderson(const Eigen::VectorXd& x, const Eigen::VectorXd& g, const std::vector<cga::Motor>& before, double worst) {
        dX.push_back(x - xPrev);
        dG.push_back(g - gPrev);
        if (static_cast<int>(dX.size()) > kDepth) {
            dX.erase(dX.begin());
            dG.erase(dG.begin());
        }
        Eigen::MatrixXd G(nFree, static_cast<Eigen::Index>(dG.size()));
        for (size_t k = 0; k < dG.size(); ++k) G.col(static_cast<Eigen::Index>(k)) = dG[k];
        const Eigen::VectorXd gamma = G.colPivHouseholderQr().solve(g);
        Eigen::VectorXd next = x + g;
        for (size_t k = 0; k < dG.size(); ++k) next -= gamma[static_cast<Eigen::Index>(k)] * (dX[k] + dG[k]);
        return moveTo(before, next) < worst;
    }

    // The plain step, halved while the largest residual grows; if none lowers it, the shortest
    // is taken all the same (a rod turning far must pass through worse states).
    void plainStep(const Eigen::VectorXd& x, const Eigen::VectorXd& g, const std::vector<cga::Motor>& before, double worst) {
        dX.clear();
        dG.clear();
        double step = 1.0;
        bool accepted = false;
        for (int tries = 0; tries < 8 && !accepted; ++tries, step *= 0.5) accepted = moveTo(before, x + step * g) < worst;
    }

    Rod& rod;
    const bool warped, turnFrame;
    const cga::Rotor toFrame;
    const Eigen::Index nFree;
    double largest = 0;  // the largest residual force on a free node, N
    std::vector<Eigen::VectorXd> dX, dG;  // differences of iterates and of their updates
    Eigen::VectorXd xPrev, gPrev;
};

StaticReport Rod::solveStatic(int maxIterations, double tolerance) {
    if (m_freeNodes.size() == m_screws.size())
        throw std::domain_error("Rod::solveStatic: no node is pinned or driven, a free rod has no equilibrium");
    // Nothing half-done: a failed solve leaves the rod as it was.
    const std::vector<cga::Motor> screws = m_screws;
    const std::vector<cga::Twist> twists = m_twists;
    try {
        return solveStaticFrom(maxIterations, tolerance);
    } catch (const std::exception& e) {
        m_screws = screws;
        m_twists = twists;
        refreshPositions();
        markConstraintsChanged();
        throw std::domain_error(std::string(e.what()) + " (Rod::solveStatic: the rod is left as it was)");
    }
}

StaticReport Rod::solveStaticFrom(int maxIterations, double tolerance) {
    StaticReport report;
    for (int i : m_freeNodes) m_twists[static_cast<size_t>(i)] = cga::Twist{};
    refreshVelocities();
    StaticIteration it(*this);
    // Converged when the largest residual is below tolerance times the largest nodal load.
    double scale = 0;
    const auto& masses = m_settings->masses();
    for (int i : m_freeNodes)
        scale = std::max(scale, cga::norm(masses[static_cast<size_t>(i)] * m_gravity + m_externalForces[static_cast<size_t>(i)]));
    it.residual();
    if (scale == 0) scale = std::max(it.largest, 1e-300);
    // The iteration also ends at round-off: an update below 1e-10 of the rod's size.
    double size = 0;
    for (size_t i = 1; i < m_restPositions.size(); ++i) size = std::max(size, cga::norm(m_restPositions[i] - m_restPositions[0]));
    bool settled = false, factorised = false;
    for (report.iterations = 0; report.iterations < maxIterations && it.largest > tolerance * scale && !settled;
         ++report.iterations) {
        if (!factorised || (it.warped && report.iterations % 3 == 0)) {
            it.factorise();
            factorised = true;
        }
        const Eigen::VectorXd g = it.update();
        const Eigen::VectorXd x = it.freeValues(m_positions);
        settled = g.cwiseAbs().maxCoeff() < 1e-10 * size;
        const std::vector<cga::Motor> before = m_screws;
        const double worst = it.largest;
        const bool accepted = it.xPrev.size() && it.anderson(x, g, before, worst);
        it.xPrev = x;
        it.gPrev = g;
        if (!accepted) it.plainStep(x, g, before, worst);
        if (!std::isfinite(it.largest) || !std::isfinite(x.sum() + g.sum()))
            throw std::domain_error("Rod::solveStatic: the iteration diverged");
    }
    report.residual = it.largest;
    report.converged = it.largest <= tolerance * scale || settled;
    markConstraintsChanged();
    return report;
}

}  // namespace cgarods
