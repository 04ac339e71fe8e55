// The Cosserat rod's Newton solves over its chain (cosserat_internal.h): the implicit step and
// the static solve. Each node's unknown is a body twist, 6 DOFs; a segment couples only its two
// nodes, so Newton's matrix is block-tridiagonal in 6 x 6 blocks and is solved by block LU along
// the chain in O(N) (CosseratChainSystem). The linear algebra is plain Eigen; the motors move by
// the motor exponential (eq. 11) and the strains come from the motor log (cosserat_segment.cpp).
#include <cmath>
#include <memory>
#include <stdexcept>

#include "cosserat_internal.h"

namespace cgarods {

using detail::Mat6;
using detail::Vec6;
using In = CosseratRod::Internals;

void CosseratChainSystem::reset(size_t n) {
    D.assign(n, Mat6::Zero());
    U.assign(n > 0 ? n - 1 : 0, Mat6::Zero());
    L.assign(n > 0 ? n - 1 : 0, Mat6::Zero());
}

bool CosseratChainFactor::factorise(const CosseratChainSystem& A) {
    const size_t n = A.D.size();
    inverse.resize(n);
    upper.resize(n > 0 ? n - 1 : 0);
    lower = A.L;
    for (size_t i = 0; i < n; ++i) {
        Mat6 Di = A.D[i];
        if (i > 0) Di.noalias() -= A.L[i - 1] * upper[i - 1];
        if (!Di.allFinite() || !detail::invertByBlocks(Di, inverse[i])) return false;
        if (i + 1 < n) upper[i].noalias() = inverse[i] * A.U[i];
    }
    return true;
}

bool CosseratChainFactor::solve(std::vector<Vec6>& b) const {
    const size_t n = inverse.size();
    Vec6 t;
    for (size_t i = 0; i < n; ++i) {
        if (i > 0) b[i].noalias() -= lower[i - 1] * b[i - 1];
        t.noalias() = inverse[i] * b[i];
        b[i] = t;
    }
    for (size_t i = n - 1; i-- > 0;) b[i].noalias() -= upper[i] * b[i + 1];
    for (const Vec6& x : b)
        if (!x.allFinite()) return false;
    return true;
}

bool CosseratChainSystem::solve(std::vector<Vec6>& b) const {
    CosseratChainFactor factor;
    return factor.factorise(*this) && factor.solve(b);
}

void CosseratChainSystem::addPair(size_t s, const In::Mat12& K, const Mat6& right0, const Mat6& right1) {
    D[s] += K.topLeftCorner<6, 6>() * right0;
    U[s] += K.topRightCorner<6, 6>() * right1;
    L[s] += K.bottomLeftCorner<6, 6>() * right0;
    D[s + 1] += K.bottomRightCorner<6, 6>() * right1;
}

namespace {

// A held component's row and column (a clamp's six, a pin's three linear ones): the identity,
// no coupling, a zero right side.
void holdRows(const CosseratRod& rod, CosseratChainSystem& A, std::vector<Vec6>& rhs) {
    const size_t n = A.D.size();
    for (size_t k = 0; k < n; ++k) {
        const int mask = rod.held(static_cast<int>(k));
        for (int c = 0; c < 6; ++c) {
            if (!(mask & (1 << c))) continue;
            A.D[k].row(c).setZero();
            A.D[k].col(c).setZero();
            A.D[k](c, c) = 1;
            rhs[k][c] = 0;
            if (k > 0) A.L[k - 1].row(c).setZero(), A.U[k - 1].col(c).setZero();
            if (k + 1 < n) A.U[k].row(c).setZero(), A.L[k].col(c).setZero();
        }
    }
}

double largest(const std::vector<Vec6>& r) {
    double m = 0;
    for (const Vec6& x : r) m = std::max(m, x.lpNorm<Eigen::Infinity>());
    return m;
}

// The wrenches' round-off, N: a strain near its rest value 1 (the stretch) is known to 1e-16,
// which E A makes a force (2e-13 N on a slender rod whose load is 2e-4 N); 1e-13 E A.
double roundOff(const CosseratRod& rod) {
    const CosseratSettings& s = rod.settings();
    return 1e-13 * s.material.youngsModulus() * s.section.area();
}

double squared(const std::vector<Vec6>& r) {
    double m = 0;
    for (const Vec6& x : r) m += x.squaredNorm();
    return m;
}

// The backward Euler step's iterate: motors, wrenches and residual at body twists V+.
struct ImplicitIterate {
    const CosseratRod& rod;
    double dt;
    const CosseratCouplings* couplings;  // contacts and holds, or null
    const std::vector<cga::Motor>& M0;
    const std::vector<Vec6>& V0;
    std::vector<Mat6> holdK;  // the holds' stiffness (holdStiffnesses)
    std::vector<cga::Motor> M;
    std::vector<Vec6> W, r;
    std::vector<In::SegmentState> segments;  // the iterate's (assemble's stiffness)
    double potential = 0;  // the step's incremental potential (lineSearch)

    // r_i = M_i (V+ - V) + dt ((w x I w; m w x v) + alpha M_i V+ - W_i(M+, V+)), the motors
    // M+ = M exp(1/2 dt V+) (eq. 11 with the new twist); returns |r|^2.
    double evaluate(const std::vector<Vec6>& V) {
        const double alpha = rod.settings().material.rayleighAlpha();
        M = M0;
        for (size_t i = 0; i < M.size(); ++i)
            M[i] = rod.isClamped(static_cast<int>(i)) ? In::heldMotor(rod, static_cast<int>(i))
                                                      : M0[i] * cga::exp(detail::twistOf(0.5 * dt * V[i]));
        potential = In::wrenches(rod, M, V, W, true, &segments) + In::loadPotential(rod, M);
        if (couplings) potential += In::couplingWrenches(*couplings, holdK, dt, M0, M, W);
        r.resize(V.size());
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const size_t k = static_cast<size_t>(i);
            const Vec6 m = In::massDiagonal(rod, i), dV = V[k] - V0[k];
            r[k] = m.cwiseProduct(dV) + dt * (In::gyroscopic(rod, i, V[k]) + alpha * m.cwiseProduct(V[k]) - W[k]);
            const int mask = rod.held(i);
            for (int c = 0; c < 6; ++c)
                if (mask & (1 << c)) r[k][c] = 0;  // held: V's component is given
            // alpha's damping dt alpha M V+ as the gradient of its dissipation potential, so that
            // the potential and the residual agree on it (the line search takes either criterion;
            // the gyroscopic term and the log's Jacobian stay where they disagree).
            potential += 0.5 * dV.dot(m.cwiseProduct(dV)) + 0.5 * dt * alpha * V[k].dot(m.cwiseProduct(V[k]));
        }
        const double merit = squared(r);
        return std::isfinite(merit) ? merit : INFINITY;
    }

    // Newton's matrix at the iterate: d r / d V+. A motor moves by M+ exp(1/2 J_r(dt V) dt dV)
    // when V+ moves by dV, so the stiffness K (= -dW/dd) enters times dt^2 J_r(dt V+).
    void assemble(const std::vector<Vec6>& V, CosseratChainSystem& A) const {
        const double alpha = rod.settings().material.rayleighAlpha();
        const size_t n = V.size();
        A.reset(n);
        std::vector<Mat6> move(n);
        for (size_t i = 0; i < n; ++i) move[i] = (dt * dt) * detail::rightJacobian(dt * V[i]);
        for (size_t s = 0; s + 1 < n; ++s) {
            const int seg = static_cast<int>(s);
            A.addPair(s, In::segmentStiffness(rod, segments[s]), move[s], move[s + 1]);
            if (rod.settings().material.rayleighBeta() > 0)
                A.addPair(s, In::segmentDamping(rod, seg, M[s], M[s + 1]), dt * Mat6::Identity(), dt * Mat6::Identity());
        }
        for (size_t i = 0; i < n; ++i) {
            const int node = static_cast<int>(i);
            A.D[i] += (1 + dt * alpha) * In::mass(rod, node) + dt * In::gyroscopicDerivative(rod, node, V[i]) +
                      In::loadStiffness(rod, node, M[i]) * move[i];
        }
        if (couplings) In::addCouplingStiffness(*couplings, holdK, dt, M0, M, move, A);
    }
};

// Backtracking along dV from V: the first of 1, 1/2, ... that lowers |r|^2 (Armijo) or the
// iterate's potential (Armijo along `slope`, its derivative along dV: the step's incremental
// potential, whose gradient is the residual but for the gyroscopic and damping terms, or the
// static solve's total potential). |r|^2 alone stalled the slender elastica: it mixes forces
// and torques, and a Newton step that turns the segments stretches them at first (the axial
// residual of E A rises while the potential falls). False when none of 20 does (V and the
// iterate are then back at the start).
template <class Iterate>
bool lineSearch(Iterate& it, std::vector<Vec6>& V, const std::vector<Vec6>& dV, double& merit, double slope) {
    const std::vector<Vec6> start = V;
    const double potential0 = it.potential;
    double step = 1;
    for (int k = 0; k < 20; ++k, step *= 0.5) {
        for (size_t i = 0; i < V.size(); ++i) V[i] = start[i] + step * dV[i];
        const double trial = it.evaluate(V);
        if (trial <= (1 - 1e-4 * step) * merit ||
            (slope < 0 && std::isfinite(trial) && it.potential <= potential0 + 1e-4 * step * slope)) {
            merit = trial;
            return true;
        }
    }
    V = start;
    merit = it.evaluate(V);
    return false;
}

double along(const std::vector<Vec6>& g, const std::vector<Vec6>& d) {
    double s = 0;
    for (size_t i = 0; i < g.size(); ++i) s += g[i].dot(d[i]);
    return s;
}

}  // namespace

namespace {

// What a kept Newton matrix was made for besides dt: the couplings' nodes and kinds (a contact's
// segment, a hold's node and whether it holds the frame). Holds, gravity and loads set from
// outside a step forget the matrix (forgetNewtonMatrix).
std::vector<int> couplingKey(const CosseratCouplings* couplings) {
    std::vector<int> key;
    if (!couplings) return key;
    key.reserve(couplings->contacts.size() + couplings->holds.size() + 1);
    for (const CosseratContact& c : couplings->contacts) key.push_back(c.segment);
    key.push_back(-1);
    for (const CosseratHold& h : couplings->holds) key.push_back(2 * h.node + (h.orientation ? 1 : 0));
    return key;
}

// A kept matrix is made anew when an iteration with it shrank the residual by less than this:
// the full Newton iteration's quadratic rate would have, near a solution, and a matrix of an
// earlier step then costs more iterations than a new one. 0.15, 0.25 and 0.4 cost the same to
// 4% (instructions counted by callgrind over the swinging 100-segment rod and cosserat_cables).
constexpr double kSlowContraction = 0.25;

// Newton's matrix, kept in the rod from step to step (a simplified Newton iteration: Hairer and
// Wanner, Solving ODEs II, IV.8) and made anew at the present iterate when it was made for
// another dt or other couplings, converges slowly or gives no descent. The converged step is
// the same backward Euler step, to the same tolerance, as full Newton's.
struct KeptMatrix {
    std::shared_ptr<In::NewtonMatrix>& kept;
    std::vector<int> key;
    double dt;
    bool current = false;  // made at the present iterate
    int made = 0;

    bool serves() const { return kept && kept->dt == dt && kept->key == key; }
    void remake(const CosseratRod& rod, const ImplicitIterate& it, const std::vector<Vec6>& V) {
        if (!kept) kept = std::make_shared<In::NewtonMatrix>();
        CosseratChainSystem A;
        it.assemble(V, A);
        std::vector<Vec6> none(V.size(), Vec6::Zero());
        holdRows(rod, A, none);
        if (!kept->factor.factorise(A)) throw std::runtime_error("CosseratRod::step: the implicit step's matrix is singular");
        kept->key = key;
        kept->dt = dt;
        current = true;
        ++made;
    }
};

// The first iterate: V moved on by the last step's change of it (a constant acceleration),
// which starts Newton nearer a smooth motion's solution than V: over cosserat_cables' first 6 s,
// 2.38 iterations a step from V, 2.17 from V plus the last change. Not further: extrapolating
// the last two changes (1.70 iterations) led cosserat_twist's buckling rod to another root of
// the step at 5.7 s, twice the elastic energy, and Newton failed there (from V, from V plus the
// last change, at every tolerance from 1e-5 to 1e-10, the same end state to six digits). The
// change leaves out what came between the steps (another rod's impulses), as V has it. Not with
// contacts: their force's kink at zero is a motion's turn, and a rod landing end first from the
// predicted twists crawled past the 30 iterations' budget (from V: within 22).
void firstIterate(const CosseratRod& rod, const In::NewtonMatrix* kept, double dt, const CosseratCouplings* couplings,
                  const std::vector<Vec6>& V0, std::vector<Vec6>& V) {
    const size_t n = V0.size();
    const bool contacts = couplings && !couplings->contacts.empty();
    const bool last = !contacts && kept && kept->dt == dt && kept->lastChange.size() == n;
    for (size_t i = 0; i < n; ++i) {
        V[i] = V0[i];
        if (last) V[i] += kept->lastChange[i];
        In::holdTwist(rod, static_cast<int>(i), V[i]);  // a held component is the hold's
    }
}

// Converged when no node's residual momentum exceeds newtonTolerance of the step's momentum
// scale: the largest M V at the start and dt W of the first iterate; no lower than dt times the
// wrenches' round-off (solveStatic's floor).
double stepTolerance(const CosseratRod& rod, double dt, const CosseratCouplings* couplings, const ImplicitIterate& it,
                     const std::vector<Vec6>& V0) {
    double scale = dt * largest(it.W);
    for (int i = 0; i < rod.nodeCount(); ++i)
        scale = std::max(scale, (In::mass(rod, i) * V0[static_cast<size_t>(i)]).lpNorm<Eigen::Infinity>());
    const double floor = std::max(roundOff(rod), couplings ? In::couplingRoundOff(*couplings, it.holdK, it.M0) : 0.0);
    return std::max(rod.settings().newtonTolerance * scale, dt * floor);
}

}  // namespace

void In::implicitStep(CosseratRod& rod, double dt, const CosseratCouplings* couplings, std::vector<cga::Motor>& Mout,
                      std::vector<cga::Twist>& Tout) {
    const size_t n = Mout.size();
    std::vector<Vec6> V0(n), V(n);
    for (size_t i = 0; i < n; ++i) V0[i] = detail::plucker(Tout[i]);
    const std::vector<cga::Motor> M0 = Mout;
    ImplicitIterate it{rod, dt, couplings, M0, V0, couplings ? holdStiffnesses(*couplings) : std::vector<Mat6>{}, {}, {}, {}, {}};
    KeptMatrix matrix{rod.m_newton.matrix, couplingKey(couplings), dt};
    firstIterate(rod, matrix.kept.get(), dt, couplings, V0, V);
    double merit = it.evaluate(V);
    const double tolerance = stepTolerance(rod, dt, couplings, it, V0);
    int& iterations = rod.m_lastIterations;
    iterations = 0;
    if (!matrix.serves()) matrix.remake(rod, it, V);
    // A residual that stops falling (by half an iteration) once below 1e-8 of the first has met
    // round-off: a stiff hold's force k (x - target) cancels digits the tolerance's floor above
    // does not count (a hose held by a kinematic hand stalled at 7e-10 of its first residual).
    const double first = largest(it.r);
    double previous = first, meritBack = -1, meritTwoBack = -1;
    while (largest(it.r) > tolerance) {
        if (iterations == 30)
            throw std::runtime_error("CosseratRod::step: the implicit step's Newton iteration did not converge in 30 iterations");
        std::vector<Vec6> dV = it.r;  // held components are zero in r
        for (Vec6& x : dV) x = -x;
        const bool solved = matrix.kept->factor.solve(dV);
        if (!solved && matrix.current) throw std::runtime_error("CosseratRod::step: the implicit step's matrix is singular");
        // The line search takes a lower |r|^2 or a lower potential; where a step and its way back
        // each lower one of them (a friction or contact kink: a dragged hose cycled so for 30
        // iterations), the iterate returns to its |r|^2 of two iterations back: the next search
        // then asks for a lower |r|^2 only (slope 0 turns the potential's criterion off).
        const bool cycling = meritTwoBack > 0 && std::abs(merit - meritTwoBack) <= 1e-2 * meritTwoBack;
        const double meritBefore = merit;
        const bool descended = solved && lineSearch(it, V, dV, merit, cycling ? 0.0 : along(it.r, dV));
        if (solved) ++iterations;
        if (!descended && !matrix.current) {
            matrix.remake(rod, it, V);  // an earlier iterate's matrix gave no descent: this iterate's
            continue;
        }
        meritTwoBack = meritBack;
        meritBack = meritBefore;
        const double now = largest(it.r);
        if (!descended && now > tolerance && now > 1e-8 * first)
            throw std::runtime_error("CosseratRod::step: the implicit step's line search found no descent");
        if (now > 0.5 * previous && now <= 1e-8 * first) break;
        matrix.current = false;
        if (now > tolerance && now > kSlowContraction * previous) matrix.remake(rod, it, V);
        previous = now;
    }
    rod.m_lastMatrices = matrix.made;
    matrix.kept->lastChange.resize(n);
    for (size_t i = 0; i < n; ++i) {
        matrix.kept->lastChange[i] = V[i] - V0[i];
        Mout[i] = rod.isClamped(static_cast<int>(i)) ? it.M[i] : cga::normalised(it.M[i]);
        Tout[i] = detail::twistOf(V[i]);
    }
}

double CosseratRod::maxStableTimeStep() const {
    // The stiffness blocks at the present motors (symmetrised), scaled by M^-1/2; held
    // components out.
    const size_t n = m_motors.size();
    const std::vector<Vec6> zero(n, Vec6::Zero());
    std::vector<Vec6> W;
    std::vector<Internals::SegmentState> segments;
    Internals::wrenches(*this, m_motors, zero, W, false, &segments);
    CosseratChainSystem K;
    K.reset(n);
    for (size_t s = 0; s + 1 < n; ++s) {
        Internals::Mat12 Ks = Internals::segmentStiffness(*this, segments[s]);
        Ks = 0.5 * (Ks + Ks.transpose()).eval();
        K.addPair(s, Ks, Mat6::Identity(), Mat6::Identity());
    }
    std::vector<Vec6> scale(n);
    for (size_t i = 0; i < n; ++i) {
        scale[i] = Internals::mass(*this, static_cast<int>(i)).diagonal().cwiseSqrt().cwiseInverse();
        for (int c = 0; c < 6; ++c)
            if (held(static_cast<int>(i)) & (1 << c)) scale[i][c] = 0;
    }
    // omega_max^2: the largest eigenvalue of M^-1/2 K M^-1/2 by power iteration from a fixed,
    // mode-rich start, stopped when the Rayleigh quotient settles (from below), as the
    // tetrahedral rod's (rod_settings.cpp).
    std::vector<Vec6> z(n), u(n), y(n);
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 6; ++c)
            z[i][c] = scale[i][c] > 0 ? std::sin(1.0 + 12.9898 * static_cast<double>(6 * i + static_cast<size_t>(c))) : 0.0;
    double lambda = 0;
    for (int it = 0; it < 500; ++it) {
        const double norm = std::sqrt(squared(z));
        if (!(norm > 0)) return INFINITY;
        for (size_t i = 0; i < n; ++i) u[i] = scale[i].cwiseProduct(z[i]) / norm;  // M^-1/2 z / |z|
        for (size_t i = 0; i < n; ++i) {
            y[i] = K.D[i] * u[i];
            if (i > 0) y[i] += K.L[i - 1] * u[i - 1];
            if (i + 1 < n) y[i] += K.U[i] * u[i + 1];
            y[i] = scale[i].cwiseProduct(y[i]);  // M^-1/2 K M^-1/2 z / |z|
        }
        const double next = along(z, y) / norm;  // the Rayleigh quotient
        z = y;
        const bool settled = it > 20 && std::abs(next - lambda) <= 1e-6 * std::abs(next);
        lambda = next;
        if (settled) break;
    }
    if (!(lambda > 0)) return INFINITY;
    // With Rayleigh damping, central differences' dt < 2 / omega (sqrt(1 + xi^2) - xi).
    const double omega = std::sqrt(lambda);
    const double xi = 0.5 * (m_settings.material.rayleighAlpha() / omega + m_settings.material.rayleighBeta() * omega);
    return 2 / omega * (std::sqrt(1 + xi * xi) - xi);
}

namespace {

// The static solve's iterate: the motors moved by exp(1/2 d) from a start, and the wrenches
// there (V = 0), whose residual is the wrench itself.
struct StaticIterate {
    const CosseratRod& rod;
    const std::vector<cga::Motor>& M0;
    std::vector<cga::Motor> M;
    std::vector<Vec6> W, r, zero;
    std::vector<In::SegmentState> segments;
    double potential = 0;  // the total potential, elastic and the loads' (lineSearch)

    double evaluate(const std::vector<Vec6>& d) {
        M = M0;
        for (size_t i = 0; i < M.size(); ++i)
            if (!rod.isClamped(static_cast<int>(i))) M[i] = M0[i] * cga::exp(detail::twistOf(0.5 * d[i]));
        zero.assign(M.size(), Vec6::Zero());
        potential = In::wrenches(rod, M, zero, W, true, &segments) + In::loadPotential(rod, M);
        r = W;
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const int mask = rod.held(i);
            for (int c = 0; c < 6; ++c)
                if (mask & (1 << c)) r[static_cast<size_t>(i)][c] = 0;  // a held component's wrench is the hold's
        }
        const double merit = squared(r);
        return std::isfinite(merit) ? merit : INFINITY;
    }
};

}  // namespace

CosseratStaticResult CosseratRod::solveStatic(double tolerance, int maxIterations) {
    if (!(tolerance > 0) || !std::isfinite(tolerance))
        throw std::invalid_argument("CosseratRod::solveStatic: tolerance must be finite and > 0");
    if (maxIterations < 1) throw std::invalid_argument("CosseratRod::solveStatic: maxIterations must be >= 1");
    CosseratStaticResult result;
    Internals::forgetNewtonMatrix(*this);
    for (cga::Twist& T : m_twists) T = cga::Twist{};
    bool anchored = false;
    for (int c : m_held) anchored = anchored || c;
    if (!anchored) return result;  // a free rod under load has no equilibrium
    // The tolerance's scale: the largest nodal load (force or torque, gravity's included).
    double loadScale = 0;
    for (int i = 0; i < nodeCount(); ++i)
        loadScale = std::max(loadScale, Internals::loadWrench(*this, i, m_motors[static_cast<size_t>(i)]).lpNorm<Eigen::Infinity>());
    const double absolute = std::max(tolerance * (loadScale > 0 ? loadScale : 1.0), roundOff(*this));
    // Load stepping: the full load first; a load step whose Newton iteration stalls is taken
    // again from its start at half the increment.
    double done = 0, increment = 1;
    const std::vector<Vec6> zero(m_motors.size(), Vec6::Zero());
    while (done < 1 && increment > 1.0 / 1024 && result.iterations < maxIterations) {
        const double target = std::min(1.0, done + increment);
        m_loadScale = target;
        const std::vector<cga::Motor> start = m_motors;
        bool stalled = false;
        for (;;) {
            // Each iteration linearises at the present motors: K dd = W, so that the wrench
            // moved on by dd, W - K dd, vanishes; the motors then move by exp(1/2 s dd).
            StaticIterate it{*this, m_motors, {}, {}, {}, {}, {}};
            std::vector<Vec6> d(m_motors.size(), Vec6::Zero());
            double merit = it.evaluate(d);
            if (largest(it.r) <= absolute) break;
            if (result.iterations >= maxIterations) {
                stalled = true;
                break;
            }
            CosseratChainSystem A;
            A.reset(m_motors.size());
            for (int s = 0; s + 1 < nodeCount(); ++s) {
                const size_t k = static_cast<size_t>(s);
                A.addPair(k, Internals::segmentStiffness(*this, it.segments[k]), Mat6::Identity(), Mat6::Identity());
            }
            for (int i = 0; i < nodeCount(); ++i)
                A.D[static_cast<size_t>(i)] += Internals::loadStiffness(*this, i, m_motors[static_cast<size_t>(i)]);
            std::vector<Vec6> dd = it.r;
            holdRows(*this, A, dd);
            ++result.iterations;
            // The potential's gradient in d is -W = -r.
            if (!A.solve(dd) || !lineSearch(it, d, dd, merit, -along(it.r, dd))) {
                stalled = true;
                break;
            }
            m_motors = it.M;
        }
        if (stalled) {
            m_motors = start;
            increment *= 0.5;
            continue;
        }
        for (cga::Motor& M : m_motors) M = cga::normalised(M);
        done = target;
        ++result.loadSteps;
        increment = std::min(2 * increment, 1 - done);
    }
    m_loadScale = 1;
    StaticIterate last{*this, m_motors, {}, {}, {}, {}, {}};
    std::vector<Vec6> z(m_motors.size(), Vec6::Zero());
    last.evaluate(z);
    result.residual = largest(last.r);
    result.converged = done >= 1 && result.residual <= absolute;
    return result;
}

}  // namespace cgarods
