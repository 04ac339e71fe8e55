// The static solver: the free nodes moved to equilibrium under the present loads by Newton's
// method with the exact tangent (corotational_tangent.h for PerElement warping), a backtracking
// line search on the potential energy, and load stepping where the full load is too far for
// Newton.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "elastic_model.h"
#include "implicit_system.h"
#include "rod_internal.h"

namespace cgarods {

using detail::inverse;

// One solve's iterates and the rod they move: Newton steps K_t dx = f(x) over the free nodes,
// K_t the tangent of the elastic forces plus the planes' contact springs where they touch.
struct Rod::StaticIteration {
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
        residualNorm = std::sqrt(sum);
        return residualNorm;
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

    // Newton's step dx = K_t^-1 f at the present state (that of the last residual()): with the
    // exact tangent, or with the rotations held (K_R).
    Eigen::VectorXd newtonStep(bool exact) {
        const double* tangent = warped ? rod.m_elasticModel->tangent({rod.m_screws, rod.m_positions, rod.m_velocities}, exact) : nullptr;
        LinearSystem& S = *rod.m_system;
        if (!S.patternValid) S.buildPattern(rod, rod.m_elasticModel->pattern());
        S.fill(rod, rod.m_elasticModel->pattern(), tangent, 0.0, 1.0);
        addPlaneSprings(S);
        if (!S.factoriseNewton()) throw std::domain_error("Rod::solveStatic: the stiffness is singular");
        return S.newtonLdlt.solve(freeValues(rod.m_forces));
    }

    // k n n^T on each node that touches a plane (in the solve's frame).
    void addPlaneSprings(LinearSystem& S) const {
        for (size_t p = 0; p < rod.m_planes.size(); ++p) {
            cga::Vec3 n{rod.m_planes[p].e1, rod.m_planes[p].e2, rod.m_planes[p].e3};
            if (turnFrame) n = cga::apply(toFrame, n);
            const double nn[3] = {n.x, n.y, n.z};
            for (int i : rod.m_freeNodes) {
                if (!rod.m_planeTouch[p][static_cast<size_t>(i)]) continue;
                const int d = rod.m_freeDof[static_cast<size_t>(i)];
                for (int r = 0; r < 3; ++r)
                    for (int c = 0; c < 3; ++c)
                        if (double* e = S.entry(d + r, d + c)) *e += rod.m_contact.hardness * nn[r] * nn[c];
            }
        }
    }

    // Newton at the present load, from the present state: until the largest residual is below
    // `target`, a step no halving makes better (false), or `budget` iterations (false).
    bool converge(double target, int& iterations, int budget) {
        residual();
        while (largest > target) {
            if (iterations >= budget) return false;
            ++iterations;
            // The exact tangent far from equilibrium may be indefinite (a compressed element's
            // geometric terms), and its step then no descent: K_R (positive) serves instead.
            Eigen::VectorXd dx = newtonStep(true);
            if (potential && !(freeValues(rod.m_forces).dot(dx) > 0)) dx = newtonStep(false);
            const Eigen::VectorXd x = freeValues(rod.m_positions);
            const std::vector<cga::Motor> before = rod.m_screws;
            // Armijo on the potential energy where the forces have one (its slope along dx is
            // -f . dx < 0 for a positive tangent); on the residual norm otherwise. The residual
            // is the wrong measure far from equilibrium: Newton's first step from a straight
            // cantilever stretches it (the linear solution), which raises the residual ten
            // thousandfold though it lowers the energy.
            const double energy0 = potentialEnergy(), slope = -freeValues(rod.m_forces).dot(dx), norm0 = residualNorm;
            bool better = false;
            double step = 1.0;
            for (int halving = 0; halving < 16 && !better; ++halving, step *= 0.5) {
                moveTo(before, x + step * dx);
                // Near equilibrium the energy's change falls below its round-off: there the
                // residual decides.
                const double energy = potentialEnergy(), roundOff = 1e-12 * (std::abs(energy0) + rod.m_diagnostics.elasticEnergy);
                const bool lower = residualNorm < (1.0 - 1e-4 * step) * norm0;
                better = std::isfinite(residualNorm) &&
                         (potential ? energy <= energy0 + 1e-4 * step * slope || (std::abs(energy - energy0) <= roundOff && lower)
                                    : lower);
            }
            if (!better) {
                moveTo(before, x);
                return false;
            }
        }
        return true;
    }

    // Elastic and contact energy less the loads' work from the origin at the present state (that
    // of the last residual()), J.
    double potentialEnergy() const {
        const auto& masses = rod.m_settings->masses();
        double work = 0;
        for (size_t i = 0; i < rod.m_positions.size(); ++i)
            work += rod.m_loadScale * cga::dot(masses[i] * rod.m_gravity + rod.m_externalForces[i], rod.m_positions[i]);
        return rod.m_diagnostics.elasticEnergy + rod.m_contactEnergy - work;
    }

    Rod& rod;
    // PerVertex forces have no potential (elastic_per_vertex.cpp): its line search takes the
    // residual norm.
    const bool potential = rod.m_settings->warping() != Warping::PerVertex;
    const bool warped, turnFrame;
    const cga::Rotor toFrame;
    const Eigen::Index nFree;
    double largest = 0, residualNorm = 0;  // the largest residual force on a free node and the 2-norm, N
};

StaticReport Rod::solveStatic(int maxIterations, double tolerance) {
    if (m_freeNodes.size() == m_screws.size())
        throw std::domain_error("Rod::solveStatic: no node is pinned or driven, a free rod has no equilibrium");
    if (maxIterations < 1 || !std::isfinite(tolerance) || !(tolerance > 0))
        throw std::invalid_argument("Rod::solveStatic: maxIterations must be >= 1 and tolerance finite and > 0");
    // Nothing half-done: a failed solve leaves the rod as it was.
    const std::vector<cga::Motor> screws = m_screws;
    const std::vector<cga::Twist> twists = m_twists;
    try {
        return solveStaticFrom(maxIterations, tolerance);
    } catch (const std::exception& e) {
        m_loadScale = 1.0;
        m_screws = screws;
        m_twists = twists;
        refreshPositions();
        markConstraintsChanged();
        throw std::domain_error(std::string(e.what()) + " (Rod::solveStatic: the rod is left as it was)");
    }
}

// Load stepping: the loads (gravity, wrenches) scaled by lambda, from the full load down. Where
// Newton fails at a load (its line search stalls, or it takes more than a stage's iterations),
// the rod goes back to the last load it converged at and tries half the way; each success lets
// the next stage go twice as far. Converged means the largest residual force at the full load is
// below tolerance times the largest nodal load, and nothing else.
StaticReport Rod::solveStaticFrom(int maxIterations, double tolerance) {
    StaticReport report;
    for (int i : m_freeNodes) m_twists[static_cast<size_t>(i)] = cga::Twist{};
    refreshVelocities();
    StaticIteration it(*this);
    double scale = 0;
    const auto& masses = m_settings->masses();
    for (int i : m_freeNodes)
        scale = std::max(scale, cga::norm(masses[static_cast<size_t>(i)] * m_gravity + m_externalForces[static_cast<size_t>(i)]));
    it.residual();
    if (scale == 0) scale = std::max(it.largest, 1e-300);
    // The residual's round-off: a force sums products of K's entries with offsets of the rod's
    // size, each exact to 1e-16 of it; 1e-14 of the largest such product is where it stops
    // falling (a light tip load on a stiff cantilever reaches 1.4e-10 N there, below 1e-9 of the
    // load). A tolerance below it is met there.
    double size = 0, stiffest = 0;
    for (size_t i = 1; i < m_restPositions.size(); ++i) size = std::max(size, cga::norm(m_restPositions[i] - m_restPositions[0]));
    for (double k : m_elasticModel->pattern().values()) stiffest = std::max(stiffest, std::abs(k));
    const double floor = 1e-14 * stiffest * size;
    tolerance = std::max(tolerance, floor / scale);
    constexpr int kStage = 25;  // Newton iterations a load stage may take
    double done = 0, increment = 1.0;  // the load converged at, and the next stage's step
    std::vector<cga::Motor> converged = m_screws;
    while (report.iterations < maxIterations) {
        const double load = std::min(1.0, done + increment);
        m_loadScale = load;
        const bool full = load == 1.0;
        // An intermediate stage need not be tight: Newton from it converges at the next.
        const double target = (full ? tolerance : std::max(tolerance, 1e-3)) * scale * load;
        if (it.converge(target, report.iterations, std::min(maxIterations, report.iterations + kStage))) {
            done = load;
            converged = m_screws;
            if (full) break;
            increment *= 2;
        } else {
            if (report.iterations >= maxIterations && full && std::isfinite(it.largest)) break;  // the last iterate stays
            m_screws = converged;  // back to the last converged load, half the way
            refreshPositions();
            increment *= 0.5;
            if (increment < 1e-4 || report.iterations >= maxIterations) break;  // no load step gets further
        }
    }
    m_loadScale = 1.0;
    it.residual();
    report.residual = it.largest;
    report.loadReached = done;
    report.converged = done == 1.0 && it.largest <= tolerance * scale;
    if (!std::isfinite(report.residual)) throw std::domain_error("Rod::solveStatic: the iteration diverged");
    markConstraintsChanged();
    return report;
}

}  // namespace cgarods
