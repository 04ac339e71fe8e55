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
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <cstdio>
#include <cstdlib>

#include "elastic_model.h"
#include "implicit_system.h"
#include "rod_internal.h"

namespace cgarods {

using detail::inverse;
using detail::turn;

namespace {

using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

Eigen::Vector3d toEigen(const cga::Vec3& v) { return {v.x, v.y, v.z}; }

Mat3 crossMatrix(const cga::Vec3& v) {
    Mat3 m;
    m << 0, -v.z, v.y, v.z, 0, -v.x, -v.y, v.x, 0;
    return m;
}

// A contact's spring and damper in A, (dt^2 k) P_k + (dt c) P_c: along the normal, and in the
// tangent plane where friction acts as they do. Sticking to its anchor, friction is a spring and
// a damper; not yet anchored (touching first in this step) a damper only; sliding, the Coulomb
// limit, which does not grow with the motion.
Mat3 contactBlock(const cga::Vec3& n, double k, double c, double dt, bool anchored, bool sliding, bool friction) {
    const Eigen::Vector3d e = toEigen(n);
    const Mat3 normal = e * e.transpose();
    const bool spring = friction && anchored && !sliding, damper = friction && !sliding;
    return dt * dt * k * (spring ? Mat3::Identity() : normal) + dt * c * (damper ? Mat3::Identity() : normal);
}

}  // namespace

// The step's iterate and everything the solve keeps between its iterations.
struct Rod::NewtonStep {
    Rod& rod;
    double dt;
    LinearSystem& S;
    std::vector<cga::Vec3> xs, vs, fs;  // the iterate's nodes (fixed ones at t + dt) and forces
    Eigen::VectorXd v, r, dv;           // free DOFs: velocities, residual, Newton's step
    // Coupled bodies that move (inverse mass > 0): batch index, mass, velocities at the step's
    // start and of the iterate, residual and step (6 each: linear, angular).
    std::vector<int> bodies, slotOf;
    std::vector<Mat6> bodyMass;
    std::vector<Vec6> V0, V, rb, dV;
    Eigen::MatrixXd Arb, Abb;  // A's rod-body and body-body blocks
    double scale = 0;          // the momentum scale of the tolerance
    // Contacts apart at the iterate that A holds all the same, because the last Newton step
    // would have driven them in (addPenetrating): per plane and node, and per coupling.
    std::vector<std::vector<char>> planeForced;
    std::vector<char> couplingForced;
    std::vector<double> frictionNormals;  // per coupling: the last accepted iterate's normal force

    // Friction's Coulomb limit from the last accepted iterate's normal force, so that within an
    // iteration it does not change with the normal motion (its derivative mu k t n^T would be an
    // unsymmetric term of A); it converges with the iterates.
    // Returns whether any contact slides (its limit then matters).
    bool lagFriction() {
        if (!rod.m_couplings) return false;
        frictionNormals.resize(rod.m_couplings->size());
        bool sliding = false;
        for (size_t j = 0; j < rod.m_couplings->size(); ++j) {
            const NodeCoupling& c = (*rod.m_couplings)[j];
            const bool contact = c.kind == NodeCoupling::Kind::Contact;
            frictionNormals[j] = contact ? std::max(0.0, cga::dot(c.force, c.normal)) : 0.0;
            sliding = sliding || (contact && c.sliding && c.depth + c.pressure / c.hardness > 0);
        }
        rod.m_frictionNormals = &frictionNormals;
        return sliding;
    }

    NewtonStep(Rod& r, double step) : rod(r), dt(step), S(*r.m_system) {}

    CouplingBody& body(size_t slot) { return (*rod.m_couplingBodies)[static_cast<size_t>(bodies[slot])]; }

    // The moving bodies of the batch that this rod's couplings touch, and their masses (an
    // inertia with a zero inverse in some direction, a locked axis, stays locked: a huge one).
    void findBodies() {
        if (!rod.m_couplings) return;
        slotOf.assign(rod.m_couplingBodies->size(), -1);
        for (const NodeCoupling& c : *rod.m_couplings) {
            if (c.body < 0 || slotOf[static_cast<size_t>(c.body)] >= 0) continue;
            const CouplingBody& b = (*rod.m_couplingBodies)[static_cast<size_t>(c.body)];
            if (!(b.inverseMass > 0)) continue;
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
        V = V0;
        rb.assign(bodies.size(), Vec6::Zero());
        dV = rb;
    }

    // The bodies leave the step with the velocities the solve gave them, and the impulse that
    // makes them: kickCouplings gave them dt f_c of the new state, which a Newton iteration
    // stopped short of its tolerance leaves unequal to it (by far, for a stiff contact: a rate
    // k dt^2 / m_b of the residual depth).
    void takeSolvedBodyVelocities() {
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

    void setBodyVelocities(const std::vector<Vec6>& W) {
        for (size_t s = 0; s < bodies.size(); ++s) {
            body(s).linearVelocity = {W[s][0], W[s][1], W[s][2]};
            body(s).angularVelocity = {W[s][3], W[s][4], W[s][5]};
        }
    }

    // Forces and residual at free velocities w and body velocities W; returns the squared
    // residual norm (the line search's merit).
    double evaluate(const Eigen::VectorXd& w, const std::vector<Vec6>& W) {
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
        for (int i : rod.m_freeNodes) {
            const size_t k = static_cast<size_t>(i);
            const cga::Vec3 ri = masses[k] * (vs[k] - S.v0[k]) - dt * fs[k];
            r.segment<3>(rod.m_freeDof[k]) << ri.x, ri.y, ri.z;
        }
        merit += r.squaredNorm();
        for (size_t s = 0; s < bodies.size(); ++s) rb[s] = bodyMass[s] * (W[s] - V0[s]);
        if (!bodies.empty())
            for (const NodeCoupling& c : *rod.m_couplings) {
                if (c.body < 0 || slotOf[static_cast<size_t>(c.body)] < 0) continue;
                const size_t s = static_cast<size_t>(slotOf[static_cast<size_t>(c.body)]);
                // About the body's point of the contact, as J_b has it (the node's own point
                // would add -[f]x dt J_r, an unsymmetric term that a deep first iterate's force
                // makes large on a light body: a 0.1 kg box was spun at 48 rad/s).
                const cga::Vec3 arm = c.point - body(s).centre;
                rb[s].head<3>() += dt * toEigen(c.force);
                rb[s].tail<3>() += dt * toEigen(cga::cross(arm, c.force));
            }
        for (const Vec6& b : rb) merit += b.squaredNorm();
        return std::isfinite(merit) ? merit : INFINITY;
    }

    // The coupling's point on the rod at the iterate.
    cga::Vec3 pointOf(const NodeCoupling& c) const {
        if (!c.onTriangle()) return xs[static_cast<size_t>(c.node)];
        cga::Vec3 p{0, 0, 0};
        for (size_t k = 0; k < 3; ++k) p = p + c.weights[k] * xs[static_cast<size_t>(c.nodes[k])];
        return p;
    }

    bool converged() const {
        double worst = r.size() ? r.lpNorm<Eigen::Infinity>() : 0.0;
        for (const Vec6& b : rb) worst = std::max(worst, b.lpNorm<Eigen::Infinity>());
        return worst <= rod.m_implicit.tolerance * scale;
    }

    // The tolerance's momentum scale: the largest m |v| of a free node or a coupled body at the
    // step's start and the largest dt |m g + f_ext| on a node: what the step moves, not the
    // forces of its first iterate (a deep one's contact forces made a 1e-6 tolerance pass a
    // residual of 1 N s on a 0.1 kg box). No lower than the residual's round-off: dt times 1e-14
    // of the stiffest spring (K's entries, the contact hardness) times the rod's size.
    void momentumScale() {
        const auto& masses = rod.m_settings->masses();
        scale = 1e-300;
        for (int i : rod.m_freeNodes) {
            const size_t k = static_cast<size_t>(i);
            scale = std::max({scale, masses[k] * cga::norm(S.v0[k]),
                              dt * cga::norm(masses[k] * rod.m_gravity + rod.m_externalForces[k])});
        }
        for (size_t s = 0; s < bodies.size(); ++s) scale = std::max(scale, (bodyMass[s] * V0[s]).norm());
        double stiffest = rod.m_contact.hardness, size = 0;
        for (double k : rod.m_elasticModel->pattern().values()) stiffest = std::max(stiffest, std::abs(k));
        if (rod.m_couplings)
            for (const NodeCoupling& c : *rod.m_couplings) stiffest = std::max(stiffest, c.hardness);
        for (const cga::Vec3& x : rod.m_restPositions) size = std::max(size, cga::norm(x - rod.m_restPositions[0]));
        scale = std::max(scale, dt * 1e-14 * stiffest * size / rod.m_implicit.tolerance);
    }

    // Adds the spring-damper block h P between two weighted point sets of the rod (node lists
    // with weights) into A.
    void addRodBlock(const int* nodesA, const double* wA, int nA, const int* nodesB, const double* wB, int nB,
                     const Mat3& hP) {
        for (int a = 0; a < nA; ++a) {
            const int ra = rod.m_freeDof[static_cast<size_t>(nodesA[a])];
            if (ra < 0) continue;
            for (int b = 0; b < nB; ++b) {
                const int cb = rod.m_freeDof[static_cast<size_t>(nodesB[b])];
                if (cb < 0) continue;
                const double w = wA[a] * wB[b];
                for (int p = 0; p < 3; ++p)
                    for (int q = 0; q < 3; ++q)
                        if (double* e = S.entry(ra + p, cb + q)) *e += w * hP(p, q);
            }
        }
    }

    // A at the present iterate (the last evaluation's state).
    void assemble() {
        const Material& mat = rod.m_settings->material();
        const double alpha = mat.rayleighAlpha(), beta = mat.rayleighBeta();
        const BlockMatrix3& K = rod.m_elasticModel->pattern();
        const double* values = rod.m_elasticModel->tangent({rod.m_screws, xs, vs}, rod.m_implicit.exactTangent);
        if (!values) values = worldStiffness();
        S.fill(rod, K, values, 1.0 + dt * alpha, dt * dt + dt * beta);
        const Eigen::Index nb = static_cast<Eigen::Index>(6 * bodies.size());
        Arb.setZero(S.matrix.rows(), nb);
        Abb.setZero(nb, nb);
        for (size_t s = 0; s < bodies.size(); ++s) Abb.block<6, 6>(6 * s, 6 * s) = bodyMass[s];
        // Plane contacts: a node alone; a contact where it touches at the iterate, or where
        // addPenetrating put it.
        for (size_t p = 0; p < rod.m_planes.size(); ++p) {
            const cga::Vec3 n{rod.m_planes[p].e1, rod.m_planes[p].e2, rod.m_planes[p].e3};
            const ContactSettings& cs = rod.m_contact;
            for (int i : rod.m_freeNodes) {
                const size_t k = static_cast<size_t>(i);
                const char touch = rod.m_planeTouch[p][k];
                if (!touch && !planeForced[p][k]) continue;
                const double one = 1.0;
                addRodBlock(&i, &one, 1, &i, &one, 1,
                            contactBlock(n, cs.hardness, cs.damping, dt, rod.m_anchored[p][k] != 0, touch == 2, cs.friction > 0));
            }
        }
        if (rod.m_couplings)
            for (size_t j = 0; j < rod.m_couplings->size(); ++j) addCoupling((*rod.m_couplings)[j], couplingForced[j] != 0);
    }

    // A contact's depth eps at the iterate (> 0: touching) and as Newton's step (dv, dV) would
    // change it, linearised.
    double depthAfterStep(const NodeCoupling& c, double& now) const {
        now = c.depth + c.pressure / c.hardness;
        cga::Vec3 move{0, 0, 0};
        const int count = c.onTriangle() ? 3 : 1;
        for (int a = 0; a < count; ++a) {
            const size_t node = static_cast<size_t>(c.onTriangle() ? c.nodes[static_cast<size_t>(a)] : c.node);
            const int d = rod.m_freeDof[node];
            if (d >= 0) move = move + (c.onTriangle() ? c.weights[static_cast<size_t>(a)] : 1.0) * cga::Vec3{dv[d], dv[d + 1], dv[d + 2]};
        }
        if (c.body >= 0 && slotOf[static_cast<size_t>(c.body)] >= 0) {
            const Vec6& d = dV[static_cast<size_t>(slotOf[static_cast<size_t>(c.body)])];
            const cga::Vec3 arm = c.point - (*rod.m_couplingBodies)[static_cast<size_t>(c.body)].centre;
            move = move - (cga::Vec3{d[0], d[1], d[2]} + cga::cross({d[3], d[4], d[5]}, arm));
        }
        return now - dt * cga::dot(c.normal, move);
    }

    // Primal active set: a contact apart at the iterate that Newton's step would drive into its
    // surface joins A, and the step is solved again. Without it the step ignores the contact and
    // the next iterate lies deep inside (semismooth Newton cycling between active sets: seen as
    // residuals 1e11 times the last on a steel rod); holding every contact that ever touched
    // instead stalls a light body that has come free (its spring in A, no force in r). Returns
    // whether any joined.
    bool addPenetrating() {
        bool added = false;
        for (size_t p = 0; p < rod.m_planes.size(); ++p) {
            const cga::Plane& pl = rod.m_planes[p];
            const cga::Vec3 n{pl.e1, pl.e2, pl.e3};
            for (int i : rod.m_freeNodes) {
                const size_t k = static_cast<size_t>(i);
                if (rod.m_planeTouch[p][k] || planeForced[p][k]) continue;
                const int d = rod.m_freeDof[k];
                const double after = rod.m_contact.threshold - (cga::dot(n, xs[k]) - pl.einf) -
                                     dt * cga::dot(n, cga::Vec3{dv[d], dv[d + 1], dv[d + 2]});
                if (after > 0) planeForced[p][k] = 1, added = true;
            }
        }
        if (rod.m_couplings)
            for (size_t j = 0; j < rod.m_couplings->size(); ++j) {
                const NodeCoupling& c = (*rod.m_couplings)[j];
                if (c.kind != NodeCoupling::Kind::Contact || couplingForced[j]) continue;
                double now = 0;
                const double after = depthAfterStep(c, now);
                if (now <= 0 && after > 0) couplingForced[j] = 1, added = true;
            }
        return added;
    }

    // A new Newton iteration starts from the contacts that touch at its iterate.
    void clearForced() {
        planeForced.assign(rod.m_planes.size(), std::vector<char>(rod.m_screws.size(), 0));
        couplingForced.assign(rod.m_couplings ? rod.m_couplings->size() : 0, 0);
    }

    void addCoupling(const NodeCoupling& c, bool forced) {
        const bool attachment = c.kind == NodeCoupling::Kind::Attachment;
        // Apart at the iterate, or pulling free faster than its spring pushes (the normal force
        // clamped at zero: no spring, no damper acts).
        const bool pushing = c.depth + c.pressure / c.hardness > 0 && cga::dot(c.force, c.normal) > 0;
        if (!attachment && !forced && !pushing) return;
        const Mat3 hP = attachment ? Mat3((dt * dt * c.hardness + dt * c.damping) * Mat3::Identity())
                                   : contactBlock(c.normal, c.hardness, c.damping, dt, c.anchored, c.sliding, c.friction > 0);
        const int single[1] = {c.node};
        const double one[1] = {1.0};
        const int* nodes = c.onTriangle() ? c.nodes.data() : single;
        const double* weights = c.onTriangle() ? c.weights.data() : one;
        const int count = c.onTriangle() ? 3 : 1;
        addRodBlock(nodes, weights, count, nodes, weights, count, hP);
        if (c.body < 0 || slotOf[static_cast<size_t>(c.body)] < 0) return;
        // The body's point moves by J_b V = v + w x arm: J_b = [I, -[arm]x].
        const size_t s = static_cast<size_t>(slotOf[static_cast<size_t>(c.body)]);
        Eigen::Matrix<double, 3, 6> Jb;
        Jb << Mat3::Identity(), -crossMatrix(c.point - body(s).centre);
        const Eigen::Matrix<double, 3, 6> hPJ = hP * Jb;
        for (int a = 0; a < count; ++a) {
            const int row = rod.m_freeDof[static_cast<size_t>(nodes[a])];
            if (row >= 0) Arb.block<3, 6>(row, static_cast<Eigen::Index>(6 * s)) -= weights[a] * hPJ;
        }
        Abb.block<6, 6>(6 * s, 6 * s) += Jb.transpose() * hPJ;
    }

    // The linear model's constant K turned into the world by the placement (once), or K's own.
    const double* worldStiffness() {
        const BlockMatrix3& K = rod.m_elasticModel->pattern();
        if (!rod.m_placementTurns) return K.values().data();
        if (S.worldK.empty()) {
            const std::array<double, 9> R = cga::toMatrix(rod.m_placementRotor);
            S.worldK.assign(K.values().size(), 0.0);
            for (size_t b = 0; b < K.values().size() / 9; ++b)
                detail::addTurnedBlock(S.worldK.data() + 9 * b, R, K.values().data() + 9 * b, R);
        }
        return S.worldK.data();
    }

    // Backtracking on the squared residual (Armijo), from the full step; `merit` becomes the
    // accepted iterate's. A step that no halving makes better leaves the iterate where it was
    // (false): the iteration ends at the best iterate so far.
    bool lineSearch(double& merit) {
        double step = 1.0;
        const Eigen::VectorXd v0 = v;
        const std::vector<Vec6> W0 = V;
        for (int halving = 0; halving <= 12; ++halving, step *= 0.5) {
            v = v0 + step * dv;
            for (size_t s = 0; s < bodies.size(); ++s) V[s] = W0[s] + step * dV[s];
            const double trial = evaluate(v, V);
            if (trial <= (1.0 - 1e-4 * step) * merit) {
                merit = trial;
                return true;
            }
        }
        v = v0;
        V = W0;
        return false;
    }

    // eq. (11) with T(t + dt): the free nodes move with their new twists.
    void moveNodes() {
        for (int i : rod.m_freeNodes) {
            const size_t k = static_cast<size_t>(i);
            const Eigen::Index d = rod.m_freeDof[k];
            const cga::Vec3 w{v[d], v[d + 1], v[d + 2]};
            const cga::Rotor Rinv = inverse(cga::rotorPart(rod.m_screws[k]));
            cga::Vec3 omega = cga::angular(rod.m_twists[k]);
            if (rod.m_hasExternalWrenches) omega = omega + dt * turn(Rinv, rod.m_externalTorques[k]);
            rod.m_twists[k] = cga::twist(omega, turn(Rinv, w));
            rod.m_screws[k] = rod.m_screws[k] * cga::exp(0.5 * dt * rod.m_twists[k]);
        }
    }

    // Newton's step: A [dv; dV] = -[r; r_b], the bodies through their Schur complement.
    void solve() {
        // A rod on its own may solve by CG (rod.h, WarpedSolver), from a zero step; a CG that
        // falls short, as a step long against the rod's fastest modes makes it, is factorised.
        const WarpedSolver solver = rod.m_warpedSolver;
        const bool cg = solver == WarpedSolver::ConjugateGradient || (solver == WarpedSolver::Automatic && r.size() > 3000);
        if (bodies.empty() && cg) {
            S.cg.setTolerance(1e-10);
            S.cg.setMaxIterations(std::max<Eigen::Index>(100, S.matrix.rows()));
            S.cg.compute(S.matrix);
            dv = S.cg.solve(-r);
            if (S.cg.info() == Eigen::Success) return;
        }
        if (!S.factoriseNewton()) throw std::domain_error("the implicit system could not be factorised");
        dv = S.newtonLdlt.solve(-r);
        if (bodies.empty()) return;
        const Eigen::MatrixXd X = S.newtonLdlt.solve(Arb);
        const Eigen::MatrixXd Sb = Abb - Arb.transpose() * X;
        Eigen::VectorXd rhs(Abb.rows());
        for (size_t s = 0; s < bodies.size(); ++s) rhs.segment<6>(static_cast<Eigen::Index>(6 * s)) = -rb[s];
        rhs -= Arb.transpose() * dv;
        const Eigen::VectorXd y = Sb.ldlt().solve(rhs);
        dv -= X * y;
        for (size_t s = 0; s < bodies.size(); ++s) dV[s] = y.segment<6>(static_cast<Eigen::Index>(6 * s));
    }
};

bool Rod::needsNewton() const {
    return m_settings->warping() != Warping::None || !m_planes.empty() || (m_couplings && !m_couplings->empty());
}

void Rod::setImplicitSettings(const ImplicitSettings& s) {
    if (s.maxIterations < 1)
        throw std::invalid_argument("ImplicitSettings.maxIterations must be >= 1, got " + std::to_string(s.maxIterations));
    if (!std::isfinite(s.tolerance) || !(s.tolerance > 0)) {
        std::ostringstream msg;
        msg << "ImplicitSettings.tolerance must be finite and > 0, got " << s.tolerance;
        throw std::invalid_argument(msg.str());
    }
    m_implicit = s;
}

void Rod::stepNewton(double dt) {
    LinearSystem& S = *m_system;
    if (!S.patternValid) S.buildPattern(*this, m_elasticModel->pattern());
    S.x0 = m_positions;
    S.v0 = m_velocities;
    advanceDrives(m_time + dt, dt);
    refreshPositions();  // the fixed nodes at t + dt
    NewtonStep N(*this, dt);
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
    m_newtonConverged = N.converged();
    while (!m_newtonConverged && m_newtonIterations < m_implicit.maxIterations) {
        N.clearForced();
        // With the limit of this iterate's normal forces: the residual changes only where
        // friction slides (the first iterate's evaluation had its own normal forces already).
        if (N.lagFriction() && m_newtonIterations > 0) merit = N.evaluate(N.v, N.V);
        for (int round = 0;; ++round) {
            N.assemble();
            N.solve();
            if (round == 3 || !N.addPenetrating()) break;
        }
        ++m_newtonIterations;
        if (!N.lineSearch(merit)) break;
        m_newtonConverged = N.converged();
    }

    N.moveNodes();
    m_newtonIterating = false;
    m_frictionNormals = nullptr;
    refreshPositions();
    N.setBodyVelocities(N.V);
    // The forces of the new state, friction anchors moved on, the couplings' impulses from them,
    // and the bodies' velocities from the solve (equal to those impulses' once converged).
    computeForces(m_positions, m_velocities, m_forces, true);
    N.setBodyVelocities(N.V0);
    kickCouplings(dt);
    N.takeSolvedBodyVelocities();
    reset.done = true;
}

}  // namespace cgarods
