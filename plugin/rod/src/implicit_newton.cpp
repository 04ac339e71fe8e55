// The Newton implicit step: backward Euler with everything inside it. The free nodes' velocities
// v+ and the velocities V+ of the bodies the rod is coupled to solve
//   r(v+)  = M (v+ - v) - dt f(x + dt v+, v+)                       = 0   (each free node)
//   r_b(V+) = M_b (V+ - V) + dt sum_c J_c^T f_c(x + dt v+, v+, V+)  = 0   (each coupled body)
// f the whole force of computeForces: elastic (the warped model's), Rayleigh damping, gravity,
// loads, plane contacts, and the batch's contacts and attachments, f_c their share on the rod
// (the body takes -f_c). Newton's matrix is
//   A = (1 + dt alpha) M + (dt^2 + dt beta) K_t + sum_c (dt^2 k_c + dt c_c) J_c^T P_c J_c
// over rod and bodies, K_t the elastic tangent (exact for PerElement: corotational_tangent.h),
// P_c the contact's stiff directions (its normal; all three while friction sticks, and for an
// attachment). The rod's block keeps K's pattern (a contact's nodes share a surface triangle, so
// an element), factorised sparse; the bodies' 6 x 6 blocks are eliminated through their Schur
// complement (a small dense solve), so a light body on a stiff rod needs no short steps.
// Contact distances are still the CGA inner products of eq. (19) (couplingForces), and the
// nodes still move by the motor exponential of their twists (eq. 11, with T(t + dt)). The
// linear algebra (Eigen's sparse LDL^T) is plain.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "elastic_model.h"
#include "implicit_newton_step.h"

namespace cgarods {

using detail::inverse;
using detail::turn;

// Friction's Coulomb limit from the last accepted iterate's normal force, so that within an
// iteration it does not change with the normal motion (its derivative mu k t n^T would be an
// unsymmetric term of A). Lagging it at every iteration is a fixed-point iteration on top of
// Newton's, which converged linearly (a box on a steel bar: 12 iterations, unconverged), so
// the limits are frozen once the normal forces have settled to 5% (or after 3 lags), and the
// step then solves the problem with those limits to the tolerance (IPC's lagged friction,
// Li et al. 2020). Returns whether the residual changed (a sliding contact's limit did).
bool Rod::NewtonStep::lagFriction() {
    if (!rod.m_couplings || frictionFrozen) return false;
    const size_t n = rod.m_couplings->size();
    const bool first = frictionNormals.size() != n;
    frictionNormals.resize(n, 0.0);
    bool sliding = false;
    double change = 0, largest = 0;
    for (size_t j = 0; j < n; ++j) {
        const NodeCoupling& c = (*rod.m_couplings)[j];
        const bool contact = c.kind == NodeCoupling::Kind::Contact;
        const double normal = contact ? std::max(0.0, cga::dot(c.force, c.normal)) : 0.0;
        change = std::max(change, std::abs(normal - frictionNormals[j]));
        largest = std::max(largest, normal);
        frictionNormals[j] = normal;
        sliding = sliding || (contact && c.sliding && c.depth + c.pressure / c.hardness > 0);
    }
    rod.m_frictionNormals = &frictionNormals;
    frictionFrozen = (!first && change <= 0.05 * largest) || ++lags >= 3;
    return sliding;
}

// The moving bodies of the batch that this rod's couplings touch, and their masses (an
// inertia with a zero inverse in some direction, a locked axis, stays locked: a huge one).
void Rod::NewtonStep::findBodies() {
    if (!rod.m_couplings) return;
    slotOf.assign(rod.m_couplingBodies->size(), -1);
    for (const NodeCoupling& c : *rod.m_couplings) {
        if (c.body < 0 || slotOf[static_cast<size_t>(c.body)] >= 0) continue;
        const CouplingBody& b = (*rod.m_couplingBodies)[static_cast<size_t>(c.body)];
        if (!(b.inverseMass > 0)) continue;
        // A body at rest on supports that friction holds is held there, as the rigid solver
        // will hold it: out of the solve (its contacts are a still surface's), at rest on them.
        if (detail::restsOnSupports(b)) {
            detail::holdOnSupports((*rod.m_couplingBodies)[static_cast<size_t>(c.body)]);
            continue;
        }
        slotOf[static_cast<size_t>(c.body)] = static_cast<int>(bodies.size());
        bodies.push_back(c.body);
        const Mat3 Iinv = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(b.inverseInertia.data());
        Mat6 M = Mat6::Zero();
        M.topLeftCorner<3, 3>() = (1.0 / b.inverseMass) * Mat3::Identity();
        const double floor = 1e-9 * std::max(Iinv.trace(), b.inverseMass * 1e-6);
        M.bottomRightCorner<3, 3>() = (Iinv + floor * Mat3::Identity()).inverse();
        bodyMass.push_back(M);
        Vec6 v0;
        v0 << toEigen(b.linearVelocity), toEigen(b.angularVelocity);
        V0.push_back(v0);
    }
    // From velocities that do not move the bodies into their supports: there the supports'
    // stiff springs are nearly relaxed. From V0 (a box's g dt down) Newton's first step is the
    // springs' whole correction, which the line search cut at the first contact's touch.
    V = V0;
    for (size_t s = 0; s < bodies.size(); ++s) {
        CouplingBody held = body(s);
        detail::holdOnSupports(held);
        V[s] << toEigen(held.linearVelocity), toEigen(held.angularVelocity);
    }
    rb.assign(bodies.size(), Vec6::Zero());
    dV = rb;
}

// The bodies leave the step with the velocities the solve gave them, and the impulse that
// makes them: kickCouplings gave them dt f_c of the new state, which a Newton iteration
// stopped short of its tolerance leaves unequal to it (by far, for a stiff contact: a rate
// k dt^2 / m_b of the residual depth).
void Rod::NewtonStep::takeSolvedBodyVelocities() {
    for (size_t s = 0; s < bodies.size(); ++s) {
        CouplingBody& b = body(s);
        const Vec6 kicked = (Vec6() << toEigen(b.linearVelocity), toEigen(b.angularVelocity)).finished();
        const Vec6 extra = bodyMass[s] * (V[s] - kicked);  // N s, N m s about the centre
        b.impulse = b.impulse + cga::Vec3{extra[0], extra[1], extra[2]};
        b.angularImpulse = b.angularImpulse + cga::Vec3{extra[3], extra[4], extra[5]};
        b.linearVelocity = {V[s][0], V[s][1], V[s][2]};
        b.angularVelocity = {V[s][3], V[s][4], V[s][5]};
    }
}

// The energy budget's share of the moving bodies (rod_diagnostics.cpp takes the end's
// coupling power times dt): the kinetic energy they lost in the step, in place of their
// contacts' power at its end. Backward Euler dissipates, so the rod cannot have gained more
// than that; the end's power of a stiff contact's force (its damper's share, on a light
// body) is no measure of the work it did. Called at the end's evaluation.
void Rod::NewtonStep::creditBodyWork() {
    if (bodies.empty()) return;
    const double since = rod.m_time + rod.m_evalAhead - rod.m_couplingStart;
    for (const NodeCoupling& c : *rod.m_couplings) {
        if (slot(c) < 0) continue;
        cga::Vec3 p, vp;
        rod.couplingTarget(c, since, p, vp);
        if (c.kind == NodeCoupling::Kind::Contact && c.offset > 0 && c.offset - c.recoverySpeed * since > 0)
            vp = vp + c.recoverySpeed * c.normal;  // as couplingForces counted it
        rod.m_couplingPower -= cga::dot(c.force, vp);
    }
    for (size_t s = 0; s < bodies.size(); ++s)
        rod.m_couplingPower += 0.5 * (V0[s].dot(bodyMass[s] * V0[s]) - V[s].dot(bodyMass[s] * V[s])) / dt;
    rod.m_couplingPower += supportPower();
}

void Rod::NewtonStep::setBodyVelocities(const std::vector<Vec6>& W) {
    for (size_t s = 0; s < bodies.size(); ++s) {
        body(s).linearVelocity = {W[s][0], W[s][1], W[s][2]};
        body(s).angularVelocity = {W[s][3], W[s][4], W[s][5]};
    }
}

// Forces and residual at free velocities w and body velocities W; returns the squared
// residual norm (the line search's merit).
double Rod::NewtonStep::evaluate(const Eigen::VectorXd& w, const std::vector<Vec6>& W) {
    const auto& masses = rod.m_settings->masses();
    for (int i : rod.m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        const Eigen::Index d = rod.m_freeDof[k];
        vs[k] = {w[d], w[d + 1], w[d + 2]};
        xs[k] = S.x0[k] + dt * vs[k];
    }
    setBodyVelocities(W);
    rod.computeForces(xs, vs, fs, false);
    double merit = 0;
    const double alpha = rod.m_settings->material().rayleighAlpha();
    phi = rod.m_diagnostics.elasticEnergy + rod.m_contactEnergy;
    for (int i : rod.m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        const cga::Vec3 ri = masses[k] * (vs[k] - S.v0[k]) - dt * fs[k];
        r.segment<3>(rod.m_freeDof[k]) << ri.x, ri.y, ri.z;
        const cga::Vec3 dvk = vs[k] - S.v0[k];
        const cga::Vec3 load = masses[k] * rod.m_loadScale * rod.m_gravity + rod.m_loadScale * rod.m_externalForces[k];
        phi += 0.5 * masses[k] * (cga::dot(dvk, dvk) + dt * alpha * cga::dot(vs[k], vs[k])) - dt * cga::dot(load, vs[k]);
    }
    merit += r.squaredNorm();
    for (size_t s = 0; s < bodies.size(); ++s) {
        rb[s] = bodyMass[s] * (W[s] - V0[s]);
        phi += 0.5 * (W[s] - V0[s]).dot(rb[s]);
    }
    if (!bodies.empty())
        for (const NodeCoupling& c : *rod.m_couplings) {
            // About the body's point of the contact, as J_b has it (the node's own point
            // would add -[f]x dt J_r, an unsymmetric term that a deep first iterate's force
            // makes large on a light body: a 0.1 kg box was spun at 48 rad/s).
            const int s = slot(c);
            if (s >= 0) addBodyShare(c, s, c.force, rb[static_cast<size_t>(s)]);
        }
    addSupportForces(W);
    for (const Vec6& b : rb) merit += b.squaredNorm();
    return std::isfinite(merit) ? merit : INFINITY;
}

bool Rod::NewtonStep::converged() const {
    double worst = r.size() ? r.lpNorm<Eigen::Infinity>() : 0.0;
    for (const Vec6& b : rb) worst = std::max(worst, b.lpNorm<Eigen::Infinity>());
    return worst <= rod.m_implicit.tolerance * scale;
}

// The tolerance's momentum scale: the largest m |v| of a free node or a coupled body at the
// step's start and the largest dt |m g + f_ext| on a node: what the step moves, not the
// forces of its first iterate (a deep one's contact forces made a 1e-6 tolerance pass a
// residual of 1 N s on a 0.1 kg box). No lower than the residual's round-off: dt times 1e-14
// of the stiffest spring (K's entries, the contact hardness) times the rod's size.
void Rod::NewtonStep::momentumScale() {
    const auto& masses = rod.m_settings->masses();
    scale = 1e-300;
    for (int i : rod.m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        scale = std::max({scale, masses[k] * cga::norm(S.v0[k]),
                          dt * cga::norm(masses[k] * rod.m_gravity + rod.m_externalForces[k])});
    }
    for (size_t s = 0; s < bodies.size(); ++s) scale = std::max(scale, (bodyMass[s] * V0[s]).norm());
    if (!(S.stiffestK >= 0)) {  // K's and the rest shape's part, once (a pass over K's entries)
        S.stiffestK = 0;
        for (double k : rod.m_elasticModel->pattern().values()) S.stiffestK = std::max(S.stiffestK, std::abs(k));
        S.restSize = 0;
        for (const cga::Vec3& x : rod.m_restPositions) S.restSize = std::max(S.restSize, cga::norm(x - rod.m_restPositions[0]));
    }
    double stiffest = std::max(rod.m_contact.hardness, S.stiffestK);
    if (rod.m_couplings)
        for (const NodeCoupling& c : *rod.m_couplings) stiffest = std::max(stiffest, c.hardness);
    scale = std::max(scale, dt * 1e-14 * stiffest * S.restSize / rod.m_implicit.tolerance);
}

// Backtracking from the full step, or from just past the first touch (firstTouch); `merit`
// becomes the accepted iterate's. A trial is taken where it lowers the step's incremental
// potential phi (Armijo: backward Euler's step minimises phi = 1/2 dv^T M dv + E(x + dt v) +
// contact energy - dt load . v + the bodies' 1/2 dV^T M_b dV, whose gradient is the residual
// but for the dampers and sliding friction) or the squared residual. The residual alone took a
// box set on a steel bar through 12 iterations in 59 of 60 steps unconverged: across a stiff
// contact's kink Newton's step raises the residual while it lowers phi. A step that no halving
// makes better leaves the iterate where it was (false): the iteration ends at the best iterate
// so far.
bool Rod::NewtonStep::lineSearch(double& merit) {
    double step = 1.0;
    // Just past the first touch, into the contact by 1% of the step's overshoot: the next
    // iteration's A holds it.
    const double first = firstTouch();
    if (first < 1.0) step = first + 0.01 * (1.0 - first);
    const Eigen::VectorXd v0 = v;
    const std::vector<Vec6> W0 = V;
    const double phi0 = phi;
    const double slope = this->slope();
    for (int halving = 0; halving <= 12; ++halving, step *= 0.5) {
        v = v0 + step * dv;
        for (size_t s = 0; s < bodies.size(); ++s) V[s] = W0[s] + step * dV[s];
        const double trial = evaluate(v, V);
        if (trial <= (1.0 - 1e-4 * step) * merit || (slope < 0 && std::isfinite(trial) && phi <= phi0 + 1e-4 * step * slope)) {
            merit = trial;
            return true;
        }
    }
    v = v0;
    V = W0;
    return false;
}

// eq. (11) with T(t + dt): the free nodes move with their new twists.
void Rod::NewtonStep::moveNodes() {
    for (int i : rod.m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        const Eigen::Index d = rod.m_freeDof[k];
        const cga::Vec3 w{v[d], v[d + 1], v[d + 2]};
        const cga::Rotor Rinv = inverse(cga::rotorPart(rod.m_screws[k]));
        cga::Vec3 omega = cga::angular(rod.m_twists[k]);
        if (rod.m_hasExternalWrenches) omega = omega + stepTime * turn(Rinv, rod.m_externalTorques[k]);
        // BDF2's x+ = x^ + h v+ is not x + dt v+: the motor moves by the twist that carries the
        // node there in dt, and the node keeps v+ as its velocity.
        const cga::Vec3 move = rod.m_lastStepBdf2 ? (1.0 / stepTime) * (S.x0[k] + dt * w - rod.m_positions[k]) : w;
        rod.m_screws[k] = rod.m_screws[k] * cga::exp(0.5 * stepTime * cga::twist(omega, turn(Rinv, move)));
        rod.m_twists[k] = cga::twist(omega, turn(Rinv, w));
    }
}

// Newton's step: A [dv; dV] = -[r; r_b], the bodies through their Schur complement.
void Rod::NewtonStep::solve() {
    // A rod on its own may solve by CG (rod.h, WarpedSolver), from a zero step; a CG that
    // falls short, as a step long against the rod's fastest modes makes it, is factorised.
    S.held.valid = false;
    const WarpedSolver solver = rod.m_warpedSolver;
    Eigen::VectorXd rr = r;
    std::vector<Vec6> rrb = rb;
    const bool forced = addForcedForces(rr, rrb);
    const bool cg = solver == WarpedSolver::ConjugateGradient || (solver == WarpedSolver::Automatic && r.size() > 3000);
    if (bodies.empty() && cg) {
        S.cg.setTolerance(1e-10);
        S.cg.setMaxIterations(std::max<Eigen::Index>(100, S.matrix.rows()));
        S.cg.compute(S.matrix);
        dv = S.cg.solve(-rr);
        if (S.cg.info() == Eigen::Success && (!forced || slope() < 0)) return;
        if (S.cg.info() == Eigen::Success) {
            dv = S.cg.solve(-r);
            if (S.cg.info() == Eigen::Success) return;
        }
    }
    if (!S.factoriseNewton()) throw std::domain_error("the implicit system could not be factorised");
    holdMatrix();
    solveWithFactors(rr, rrb);
    // The forced contacts' step need not lower the step's energy (its pulls are not in it):
    // then the plain Newton step.
    if (forced && !(slope() < 0)) solveWithFactors(r, rb);
}

// This iteration's step (dv, dV): the chord step with the held matrix when `reuse` and it
// drives no contact in (one that would needs that contact in the matrix), else Newton's with
// the iterate's matrix, solved again while the contacts it holds change (at most five times).
// Returns whether it was a chord step.
bool Rod::NewtonStep::findStep(bool reuse) {
    if (reuse && solveReused()) {
        if (!addPenetrating()) return true;
        clearForced();
    }
    for (int round = 0;; ++round) {
        assemble(round > 0);
        solve();
        if (round == 5) break;
        const bool dropped = round > 0 && dropPulling();
        if (!addPenetrating() && !dropped) break;
    }
    return false;
}

// The step's energy's slope along (dv, dV): its gradient is the residual.
double Rod::NewtonStep::slope() const {
    double g = r.dot(dv);
    for (size_t s = 0; s < bodies.size(); ++s) g += rb[s].dot(dV[s]);
    return g;
}

bool Rod::needsNewton() const {
    return m_settings->warping() != Warping::None || !m_planes.empty() || (m_couplings && !m_couplings->empty()) ||
           m_implicit.scheme == ImplicitScheme::BDF2;
}

// BDF2 (second order): M (3 v+ - 4 v + v-) / 2 = dt f(x+, v+), x+ = (4 x - x-) / 3 + (2 dt / 3) v+,
// with x-, v- the last step's start. It is backward Euler's solve, M (v+ - v^) = h f(x^ + h v+),
// from x^ = (4 x - x-) / 3 and v^ = (4 v - v-) / 3 over h = 2 dt / 3: the Newton step takes it as
// it is. Returns h, and leaves x^, v^ in S (dt and x, v there for backward Euler). The history
// moves on either way.
double Rod::implicitStart(double dt) {
    LinearSystem& S = *m_system;
    bool movingBody = false;
    if (m_couplings)
        for (const NodeCoupling& c : *m_couplings)
            movingBody = movingBody || couplesMovingBody(c);
    m_lastStepBdf2 = m_implicit.scheme == ImplicitScheme::BDF2 && m_bdfValid && std::abs(m_bdfDt - dt) <= 1e-12 * dt && !movingBody;
    S.x0 = m_positions;
    S.v0 = m_velocities;
    if (m_lastStepBdf2)
        for (size_t i = 0; i < S.x0.size(); ++i) {
            S.x0[i] = (1.0 / 3.0) * (4.0 * m_positions[i] - m_bdfPositions[i]);
            S.v0[i] = (1.0 / 3.0) * (4.0 * m_velocities[i] - m_bdfVelocities[i]);
        }
    m_bdfPositions = m_positions;
    m_bdfVelocities = m_velocities;
    m_bdfDt = dt;
    m_bdfValid = false;  // until the step completes
    return m_lastStepBdf2 ? 2.0 * dt / 3.0 : dt;
}

void Rod::setImplicitSettings(const ImplicitSettings& s) {
    if (s.maxIterations < 1)
        throw std::invalid_argument("ImplicitSettings.maxIterations must be >= 1, got " + std::to_string(s.maxIterations));
    if (s.maxHalvings < 0 || s.maxHalvings > 10)
        throw std::invalid_argument("ImplicitSettings.maxHalvings must be in [0, 10], got " + std::to_string(s.maxHalvings));
    if (!std::isfinite(s.tolerance) || !(s.tolerance > 0)) {
        std::ostringstream msg;
        msg << "ImplicitSettings.tolerance must be finite and > 0, got " << s.tolerance;
        throw std::invalid_argument(msg.str());
    }
    const auto depth = [](double value, const char* field) {
        if (std::isfinite(value) && value >= 0) return;
        std::ostringstream msg;
        msg << "ImplicitSettings." << field << " must be finite and >= 0, got " << value;
        throw std::invalid_argument(msg.str());
    };
    depth(s.contactDampingDepth, "contactDampingDepth");
    depth(s.frictionStretch, "frictionStretch");
    m_implicit = s;
}

namespace {
// The residual's contraction (norm) below which the next iteration keeps the matrix: Newton's
// own, quadratic, is far below it; a chord step that does not reach it is followed by a fresh
// matrix.
constexpr double kChordContraction = 0.05;
// The same after a quasi-Newton iteration (implicit_newton_reuse.cpp), whose cost is a residual
// and a solve with held factors, a fraction of a fresh one's (tangent, factorisation): it goes
// on while it contracts by this. Measured on the 32 cables (one thread, 0.5 s, alternated
// runs): 0.5 took 6.0 iterations a step in 0.94 s, 0.25 took 5.3 in 1.05 s, 0.7 took 7.0 in
// 0.92 s, against Newton's 3.9 in 1.63 s.
constexpr double kQuasiContraction = 0.5;
}  // namespace

// The step's iterations from the warm start (whose squared residual is `merit`) until the
// residual is below the tolerance or the budget is spent.
void Rod::NewtonStep::iterate(double merit) {
    // The held matrix serves (a quasi-Newton step, implicit_newton_reuse.cpp) at the step's start
    // when quasiNewton is set, and after an iteration that contracted the residual 20-fold (a
    // fresh one) or 2-fold (a quasi-Newton one). Without quasiNewton it serves only after a
    // 20-fold contraction, as a chord step (no pairs). Those are iterations too, but the budget of
    // maxIterations counts the fresh ones (and every iteration stops at twice it), so they never
    // leave a step fewer Newton iterations. Quasi-Newton only for a step without contacts: with
    // them its held matrix seldom serves (their state changes) and gained nothing (rod_on_boxes,
    // many_rods: the same time).
    const bool quasi = rod.m_implicit.quasiNewton && !contactsInBatch();
    bool reuse = quasi;
    while (!rod.m_newtonConverged && rod.m_newtonFactorisations < rod.m_implicit.maxIterations) {
        clearForced();
        // With the limit of this iterate's normal forces: the residual changes only where
        // friction slides (the first iterate's evaluation had its own normal forces already).
        if (lagFriction() && rod.m_newtonIterations > 0) merit = evaluate(v, V);
        // The iterate and residual before it, for the quasi-Newton pair (only then: they are
        // two allocations an iteration).
        Eigen::VectorXd z0, g0;
        if (quasi) z0 = pack(v, V), g0 = pack(r, rb);
        const bool reused = findStep(reuse && rod.m_newtonIterations < 2 * rod.m_implicit.maxIterations);
        ++rod.m_newtonIterations;
        if (!reused) ++rod.m_newtonFactorisations;
        const double before = merit;
        const bool ok = lineSearch(merit);
        const double contraction = reused && quasi ? kQuasiContraction : kChordContraction;
        reuse = ok && merit <= contraction * contraction * before;
        if (!ok && reused) continue;  // a fresh matrix before the iteration gives up
        if (!ok) break;
        if (quasi) rememberPair(z0, g0);
        rod.m_newtonConverged = converged();
    }
}

void Rod::stepNewton(double dt) {
    LinearSystem& S = *m_system;
    if (!S.patternValid) S.buildPattern(*this, m_elasticModel->pattern());
    const double h = implicitStart(dt);
    advanceDrives(m_time + dt, dt);
    refreshPositions();  // the fixed nodes at t + dt
    NewtonStep N(*this, h);
    N.stepTime = dt;
    N.xs = m_positions;
    N.vs = m_velocities;
    N.fs.resize(m_positions.size());
    const Eigen::Index nFree = S.matrix.rows();
    N.v.resize(nFree);
    N.r.resize(nFree);
    for (int i : m_freeNodes) {
        const size_t k = static_cast<size_t>(i);
        N.v.segment<3>(m_freeDof[k]) << S.v0[k].x, S.v0[k].y, S.v0[k].z;  // warm start: v
    }
    N.findBodies();
    // Whatever ends the step (a failed factorisation throws, and Rod::step restores the rod),
    // the rod forgets the iteration's state (the lagged limits live in N) and the bodies keep
    // the velocities they came with unless the step completes.
    struct Reset {
        Rod& rod;
        NewtonStep& N;
        bool done = false;
        ~Reset() {
            rod.m_newtonIterating = false;
            rod.m_frictionNormals = nullptr;
            rod.m_evalAhead = 0;
            if (!done) N.setBodyVelocities(N.V0);
        }
    } reset{*this, N};
    m_evalAhead = dt;
    m_newtonIterating = true;
    double merit = N.evaluate(N.v, N.V);
    N.momentumScale();
    m_newtonIterations = 0;
    m_newtonFactorisations = 0;
    m_newtonConverged = N.converged();
    N.iterate(merit);

    N.moveNodes();
    m_newtonIterating = false;
    m_frictionNormals = nullptr;
    refreshPositions();
    N.setBodyVelocities(N.V);
    // The forces of the new state, friction anchors moved on, the couplings' impulses from them,
    // and the bodies' velocities from the solve (equal to those impulses' once converged).
    computeForces(m_positions, m_velocities, m_forces, true);
    N.creditBodyWork();
    N.setBodyVelocities(N.V0);
    kickCouplings(dt);
    N.takeSolvedBodyVelocities();
    reset.done = true;
    m_bdfValid = true;
}

}  // namespace cgarods
