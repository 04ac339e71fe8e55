// Contact and couplings: penalty contact with planes (section 4.2, eqs. 19, 20) and the
// couplings of a batch (contacts with and attachments to bodies, whose velocities the rod's
// impulses change at every one of its steps).
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "elastic_model.h"
#include "rod_internal.h"

namespace cgarods {

using detail::times;

namespace {

// Penalty contact of one node with a surface (eqs. 19, 20): eps > 0 the penetration, n the unit
// normal, vRel the node's velocity relative to the surface, `anchor` where the node first touched
// (in the surface's present position). The force is eq. (20) f = n eps k plus damping, never
// pulling, and friction: a tangential spring to the anchor capped at the Coulomb limit, beyond
// which the anchor slides along (`sliding` says so). Adds the springs' energy to `energy`.
// `limitNormal` >= 0 is the normal force that sets the Coulomb limit instead of this one's (a
// Newton step's lagged normal force: implicit_newton.cpp). `slide` says how it slides. The
// normal damper grows over `ramp` m from first touch (detail::normalDamper; 0: eq. 20's).
// `stretch` > 0 (an implicit step's, ImplicitSettings::frictionStretch, with its step dt): the
// friction spring and damper are k t, c t with the share t = min(1, limit / ((k + c / dt)
// stretch)), so that sticking holds over at least `stretch` of slip before the cap. Only for
// couplings, whose Newton iterations lag the limit's normal force (so t holds still in them);
// a plane's limit follows its depth, which would make t's derivative a term the matrix lacks.
cga::Vec3 penaltyForce(double eps, const cga::Vec3& n, const cga::Vec3& x, const cga::Vec3& vRel, cga::Vec3& anchor,
                       bool& anchored, double k, double c, double mu, double ramp, bool updateAnchors, double& energy,
                       bool& sliding, FrictionSlide& slide, double limitNormal, double stretch, double dt) {
    const double vn = cga::dot(vRel, n);
    const double fn = std::max(0.0, k * eps - detail::normalDamper(c, eps, vn, ramp).damping * vn);
    const double limit = mu * (limitNormal >= 0 ? limitNormal : fn);
    const double share = stretch > 0 && limit > 0 ? std::min(1.0, limit / ((k + c / dt) * stretch)) : 1.0;
    const double kt = share * k;
    if (!anchored) anchor = x;
    cga::Vec3 slip = x - anchor;
    slip = slip - cga::dot(slip, n) * n;
    cga::Vec3 ft = -kt * slip - share * c * (vRel - vn * n);
    const double ftMag = cga::norm(ft);
    double spring2 = cga::dot(slip, slip);  // the friction spring's squared stretch
    sliding = ftMag > limit;
    slide = FrictionSlide{};
    if (sliding && ftMag > 0) slide = FrictionSlide{(1.0 / ftMag) * ft, limit / ftMag};
    slide.share = share;
    if (sliding) {
        spring2 = std::min(spring2, (limit / kt) * (limit / kt));  // sliding: it holds the limit only
        ft = (ftMag > 0 ? limit / ftMag : 0.0) * ft;
        if (updateAnchors) {
            // Slide: move the anchor so that the spring alone carries the limit.
            const double slipMag = cga::norm(slip);
            const double keep = limit / kt;
            if (slipMag > keep) anchor = anchor + ((slipMag - keep) / slipMag) * slip;
        }
    }
    if (updateAnchors) anchored = true;
    energy += share == 1.0 ? 0.5 * k * (eps * eps + spring2) : 0.5 * (k * eps * eps + kt * spring2);
    return fn * n + ft;
}

}  // namespace

int Rod::addPlane(const cga::Plane& plane) {
    const cga::Vec3 n{plane.e1, plane.e2, plane.e3};
    if (!cga::isFinite(n) || !std::isfinite(plane.einf) || std::abs(cga::norm(n) - 1.0) > 1e-9)
        throw std::invalid_argument("Rod::addPlane: plane must be finite and normalised (|n| = 1; use cga::plane)");
    m_planes.push_back(plane);
    m_anchors.emplace_back(m_screws.size(), cga::Vec3{});
    m_anchored.emplace_back(m_screws.size(), 0);
    m_planeTouch.emplace_back(m_screws.size(), 0);
    m_planeSlide.emplace_back(m_screws.size());
    markConstraintsChanged();
    return static_cast<int>(m_planes.size()) - 1;
}

void Rod::setContact(const ContactSettings& c) {
    auto check = [](double v, bool positive, const char* field) {
        if (!std::isfinite(v) || !(positive ? v > 0 : v >= 0)) {
            std::ostringstream msg;
            msg << "ContactSettings." << field << " must be finite and " << (positive ? "> 0" : ">= 0") << ", got " << v;
            throw std::invalid_argument(msg.str());
        }
    };
    check(c.hardness, true, "hardness");
    check(c.damping, false, "damping");
    check(c.friction, false, "friction");
    check(c.threshold, false, "threshold");
    m_contact = c;
    markConstraintsChanged();
}

// The depth over which this step's contact dampers grow: an implicit step's residual must be
// continuous for Newton (ImplicitSettings::contactDampingDepth); an explicit step keeps eq. (20).
// `many_rods` with every rod implicit, at 1/60 s: 190 of 480 steps unconverged with 0, 72 with
// the default 1e-4 m.
double Rod::contactDampingDepth() const {
    return m_stepIntegrator == Integrator::Implicit ? m_implicit.contactDampingDepth : 0.0;
}

// The slip over which this step's static friction holds before its cap: an implicit step's
// (ImplicitSettings::frictionStretch), else 0 (k and c themselves, eq. 20's).
double Rod::frictionStretch() const {
    return m_stepIntegrator == Integrator::Implicit && m_evalAhead > 0 ? m_implicit.frictionStretch : 0.0;
}

// The same for a coupling: none for a moving body's contact (whose friction keeps k and c: with
// the stretch the float build's steel bar under a 0.1 kg box at 1/240 s was stopped by the
// energy check at 0.57 s, ImplicitCoupling.SteelBar...).
double Rod::frictionStretch(const NodeCoupling& c) const { return couplesMovingBody(c) ? 0.0 : frictionStretch(); }

bool Rod::couplesMovingBody(const NodeCoupling& c) const {
    if (c.body < 0) return false;
    const CouplingBody& b = (*m_couplingBodies)[static_cast<size_t>(c.body)];
    return b.inverseMass > 0 && !detail::restsOnSupports(b);
}

// The same for a coupling: none for a moving body's contact, whose damper stays eq. (20)'s. Grown
// there as well, the float build's steel bar under a 0.1 kg box at 1/240 s gained energy until
// it was stopped (ImplicitCoupling.SteelBar...: at 0.067 s, a budget of -0.14 J).
double Rod::contactDampingDepth(const NodeCoupling& c) const {
    return couplesMovingBody(c) ? 0.0 : contactDampingDepth();
}

// The planes' contact on node i at x, v, added to `force` plane by plane.
void Rod::addPlaneContact(size_t i, const cga::Vec3& x, const cga::Vec3& v, cga::Vec3& f, bool updateAnchors) {
    for (size_t p = 0; p < m_planes.size(); ++p) {
        const cga::Plane& pl = m_planes[p];
        // eq. (19): d = pi . (S e0 ~S), with x = S e0 ~S.
        const double dist = cga::kernels::planePointDistance(pl, cga::kernels::pointFromCoordinates(x));
        const double eps = m_contact.threshold - dist;
        if (eps <= 0) {
            if (updateAnchors) m_anchored[p][i] = 0;
            m_planeTouch[p][i] = 0;
            continue;
        }
        bool anchored = m_anchored[p][i] != 0, sliding = false;
        const cga::Vec3 n{pl.e1, pl.e2, pl.e3};
        const cga::Vec3 fc = penaltyForce(eps, n, x, v, m_anchors[p][i], anchored, m_contact.hardness, m_contact.damping,
                                          m_contact.friction, contactDampingDepth(), updateAnchors, m_contactEnergy, sliding,
                                          m_planeSlide[p][i], -1.0, 0.0, m_evalAhead);
        f = f + fc;
        // Pushing (its normal force not clamped at zero by a fast parting): the Newton step's
        // tangent counts only these.
        m_planeTouch[p][i] = !(cga::dot(fc, n) > 0) ? 0 : sliding ? 2 : 1;
        m_anchored[p][i] = anchored ? 1 : 0;
        m_maxPenetration = std::max(m_maxPenetration, eps);
        ++m_contactCount;
    }
}

// Where a coupling's point is and how fast it moves, `since` seconds into the batch: carried by
// another rod's nodes (read live, advanced to this evaluation's time), by its body (advanced to
// m_evalAhead past the body's state), or moving with its own velocity.
void Rod::couplingTarget(const NodeCoupling& c, double since, cga::Vec3& p, cga::Vec3& vp) const {
    p = c.point;
    vp = c.velocity;
    if (c.other) {
        p = c.otherOffset * c.normal;
        vp = cga::Vec3{0, 0, 0};
        for (size_t k = 0; k < 3; ++k) {
            cga::Vec3 xo, vo;
            c.other->stateAtEvaluation(c.otherNodes[k], m_time + m_evalAhead, m_evalAhead,
                                       m_stepIntegrator == Integrator::Implicit, xo, vo);
            p = p + c.otherWeights[k] * xo;
            vp = vp + c.otherWeights[k] * vo;
        }
    } else if (c.body >= 0) {
        const CouplingBody& b = (*m_couplingBodies)[static_cast<size_t>(c.body)];
        const cga::Vec3 turn = b.rotation + m_evalAhead * b.angularVelocity;
        const cga::Vec3 arm = c.point - b.centre;
        p = c.point + b.displacement + m_evalAhead * b.linearVelocity + cga::cross(turn, arm);
        vp = b.linearVelocity + cga::cross(b.angularVelocity, p - (b.centre + b.displacement));
    } else {
        p = p + since * vp;
    }
}

// The rods of a group take each step one after the other (RodSystem), and a rod-rod contact's
// action and reaction are equal only if both rods see each other as they see themselves at their
// own force evaluation of the step: an explicit rod evaluates at x(n+1) with the velocity of its
// first kick, v(n+1/2) for Verlet (eqs. 16, 17), v(n+1) for IC (eq. 10). A rod asked at `when`
// (the asking rod's evaluation, `dt` into its step) that has not yet taken the step is one step
// behind and is advanced by the same kick and drift (its acceleration F/m, the world form of
// eq. 13's body acceleration); one that has taken it has the position already and, for Verlet,
// the second half kick taken back. (Read at their own times, a rod falling on another saw a depth
// lagging by its speed times the step: 5-10% of the impulse.) The implicit step is advanced by
// its velocity only, except where an implicit rod asks about one that has not yet taken the step:
// that one is held where it is. Its free flight x + dt v is where it would be if nothing stopped
// it, and a rod falling onto the asker is stopped by it: the asker, whose one step spans the
// substep, took the whole overlap of that flight as a penalty force and was driven into what lay
// under it (six rods dropped on a 5 kg box: a box edge 27 mm into the lowest rod, 351 of 2,880
// steps unconverged; the rod later in the order then meets the asker's new state). Held, the
// asker meets the present overlap, and the falling rod is stopped by the asker where it now is:
// block Gauss-Seidel on the latest states, the reaction reaching the asker a substep later
// through the overlap that is left (0.28 mm, 66 unconverged). An impact between two free rods
// passes on less than its momentum that way (README, limits); the flight passed on four times it.
void Rod::stateAtEvaluation(int i, double when, double dt, bool askerImplicit, cga::Vec3& x, cga::Vec3& v) const {
    const size_t n = static_cast<size_t>(i);
    x = m_positions[n];
    v = m_velocities[n];
    const double lag = when - m_time;
    const Integrator integrator = m_stepIntegrator;
    if (!(dt > 0) || m_fixed[n]) {
        x = x + lag * v;
        return;
    }
    const cga::Vec3 a = (1.0 / m_settings->masses()[n]) * m_forces[n];
    const double kick = integrator == Integrator::VerletIC ? 0.5 * dt : dt;
    if (integrator == Integrator::Implicit) {
        if (!(askerImplicit && lag > 0.5 * dt)) x = x + lag * v;
    } else if (lag > 0.5 * dt) {  // a step behind
        v = v + kick * a;
        x = x + dt * v;
    } else if (integrator == Integrator::VerletIC) {
        v = v - kick * a;
    }
}

// Forces of the batch's couplings at positions x and velocities v, added to `force`: each
// coupling's point moves with its body (advanced to m_evalAhead past the bodies' state).
void Rod::couplingForces(const std::vector<cga::Vec3>& x, const std::vector<cga::Vec3>& v,
                         std::vector<cga::Vec3>& force, bool updateAnchors) {
    m_couplingPower = 0;
    const double since = m_time + m_evalAhead - m_couplingStart;
    for (size_t j = 0; j < m_couplings->size(); ++j) {
        NodeCoupling& c = (*m_couplings)[j];
        const size_t i = static_cast<size_t>(c.node);
        // The rod's side: its node, or a point of a surface triangle by its weights.
        cga::Vec3 xr = x[i], vr = v[i];
        if (c.onTriangle()) {
            xr = vr = cga::Vec3{0, 0, 0};
            for (size_t k = 0; k < 3; ++k) {
                xr = xr + c.weights[k] * x[static_cast<size_t>(c.nodes[k])];
                vr = vr + c.weights[k] * v[static_cast<size_t>(c.nodes[k])];
            }
            // The face's inward normal now (its nodes are outward, right hand); held through a
            // Newton step's iterations (their tangent has no term for a turning normal, which a
            // deep first iterate's force makes large) and taken at the step's end.
            if (c.followsFace && (updateAnchors || !m_newtonIterating)) {
                const cga::Vec3& a = x[static_cast<size_t>(c.nodes[0])];
                const cga::Vec3 n = cga::cross(x[static_cast<size_t>(c.nodes[1])] - a, x[static_cast<size_t>(c.nodes[2])] - a);
                const double length = cga::norm(n);
                if (length > 0) c.normal = (-1.0 / length) * n;
            }
        }
        cga::Vec3 p, vp;
        couplingTarget(c, since, p, vp);
        const cga::Vec3 shift = p - c.point;  // the body's motion at the point since the batch began
        cga::Vec3 f{0, 0, 0};
        if (c.kind == NodeCoupling::Kind::Attachment) {
            const cga::Vec3 d = p - xr;
            f = c.hardness * d + c.damping * (vp - vr);
            m_contactEnergy += 0.5 * c.hardness * cga::dot(d, d);
            c.penetration = std::max(c.penetration, cga::norm(d));
        } else {
            double left = 0;  // the forgiven depth still left, receding at the recovery speed
            if (c.offset > 0) {
                left = std::max(0.0, c.offset - c.recoverySpeed * since);
                if (left > 0) {
                    p = p - left * c.normal;
                    vp = vp + c.recoverySpeed * c.normal;
                }
            }
            // eq. (19) for the plane through p with normal n: d = pi . x.
            const cga::Plane plane{c.normal.x, c.normal.y, c.normal.z, cga::dot(c.normal, p)};
            const double dist = cga::kernels::planePointDistance(plane, cga::kernels::pointFromCoordinates(xr));
            // The force the contact holds (pressure) as the spring's reach beyond its sphere:
            // f = pressure + k eps at the surface, continuous down to zero a reach above it.
            const double reach = c.pressure / c.hardness;
            c.depth = c.radius - dist;
            const double eps = c.depth + reach;
            c.normalSpeed = cga::dot(vr - vp, c.normal);
            if (eps <= 0) {
                // A node that chatters on a hard surface keeps its friction anchor until it is
                // clearly off (a quarter of its radius, at least 0.1 mm), so that static friction holds.
                if (updateAnchors && eps < -std::max(0.25 * c.radius, 1e-4)) c.anchored = false;
                c.force = f;
                continue;
            }
            cga::Vec3 anchor = c.anchor + shift;
            f = penaltyForce(eps, c.normal, xr, vr - vp, anchor, c.anchored, c.hardness, c.damping, c.friction,
                             contactDampingDepth(c), updateAnchors, m_contactEnergy, c.sliding, c.slide,
                             m_frictionNormals ? (*m_frictionNormals)[j] : -1.0, frictionStretch(c), m_evalAhead);
            if (updateAnchors) c.anchor = anchor - shift;
            c.penetration = std::max(c.penetration, c.depth + left);  // the true depth
            m_maxPenetration = std::max(m_maxPenetration, c.depth);
            ++m_contactCount;
        }
        c.force = f;
        if (c.onTriangle())
            for (size_t k = 0; k < 3; ++k) force[static_cast<size_t>(c.nodes[k])] = force[static_cast<size_t>(c.nodes[k])] + c.weights[k] * f;
        else
            force[i] = force[i] + f;
        m_couplingPower += cga::dot(f, vp);
    }
}

// The couplings' share of a velocity kick of `weight` seconds: their impulses, and the opposite
// impulse on their bodies, which changes the bodies' velocities at once.
void Rod::kickCouplings(double weight) {
    if (!m_couplings) return;
    for (NodeCoupling& c : *m_couplings) {
        const cga::Vec3 J = weight * c.force;
        c.impulse = c.impulse + J;
        if (c.body < 0) continue;
        CouplingBody& b = (*m_couplingBodies)[static_cast<size_t>(c.body)];
        // On the line of the node's force, so that linear and angular momentum pass exactly: about
        // the batch start's centre, where the owner applies the sum (and the body's centre then
        // moves with its final velocity, which adds no moment).
        const cga::Vec3 L = cga::cross(couplingPoint(c) - b.centre, J);
        b.impulse = b.impulse - J;
        b.angularImpulse = b.angularImpulse - L;
        b.linearVelocity = b.linearVelocity - b.inverseMass * J;
        b.angularVelocity = b.angularVelocity - times(b.inverseInertia, L);
    }
}

cga::Vec3 Rod::couplingPoint(const NodeCoupling& c) const {
    if (!c.onTriangle()) return m_positions[static_cast<size_t>(c.node)];
    cga::Vec3 x{0, 0, 0};
    for (size_t k = 0; k < 3; ++k) x = x + c.weights[k] * m_positions[static_cast<size_t>(c.nodes[k])];
    return x;
}

bool detail::restsOnSupports(const CouplingBody& b) {
    if (!b.supportCount) return false;
    for (size_t j = 0; j < b.supportCount; ++j)
        if (!b.supports[j].sticks) return false;
    return true;
}

// The body's velocity into its supports taken out (BodySupport), as the rigid solver will hold
// it: projected Gauss-Seidel over its points, each brought to rest along its normal (never
// pulled) and, where it sticks and is pressed, along the surface. An explicit rod's steps kick
// the body by the couplings' impulses, and the body moves on between them by its velocity.
void detail::holdOnSupports(CouplingBody& b) {
    if (!b.supportCount || !(b.inverseMass > 0)) return;
    // An impulse lambda along unit e at the point stops its speed along e.
    auto stop = [&](const cga::Vec3& arm, const cga::Vec3& e, double speed) {
        const cga::Vec3 turning = cga::cross(arm, e);
        const cga::Vec3 spin = times(b.inverseInertia, turning);
        const double lambda = -speed / (b.inverseMass + cga::dot(turning, spin));
        b.linearVelocity = b.linearVelocity + (lambda * b.inverseMass) * e;
        b.angularVelocity = b.angularVelocity + lambda * spin;
    };
    for (int sweep = 0; sweep < 4; ++sweep)
        for (size_t j = 0; j < b.supportCount; ++j) {
            const BodySupport& p = b.supports[j];
            const cga::Vec3 arm = p.point - b.centre;
            auto speed = [&] { return b.linearVelocity + cga::cross(b.angularVelocity, arm) - p.velocity; };
            const double closing = cga::dot(p.normal, speed());
            if (closing > 0) continue;  // leaving it
            stop(arm, p.normal, closing);
            if (!p.sticks) continue;
            cga::Vec3 slide = speed();
            const double along = cga::norm(slide);
            if (!(along > 0)) continue;
            stop(arm, (1.0 / along) * slide, along);
        }
}

void Rod::advanceCouplingBody(CouplingBody& b, double dt) {
    detail::holdOnSupports(b);
    b.displacement = b.displacement + dt * b.linearVelocity;
    b.rotation = b.rotation + dt * b.angularVelocity;
}

void Rod::advanceCouplingBodies(std::vector<CouplingBody>& bodies, double dt) {
    for (CouplingBody& b : bodies) advanceCouplingBody(b, dt);
}

namespace {

// "<field> must be finite and > 0, got v" (positive) or ">= 0"; empty when it is.
std::string badValue(double v, bool positive, const char* field) {
    if (std::isfinite(v) && (positive ? v > 0 : v >= 0)) return {};
    std::ostringstream msg;
    msg << field << " must be finite and " << (positive ? "> 0" : ">= 0") << ", got " << v;
    return msg.str();
}

// What is wrong with a coupling of a rod of `nodes` nodes in a batch of `bodies` bodies, naming
// the field; empty when nothing is.
std::string couplingProblem(const NodeCoupling& c, int nodes, size_t bodies) {
    if (c.node < 0 || c.node >= nodes) return "node out of range";
    if (c.onTriangle()) {
        double sum = 0;
        for (size_t k = 0; k < 3; ++k) {
            if (c.nodes[k] < 0 || c.nodes[k] >= nodes) return "a triangle node out of range";
            if (!std::isfinite(c.weights[k]) || c.weights[k] < -1e-9) return "a triangle weight is negative or not finite";
            sum += c.weights[k];
        }
        if (std::abs(sum - 1.0) > 1e-6 || c.nodes[0] != c.node) return "triangle weights must sum to 1 and nodes[0] be the node";
    }
    if (c.other)
        for (int i : c.otherNodes)
            if (i < 0 || i >= c.other->nodeCount()) return "a node of the other rod is out of range";
    if (c.body < -1 || c.body >= static_cast<int>(bodies)) return "body index out of range";
    const std::pair<double, const char*> positive[] = {{c.hardness, "hardness"}};
    const std::pair<double, const char*> nonNegative[] = {{c.damping, "damping"},        {c.friction, "friction"},
                                                          {c.radius, "radius"},          {c.offset, "offset"},
                                                          {c.recoverySpeed, "recoverySpeed"}, {c.pressure, "pressure"}};
    for (const auto& [v, field] : positive)
        if (std::string why = badValue(v, true, field); !why.empty()) return why;
    for (const auto& [v, field] : nonNegative)
        if (std::string why = badValue(v, false, field); !why.empty()) return why;
    if (!cga::isFinite(c.point)) return "point is not finite";
    if (!cga::isFinite(c.velocity)) return "velocity is not finite";
    if (!cga::isFinite(c.anchor)) return "anchor is not finite";
    if (c.kind == NodeCoupling::Kind::Contact && std::abs(cga::norm(c.normal) - 1.0) > 1e-6) {
        std::ostringstream msg;
        msg << "normal must be of unit length (a contact's), got |normal| = " << cga::norm(c.normal);
        return msg.str();
    }
    return {};
}

}  // namespace

void Rod::beginCouplings(const CouplingBatch& batch) {
    if (m_couplings) throw std::logic_error("Rod::beginCouplings: a batch is open (endCouplings ends it)");
    // Validated once, at the batch's start: the steps then trust the couplings.
    std::vector<NodeCoupling>& couplings = batch.couplings;
    for (size_t k = 0; k < couplings.size(); ++k) {
        const NodeCoupling& c = couplings[k];
        const std::string why = couplingProblem(c, nodeCount(), batch.bodies.size());
        if (!why.empty()) {
            std::ostringstream msg;
            msg << "Rod::beginCouplings: coupling " << k << " (node " << c.node << ", body " << c.body << "): " << why;
            throw std::invalid_argument(msg.str());
        }
    }
    m_couplingBodies = &batch.bodies;
    m_couplings = &couplings;
    m_couplingStart = m_time;
    // The stable step counts every coupling on a node together: k and c summed per node.
    m_couplingRate2 = m_couplingDampingRate = m_couplingPower = 0;
    m_nodeCouplingSums.assign(m_screws.size(), {0.0, 0.0});
    for (NodeCoupling& c : couplings) {
        c.impulse = c.force = cga::Vec3{0, 0, 0};
        c.penetration = c.depth = 0;
        if (!c.reachable) continue;
        // A triangle's spring k w w^T adds at most k w_k to node k's row (its Gershgorin
        // bound), so the per-node sums stay an upper bound of the coupling's frequency.
        for (size_t k = 0; k < (c.onTriangle() ? 3u : 1u); ++k) {
            auto& sum = m_nodeCouplingSums[static_cast<size_t>(c.onTriangle() ? c.nodes[k] : c.node)];
            const double w = c.onTriangle() ? c.weights[k] : 1.0;
            sum[0] += c.hardness * w;
            sum[1] += c.damping * w;
        }
    }
    for (size_t i = 0; i < m_screws.size(); ++i) {
        const double mass = m_settings->masses()[i];
        m_couplingRate2 = std::max(m_couplingRate2, m_nodeCouplingSums[i][0] / mass);
        m_couplingDampingRate = std::max(m_couplingDampingRate, m_nodeCouplingSums[i][1] / mass);
    }
    settleForces(true);
}

void Rod::endCouplings() {
    if (!m_couplings) return;
    m_couplingBodies = nullptr;
    m_couplings = nullptr;
    m_couplingRate2 = m_couplingDampingRate = m_couplingPower = 0;
    // The forces and accelerations held the batch's couplings: the next step (or batch, or
    // change) evaluates them again, and the energy budget takes in then what the couplings held.
    m_accelerationsValid = false;
    m_forcesHoldEndedBatch = true;
    // A warped model's rotations move on as a force evaluation here would move them (their
    // extraction is warm-started), so that every later state is the same, bit for bit, as when
    // the batch's end evaluated the forces: no product with K, the extraction only.
    m_elasticModel->refreshRotations({m_screws, m_positions, m_velocities});
}

// The forces and accelerations of the present state with the present couplings (none, or a new
// batch's), after the couplings changed. So does the contact energy, by what the couplings hold
// (not work done by the rod): the energy budget takes in the difference. A new batch extracts
// the rotations again (as its start always did); after a batch's end they are those that
// endCouplings refreshed at this state.
void Rod::settleForces(bool extractRotations) {
    const double before = m_diagnostics.totalEnergy();
    presentAccelerations(extractRotations);
    updateDiagnostics(0.0);
    m_diagnostics.energyBudget += m_diagnostics.totalEnergy() - before;
    m_forcesHoldEndedBatch = false;
}

}  // namespace cgarods
