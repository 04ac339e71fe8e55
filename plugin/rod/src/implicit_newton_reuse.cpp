// The Newton step's held matrix: the last fresh factorisation of A, kept across iterations and
// steps, and the quasi-Newton iteration that takes its steps with it (implicit_newton.cpp has
// the iteration that chooses between this and a fresh matrix).
//
// A step without contacts starts with the matrix of the step before and takes quasi-Newton
// iterations with it: L-BFGS (Liu, Bouaziz, Kavan 2017, "Quasi-Newton Methods for Real-Time
// Simulation of Hyperelastic Materials") with the held A^-1 as its initial inverse, from the
// curvature pairs of this step's iterates. Its residual is the iterate's, so it converges to the same solution as Newton; the
// held A is positive definite and each pair kept has s^T y > 0, so every step is a descent
// direction of the step's energy phi. The matrix changes little between steps (the rod turns
// by a small angle in one), which is what makes a factorisation per step the cost to avoid:
// it and the tangent's assembly were half of a cable's step.
#include <algorithm>
#include <cmath>

#include "implicit_newton_step.h"

namespace cgarods {

namespace {
// Curvature pairs kept (L-BFGS's memory): the steps of one Newton step are few.
constexpr size_t kPairs = 5;
}  // namespace

// After a fresh factorisation: what it was made for, and its Schur complement over the bodies.
void Rod::NewtonStep::holdMatrix() {
    LinearSystem::HeldMatrix& H = S.held;
    H.dt = dt;
    H.bodies = bodies;
    touchState(H.touch);
    H.valid = true;
    holdBodies();
    pairS.clear();  // pairs are corrections of the matrix they were taken with
    pairY.clear();
}

// The held matrix's body blocks from Arb and Abb: with A_rr = L D L^T (the LDL^T's factors, in
// the free DOFs' own fill-reducing order: LinearSystem::freeNodeOrder), Y = L^-1 A_rb and the
// Schur complement A_bb - A_rb^T A_rr^-1 A_rb = A_bb - Y^T D^-1 Y: the forward halves of
// A_rb's solves only (a column for each body DOF; the full solves and their product were 30%
// of `rod_on_boxes` at 1/60 s), the backward half left for the one vector that needs it
// (solveWithFactors). A later step assembles its own (assembleBodies) before it takes a step
// with the held rod block: a stiff attachment's lever arm turns with its body, and J_b's turn
// of the last step in a spring a million times the body's mass made the held Schur complement
// useless (a chord step 1,000 times too long on a cable's 0.2 kg box).
void Rod::NewtonStep::holdBodies() {
    LinearSystem::HeldMatrix& H = S.held;
    bodiesHeld = true;
    if (bodies.empty()) return;
    H.Arb = Arb;
    H.Y = Arb;
    S.newtonLdlt.forwardInPlace(H.Y);
    Eigen::MatrixXd DY = H.Y;
    S.newtonLdlt.diagonalInPlace(DY);
    H.Sb.compute(Abb - H.Y.transpose() * DY);
}

// [dv; dV] = -A^-1 [rodR; bodyR] with the held factors, the bodies through their Schur
// complement.
void Rod::NewtonStep::solveWithFactors(const Eigen::VectorXd& rodR, const std::vector<Vec6>& bodyR) {
    const LinearSystem::HeldMatrix& H = S.held;
    dv = S.newtonLdlt.solve(-rodR);
    if (bodies.empty()) return;
    Eigen::VectorXd rhs(static_cast<Eigen::Index>(6 * bodies.size()));
    for (size_t s = 0; s < bodies.size(); ++s) rhs.segment<6>(static_cast<Eigen::Index>(6 * s)) = -bodyR[s];
    rhs -= H.Arb.transpose() * dv;
    const Eigen::VectorXd y = H.Sb.solve(rhs);
    // dv -= A_rr^-1 A_rb y = L^-T D^-1 (Y y).
    Eigen::VectorXd t = H.Y * y;
    S.newtonLdlt.diagonalInPlace(t);
    S.newtonLdlt.backwardInPlace(t);
    dv -= t;
    for (size_t s = 0; s < bodies.size(); ++s) dV[s] = y.segment<6>(static_cast<Eigen::Index>(6 * s));
}

// Which contacts A holds and how (assemble: a plane contact's touch, a coupling's push, each
// one's friction anchor and slide), and which couplings there are: the held matrix serves only
// the same set, since a contact that starts or stops touching changes A by a stiff spring (a
// 0.1 kg box on a steel bar stopped the bar in float Bullet, its budget drained by chord steps
// across a touch).
void Rod::NewtonStep::touchState(std::vector<int>& out) const {
    out.clear();
    for (size_t p = 0; p < rod.m_planes.size(); ++p)
        for (int i : rod.m_freeNodes) {
            const size_t k = static_cast<size_t>(i);
            out.push_back(rod.m_planeTouch[p][k] + 4 * rod.m_anchored[p][k]);
        }
    supportState(out);
    if (!rod.m_couplings) return;
    for (const NodeCoupling& c : *rod.m_couplings) {
        out.push_back(static_cast<int>(pushing(c)) + 2 * c.anchored + 4 * c.sliding + 8 * static_cast<int>(c.kind));
        out.push_back(c.onTriangle() ? c.nodes[0] : c.node);
        out.push_back(c.onTriangle() ? c.nodes[1] : -1);
        out.push_back(c.onTriangle() ? c.nodes[2] : -1);
        out.push_back(c.body);
    }
}

// Whether the step has a contact to reckon with: a coupling contact of the batch (touching or
// not) or a node touching a plane.
bool Rod::NewtonStep::contactsInBatch() const {
    if (rod.m_couplings)
        for (const NodeCoupling& c : *rod.m_couplings)
            if (c.kind == NodeCoupling::Kind::Contact) return true;
    for (const auto& touches : rod.m_planeTouch)
        for (char t : touches)
            if (t) return true;
    return false;
}

Eigen::VectorXd Rod::NewtonStep::pack(const Eigen::VectorXd& rodPart, const std::vector<Vec6>& bodyPart) const {
    Eigen::VectorXd out(rodPart.size() + static_cast<Eigen::Index>(6 * bodyPart.size()));
    out.head(rodPart.size()) = rodPart;
    for (size_t s = 0; s < bodyPart.size(); ++s)
        out.segment<6>(rodPart.size() + static_cast<Eigen::Index>(6 * s)) = bodyPart[s];
    return out;
}

// The pair of the iteration that moved the iterate from z0 (residual g0) to the present one,
// kept where it has positive curvature (a contact's kink can leave s^T y <= 0).
void Rod::NewtonStep::rememberPair(const Eigen::VectorXd& z0, const Eigen::VectorXd& g0) {
    Eigen::VectorXd s = pack(v, V) - z0, y = pack(r, rb) - g0;
    if (!(s.dot(y) > 1e-12 * s.norm() * y.norm())) return;
    if (pairS.size() == kPairs) {
        pairS.erase(pairS.begin());
        pairY.erase(pairY.begin());
    }
    pairS.push_back(std::move(s));
    pairY.push_back(std::move(y));
}

// The quasi-Newton step with the held matrix, -H g (L-BFGS's two loops, H's initial inverse the
// held A^-1). False when there is no held matrix for this step (none yet, or made for another
// step length, other bodies or another contact state).
bool Rod::NewtonStep::solveReused() {
    const LinearSystem::HeldMatrix& H = S.held;
    if (!H.valid || H.dt != dt || H.bodies != bodies) return false;
    touchState(touch);
    if (touch != H.touch) return false;
    if (!bodiesHeld) {
        assembleBodies();
        holdBodies();
    }
    Eigen::VectorXd q = pack(r, rb);
    const size_t m = pairS.size();
    std::vector<double> a(m), rho(m);
    for (size_t i = m; i-- > 0;) {
        rho[i] = 1.0 / pairY[i].dot(pairS[i]);
        a[i] = rho[i] * pairS[i].dot(q);
        q -= a[i] * pairY[i];
    }
    const Eigen::Index nr = r.size();
    std::vector<Vec6> qb(bodies.size());
    for (size_t s = 0; s < bodies.size(); ++s) qb[s] = q.segment<6>(nr + static_cast<Eigen::Index>(6 * s));
    solveWithFactors(q.head(nr), qb);
    Eigen::VectorXd u = -pack(dv, dV);  // A^-1 q
    for (size_t i = 0; i < m; ++i) u += pairS[i] * (a[i] - rho[i] * pairY[i].dot(u));
    dv = -u.head(nr);
    for (size_t s = 0; s < bodies.size(); ++s) dV[s] = -u.segment<6>(nr + static_cast<Eigen::Index>(6 * s));
    return true;
}

}  // namespace cgarods
