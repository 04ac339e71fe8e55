// The Newton implicit step's matrix and its contact active set (implicit_newton.cpp has the
// iteration): A at the iterate, with the contacts that touch and those the step would drive in
// (a primal active set, with the forces those hold in the linear model, and the dual half that
// lets them go again), and where along Newton's step the first contact apart would touch.
#include <algorithm>
#include <array>
#include <cmath>

#include "elastic_model.h"
#include "implicit_newton_step.h"

namespace cgarods {

// A contact's spring and damper in A, (dt^2 k) P_k + (dt c) P_c: along the normal (with the normal
// damper as it has grown since first touch, and the spring its growth adds: `nd`,
// detail::normalDamper), and in the tangent plane where friction acts as they do (the full c there:
// friction's cap, not the growth, keeps it continuous). Sticking to its anchor, friction is a
// spring and a damper; not yet anchored (touching first in this step) a damper only; sliding, the
// Coulomb limit, which does not grow with the motion but turns with it: the cap's derivative scale
// (P_t - d d^T) (P_t the tangent plane, d the force's direction; FrictionSlide) times the spring
// and damper it caps. Without that term a sliding contact's Newton iterations converge linearly (a
// box set on a steel bar: 12 iterations, unconverged, against 4). `normalPart` false: friction's
// part only (a contact whose normal force is clamped: clampedFriction).
Rod::NewtonStep::Mat3 Rod::NewtonStep::contactBlock(const cga::Vec3& n, double k, double c, const detail::NormalDamper& nd,
                                                    double dt, bool anchored, const FrictionSlide& state, bool sliding,
                                                    bool friction, bool normalPart) {
    const Eigen::Vector3d e = toEigen(n);
    const Mat3 normal = e * e.transpose(), tangent = Mat3::Identity() - normal;
    const bool spring = friction && anchored && !sliding, damper = friction && !sliding;
    const double kt = state.share * k, ct = state.share * c;  // friction's (penaltyForce)
    Mat3 A = Mat3::Zero();
    if (normalPart) A += (dt * dt * (k + nd.stiffening) + dt * nd.damping) * normal;
    if (spring) A += dt * dt * kt * tangent;
    if (damper) A += dt * ct * tangent;
    if (friction && sliding && state.scale > 0) {
        const Eigen::Vector3d d = toEigen(state.direction);
        const double trial = dt * ct + (anchored ? dt * dt * kt : 0.0);
        A += state.scale * trial * (Mat3::Identity() - normal - d * d.transpose());
    }
    return A;
}

// A at the present iterate (the last evaluation's state).
void Rod::NewtonStep::assemble(bool sameIterate) {
    const Material& mat = rod.m_settings->material();
    const double alpha = mat.rayleighAlpha(), beta = mat.rayleighBeta();
    const BlockMatrix3& K = rod.m_elasticModel->pattern();
    if (!sameIterate || !tangentValues) {
        tangentValues = rod.m_elasticModel->tangent({rod.m_screws, xs, vs}, rod.m_implicit.exactTangent);
        if (!tangentValues) tangentValues = worldStiffness();
    }
    S.fill(rod, K, tangentValues, 1.0 + dt * alpha, dt * dt + dt * beta);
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
            const double eps = cs.threshold - (cga::dot(n, xs[k]) - rod.m_planes[p].einf);  // at the iterate
            const detail::NormalDamper nd = detail::normalDamper(cs.damping, eps, cga::dot(n, vs[k]), rod.contactDampingDepth());
            addRodBlock(&i, &one, 1, &i, &one, 1,
                        contactBlock(n, cs.hardness, cs.damping, nd, dt, rod.m_anchored[p][k] != 0, rod.m_planeSlide[p][k],
                                     touch == 2, cs.friction > 0));
        }
    }
    if (rod.m_couplings)
        for (size_t j = 0; j < rod.m_couplings->size(); ++j) addCoupling((*rod.m_couplings)[j], couplingForced[j] != 0);
    assembleBodies();
}

// A's rod-body and body-body blocks (Arb, Abb) at the iterate: the bodies' masses and their
// couplings' springs and dampers through J_b.
void Rod::NewtonStep::assembleBodies() {
    const Eigen::Index nb = static_cast<Eigen::Index>(6 * bodies.size());
    Arb.setZero(S.matrix.rows(), nb);
    Abb.setZero(nb, nb);
    for (size_t s = 0; s < bodies.size(); ++s) Abb.block<6, 6>(6 * s, 6 * s) = bodyMass[s];
    addSupportBlocks();
    if (rod.m_couplings && !bodies.empty())
        for (size_t j = 0; j < rod.m_couplings->size(); ++j) addCouplingBody((*rod.m_couplings)[j], couplingForced[j] != 0);
}

// A contact's depth eps at the iterate (> 0: touching) and as Newton's step (dv, dV) would
// change it, linearised.
double Rod::NewtonStep::depthAfterStep(const NodeCoupling& c, double& now) const {
    now = c.depth + c.pressure / c.hardness;
    cga::Vec3 move{0, 0, 0};
    const int count = c.onTriangle() ? 3 : 1;
    for (int a = 0; a < count; ++a) {
        const size_t node = static_cast<size_t>(c.onTriangle() ? c.nodes[static_cast<size_t>(a)] : c.node);
        const int d = rod.m_freeDof[node];
        if (d >= 0) move = move + (c.onTriangle() ? c.weights[static_cast<size_t>(a)] : 1.0) * cga::Vec3{dv[d], dv[d + 1], dv[d + 2]};
    }
    if (const int s = slot(c); s >= 0) move = move - onBody(c, s, dV[static_cast<size_t>(s)]);
    return now - dt * cga::dot(c.normal, move);
}

// A plane contact's depth at the iterate (node k, plane p; > 0: touching) and after Newton's
// step, linearised.
double Rod::NewtonStep::planeDepthAfterStep(size_t p, size_t k, double& now) const {
    const cga::Plane& pl = rod.m_planes[p];
    const cga::Vec3 n{pl.e1, pl.e2, pl.e3};
    const int d = rod.m_freeDof[k];
    now = rod.m_contact.threshold - (cga::dot(n, xs[k]) - pl.einf);
    return now - dt * cga::dot(n, cga::Vec3{dv[d], dv[d + 1], dv[d + 2]});
}

// How far apart a contact may be and still be forced: its sphere and what the step's start
// velocities close in the step. A linearised step that turns a body far (an ill-conditioned
// first solve) predicts contacts far away (a box's edge 9 cm off, whose plane is no surface
// there), which forced would pull it there.
double Rod::NewtonStep::reach(const NodeCoupling& c) const {
    const int s = slot(c);
    const cga::Vec3 vp = s >= 0 ? onBody(c, s, V0[static_cast<size_t>(s)]) : c.velocity;
    return c.radius + dt * std::abs(cga::dot(c.normal, onRod(c, S.v0) - vp));
}

// Primal active set: a contact apart at the iterate that Newton's step would drive into its
// surface joins A, and the step is solved again. Without it the step ignores the contact and
// the next iterate lies deep inside (semismooth Newton cycling between active sets: seen as
// residuals 1e11 times the last on a steel rod); holding every contact that ever touched
// instead stalls a light body that has come free (its spring in A, no force in r). Returns
// whether any joined.
bool Rod::NewtonStep::addPenetrating() {
    bool added = false;
    eachPlaneNode([&](size_t p, size_t k, const cga::Vec3& n) {
        if (rod.m_planeTouch[p][k] || planeForced[p][k]) return;
        double now = 0;
        const double after = planeDepthAfterStep(p, k, now);
        const double reach = rod.m_contact.threshold + dt * std::abs(cga::dot(n, S.v0[k]));
        if (after > 0 && now > -reach) planeForced[p][k] = 1, added = true;
    });
    if (rod.m_couplings)
        for (size_t j = 0; j < rod.m_couplings->size(); ++j) {
            const NodeCoupling& c = (*rod.m_couplings)[j];
            if (c.kind != NodeCoupling::Kind::Contact || couplingForced[j]) continue;
            double now = 0;
            const double after = depthAfterStep(c, now);
            if (now <= 0 && after > 0 && now > -reach(c)) couplingForced[j] = 1, added = true;
        }
    return added;
}

// The forced contacts' spring and damper as A holds them, f = ((k + s) eps - c' v_n) n at the
// iterate (c' and s the grown damper and its spring: detail::normalDamper), added to the residual
// that Newton's step solves (not to the merit): the step is then that of the linear model with
// these contacts held, which lands on their surfaces. Without it A resists the motion towards a
// surface that r does not know of: a box that had come free of a steel bar crept back to it at
// 1/1.6 a Newton iteration (22 forced contacts, 12 iterations unconverged).
bool Rod::NewtonStep::addForcedForces(Eigen::VectorXd& rr, std::vector<Vec6>& rrb) {
    bool any = false;
    const auto addAt = [&](const int* nodes, const double* weights, int count, const cga::Vec3& f) {
        for (int a = 0; a < count; ++a) {
            const int d = rod.m_freeDof[static_cast<size_t>(nodes[a])];
            if (d >= 0) rr.segment<3>(d) -= dt * weights[a] * toEigen(f);
        }
    };
    const double one[1] = {1.0};
    eachPlaneNode([&](size_t p, size_t k, const cga::Vec3& n) {
        if (!planeForced[p][k]) return;
        any = true;
        double eps = 0;
        planeDepthAfterStep(p, k, eps);
        const int node = static_cast<int>(k);
        const double vn = cga::dot(n, vs[k]);
        const detail::NormalDamper nd = detail::normalDamper(rod.m_contact.damping, eps, vn, rod.contactDampingDepth());
        addAt(&node, one, 1, ((rod.m_contact.hardness + nd.stiffening) * eps - nd.damping * vn) * n);
    });
    if (!rod.m_couplings) return any;
    const double since = rod.m_time + rod.m_evalAhead - rod.m_couplingStart;
    for (size_t j = 0; j < rod.m_couplings->size(); ++j) {
        const NodeCoupling& c = (*rod.m_couplings)[j];
        if (!couplingForced[j]) continue;
        any = true;
        cga::Vec3 p, vp;
        rod.couplingTarget(c, since, p, vp);
        if (c.offset > 0 && c.offset - c.recoverySpeed * since > 0) vp = vp + c.recoverySpeed * c.normal;
        const double eps = c.depth + c.pressure / c.hardness, vn = cga::dot(c.normal, onRod(c, vs) - vp);
        const detail::NormalDamper nd = detail::normalDamper(c.damping, eps, vn, rod.contactDampingDepth(c));
        const cga::Vec3 f = ((c.hardness + nd.stiffening) * eps - nd.damping * vn) * c.normal;
        const int single[1] = {c.node};
        addAt(c.onTriangle() ? c.nodes.data() : single, c.onTriangle() ? c.weights.data() : one, c.onTriangle() ? 3 : 1, f);
        if (const int s = slot(c); s >= 0) addBodyShare(c, s, f, rrb[static_cast<size_t>(s)]);
    }
    return any;
}

// The dual half of the active set: a forced contact that the step held leaves again where
// the step ends apart from its surface (its force would pull): a contact forced in by a step
// that ignored the others (a box's far corner, as the box turns in the first solve) would
// otherwise hold the body to a surface it does not reach. Returns whether any left.
bool Rod::NewtonStep::dropPulling() {
    bool dropped = false;
    eachPlaneNode([&](size_t p, size_t k, const cga::Vec3&) {
        double now = 0;
        if (planeForced[p][k] && planeDepthAfterStep(p, k, now) <= 0) planeForced[p][k] = 0, dropped = true;
    });
    if (rod.m_couplings)
        for (size_t j = 0; j < rod.m_couplings->size(); ++j) {
            if (!couplingForced[j]) continue;
            double now = 0;
            if (depthAfterStep((*rod.m_couplings)[j], now) <= 0) couplingForced[j] = 0, dropped = true;
        }
    return dropped;
}

// A new Newton iteration starts from the contacts that touch at its iterate.
void Rod::NewtonStep::clearForced() {
    planeForced.assign(rod.m_planes.size(), std::vector<char>(rod.m_screws.size(), 0));
    couplingForced.assign(rod.m_couplings ? rod.m_couplings->size() : 0, 0);
}

// A coupling's spring and damper hP (3 x 3) as A holds it; false where A holds none (a contact
// that neither pushes nor is forced, and has no friction acting while its normal force is
// clamped).
bool Rod::NewtonStep::couplingBlock(const NodeCoupling& c, bool forced, Mat3& hP) const {
    const bool attachment = c.kind == NodeCoupling::Kind::Attachment;
    const bool clamped = !attachment && !forced && !pushing(c);
    if (clamped && !clampedFriction(c)) return false;
    if (attachment) {
        hP = (dt * dt * c.hardness + dt * c.damping) * Mat3::Identity();
        return true;
    }
    // At the last evaluation's depth and normal speed (couplingForces keeps both).
    const detail::NormalDamper nd =
        detail::normalDamper(c.damping, c.depth + c.pressure / c.hardness, c.normalSpeed, rod.contactDampingDepth(c));
    hP = contactBlock(c.normal, c.hardness, c.damping, nd, dt, c.anchored, c.slide, c.sliding, c.friction > 0, !clamped);
    return true;
}

// Whether a touching contact whose normal force is clamped at zero (pushing() false) still has
// friction: its Coulomb limit is the lagged normal force's (lagFriction), not its own zero, so
// its friction spring (sticking) or capped force (sliding) acts on, and A holds that part
// without the normal one. Without it A had none of such a contact's friction (up to 200 N on
// the float build's steel bar under a box, whose iterations then stalled).
bool Rod::NewtonStep::clampedFriction(const NodeCoupling& c) const {
    if (!(c.friction > 0) || !(c.depth + c.pressure / c.hardness > 0) || !rod.m_frictionNormals) return false;
    const size_t j = static_cast<size_t>(&c - rod.m_couplings->data());
    return (*rod.m_frictionNormals)[j] > 0;
}

// The coupling's rod-side nodes: its triangle's, by weight, or its node.
int Rod::NewtonStep::couplingNodes(const NodeCoupling& c, const int*& nodes, const double*& weights) {
    static const double one[1] = {1.0};
    nodes = c.onTriangle() ? c.nodes.data() : &c.node;
    weights = c.onTriangle() ? c.weights.data() : one;
    return c.onTriangle() ? 3 : 1;
}

void Rod::NewtonStep::addCoupling(const NodeCoupling& c, bool forced) {
    Mat3 hP;
    if (!couplingBlock(c, forced, hP)) return;
    const int* nodes = nullptr;
    const double* weights = nullptr;
    const int count = couplingNodes(c, nodes, weights);
    addRodBlock(nodes, weights, count, nodes, weights, count, hP);
}

void Rod::NewtonStep::addCouplingBody(const NodeCoupling& c, bool forced) {
    Mat3 hP;
    if (slot(c) < 0 || !couplingBlock(c, forced, hP)) return;
    const int* nodes = nullptr;
    const double* weights = nullptr;
    const int count = couplingNodes(c, nodes, weights);
    // The body's point moves by J_b V = v + w x arm: J_b = [I, -[arm]x].
    const size_t s = static_cast<size_t>(slot(c));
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
const double* Rod::NewtonStep::worldStiffness() {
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

// The fraction of Newton's step at which the first contact apart at the iterate would touch
// (linearised), 1 if none: the step's energy has a kink there (a contact's stiffness k dt^2
// joins, a million times a light body's mass), where halving from the full step stalls. Not a
// forced contact's without a moving body (a surface's, another rod's): A holds its spring
// already, and the step is the one that lands on it. Counting those crept along Newton's step
// from touch to touch (`many_rods` at 1/60 s, 1,800 contacts a rod: the residual fell 5% an
// iteration, 305 of 480 steps unconverged, against 194). A moving body's contact still stops
// the step at its touch: its model turns the body linearly, and past the touch a 0.1 kg box on
// the float build's steel bar (ImplicitCoupling.SteelBar...) was spun at 292 rad/s.
double Rod::NewtonStep::firstTouch() const {
    double first = 1.0;
    const auto touch = [&](double now, double after) {
        if (now <= 0 && after > 0) first = std::min(first, now / (now - after));
    };
    eachPlaneNode([&](size_t p, size_t k, const cga::Vec3&) {
        if (planeForced[p][k]) return;
        double now = 0;
        const double after = planeDepthAfterStep(p, k, now);
        touch(now, after);
    });
    if (rod.m_couplings)
        for (size_t j = 0; j < rod.m_couplings->size(); ++j) {
            const NodeCoupling& c = (*rod.m_couplings)[j];
            if (c.kind != NodeCoupling::Kind::Contact || (couplingForced[j] && slot(c) < 0)) continue;
            double now = 0;
            const double after = depthAfterStep(c, now);
            touch(now, after);
        }
    return first;
}

}  // namespace cgarods
