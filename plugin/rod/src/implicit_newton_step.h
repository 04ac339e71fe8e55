// The Newton implicit step's state (Rod::NewtonStep): its iterate, residual, matrix and contact
// active set, kept between its iterations. The iteration (Rod::stepNewton, the residual and the
// line search) is implicit_newton.cpp; Newton's matrix and which contacts it holds,
// implicit_newton_contacts.cpp.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "implicit_system.h"
#include "rod_internal.h"

namespace cgarods {

// The step's iterate and everything the solve keeps between its iterations.
struct Rod::NewtonStep {
    using Mat3 = Eigen::Matrix3d;
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    static Eigen::Vector3d toEigen(const cga::Vec3& v) { return {v.x, v.y, v.z}; }
    static Mat3 crossMatrix(const cga::Vec3& v) {
        Mat3 m;
        m << 0, -v.z, v.y, v.z, 0, -v.x, -v.y, v.x, 0;
        return m;
    }
    static Mat3 contactBlock(const cga::Vec3& n, double k, double c, const detail::NormalDamper& nd, double dt,
                             bool anchored, const FrictionSlide& state, bool sliding, bool friction, bool normalPart = true);

    Rod& rod;
    double dt;             // the solve's step: the rod's, or BDF2's 2/3 of it (Rod::implicitStart)
    double stepTime = 0;   // the rod's step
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
    double phi = 0;            // the step's incremental potential at the last evaluation
    // Contacts apart at the iterate that A holds all the same, because the last Newton step
    // would have driven them in (addPenetrating): per plane and node, and per coupling.
    std::vector<std::vector<char>> planeForced;
    std::vector<char> couplingForced;
    std::vector<double> frictionNormals;  // per coupling: the last accepted iterate's normal force

    bool lagFriction();
    bool frictionFrozen = false;
    int lags = 0;

    NewtonStep(Rod& r, double step) : rod(r), dt(step), stepTime(step), S(*r.m_system) {}

    CouplingBody& body(size_t slot) { return (*rod.m_couplingBodies)[static_cast<size_t>(bodies[slot])]; }
    // The slot of the moving body a coupling acts on, or -1.
    int slot(const NodeCoupling& c) const { return c.body < 0 ? -1 : slotOf[static_cast<size_t>(c.body)]; }
    // The coupling's side on the rod of per-node `values` (its node, or its triangle's by weight).
    cga::Vec3 onRod(const NodeCoupling& c, const std::vector<cga::Vec3>& values) const {
        if (!c.onTriangle()) return values[static_cast<size_t>(c.node)];
        cga::Vec3 sum{0, 0, 0};
        for (size_t k = 0; k < 3; ++k) sum = sum + c.weights[k] * values[static_cast<size_t>(c.nodes[k])];
        return sum;
    }
    // The velocity of the coupling's point on body `slot` at body velocities W (J_b W).
    cga::Vec3 onBody(const NodeCoupling& c, int slot, const Vec6& W) const {
        const cga::Vec3 arm = c.point - (*rod.m_couplingBodies)[static_cast<size_t>(bodies[static_cast<size_t>(slot)])].centre;
        return cga::Vec3{W[0], W[1], W[2]} + cga::cross({W[3], W[4], W[5]}, arm);
    }
    // Adds dt J_b^T f (the body takes -f; about the body's point of the contact, as J_b has it)
    // to a body residual.
    void addBodyShare(const NodeCoupling& c, int slot, const cga::Vec3& f, Vec6& residual) const {
        const cga::Vec3 arm = c.point - (*rod.m_couplingBodies)[static_cast<size_t>(bodies[static_cast<size_t>(slot)])].centre;
        residual.head<3>() += dt * toEigen(f);
        residual.tail<3>() += dt * toEigen(cga::cross(arm, f));
    }

    void findBodies();

    // The bodies' supports (implicit_newton_supports.cpp).
    const CouplingBody& bodyAt(size_t slot) const;
    // f(slot, body, support, k_s) for each support of each body in the solve.
    template <class F>
    void eachSupport(F f) const {
        for (size_t s = 0; s < bodies.size(); ++s) {
            const CouplingBody& b = bodyAt(s);
            for (size_t j = 0; j < b.supportCount; ++j) f(s, b, b.supports[j], supportStiffness(s));
        }
    }
    double supportStiffness(size_t slot) const;
    cga::Vec3 supportSpeed(size_t slot, const BodySupport& p, const Vec6& W) const;
    cga::Vec3 supportStretch(size_t slot, const BodySupport& p, const Vec6& W) const;
    void addSupportForces(const std::vector<Vec6>& W);
    void addSupportBlocks();
    void supportState(std::vector<int>& out) const;
    double supportPower() const;

    void takeSolvedBodyVelocities();

    void creditBodyWork();

    void setBodyVelocities(const std::vector<Vec6>& W);

    double evaluate(const Eigen::VectorXd& w, const std::vector<Vec6>& W);

    bool converged() const;

    void momentumScale();

    // A contact A holds: touching at the iterate and pushing (not pulling free faster than its
    // spring pushes: the normal force clamped at zero, no spring or damper acting). Its normal
    // force as penaltyForce has it, not the force's normal component: a lagged friction limit
    // acts on a contact whose normal force is clamped, and its round-off off the tangent plane
    // (1e-32 N) made such a contact count, its spring in A with no force behind it (Newton
    // linear, 0.6 a step, on `rod_on_boxes`: A's normal row of the box 60% off the residual's
    // derivative).
    bool pushing(const NodeCoupling& c) const {
        const double eps = c.depth + c.pressure / c.hardness;
        if (!(eps > 0)) return false;
        const double damping = detail::normalDamper(c.damping, eps, c.normalSpeed, rod.contactDampingDepth(c)).damping;
        return c.hardness * eps - damping * c.normalSpeed > 0;
    }

    void addRodBlock(const int* nodesA, const double* wA, int nA, const int* nodesB, const double* wB, int nB,
                     const Mat3& hP) {
        for (int a = 0; a < nA; ++a) {
            const int ra = rod.m_freeDof[static_cast<size_t>(nodesA[a])];
            if (ra < 0) continue;
            for (int b = 0; b < nB; ++b) {
                const int cb = rod.m_freeDof[static_cast<size_t>(nodesB[b])];
                if (cb < 0) continue;
                const double w = wA[a] * wB[b];
                for (int q = 0; q < 3; ++q) {
                    // A node's three rows lie together in each column of its blocks: one search
                    // a column (the entries one by one were 4% of `many_rods`' instructions).
                    if (double* e = S.entry(ra, cb + q, 3)) {
                        for (int p = 0; p < 3; ++p) e[p] += w * hP(p, q);
                        continue;
                    }
                    for (int p = 0; p < 3; ++p)
                        if (double* e = S.entry(ra + p, cb + q)) *e += w * hP(p, q);
                }
            }
        }
    }

    // A at the iterate; `sameIterate`: the iterate has not moved since the last call (findStep's
    // rounds, whose contacts alone change), so the elastic tangent is the one it assembled.
    void assemble(bool sameIterate = false);
    const double* tangentValues = nullptr;  // the last assembled elastic tangent (assemble)

    double depthAfterStep(const NodeCoupling& c, double& now) const;

    double planeDepthAfterStep(size_t p, size_t k, double& now) const;

    template <class F>
    void eachPlaneNode(F f) const {
        for (size_t p = 0; p < rod.m_planes.size(); ++p) {
            const cga::Vec3 n{rod.m_planes[p].e1, rod.m_planes[p].e2, rod.m_planes[p].e3};
            for (int i : rod.m_freeNodes) f(p, static_cast<size_t>(i), n);
        }
    }

    double reach(const NodeCoupling& c) const;

    bool addPenetrating();

    bool addForcedForces(Eigen::VectorXd& rr, std::vector<Vec6>& rrb);

    bool dropPulling();

    void clearForced();

    bool couplingBlock(const NodeCoupling& c, bool forced, Mat3& hP) const;
    bool clampedFriction(const NodeCoupling& c) const;
    static int couplingNodes(const NodeCoupling& c, const int*& nodes, const double*& weights);
    void addCoupling(const NodeCoupling& c, bool forced);
    void addCouplingBody(const NodeCoupling& c, bool forced);
    void assembleBodies();

    const double* worldStiffness();

    double firstTouch() const;

    bool lineSearch(double& merit);

    void moveNodes();

    void solve();

    // The held matrix (implicit_newton_reuse.cpp: S.held, the last fresh factorisation) and the
    // quasi-Newton steps taken with it: their curvature pairs of this step (s the iterate's
    // change, y the residual's, both over [v; V]).
    std::vector<Eigen::VectorXd> pairS, pairY;
    std::vector<int> touch;  // the contacts' state now
    bool bodiesHeld = false;  // S.held's body blocks are this step's
    void holdMatrix();
    void holdBodies();
    void touchState(std::vector<int>& out) const;
    void solveWithFactors(const Eigen::VectorXd& rodR, const std::vector<Vec6>& bodyR);
    Eigen::VectorXd pack(const Eigen::VectorXd& rodPart, const std::vector<Vec6>& bodyPart) const;
    void rememberPair(const Eigen::VectorXd& z0, const Eigen::VectorXd& g0);
    bool solveReused();
    bool contactsInBatch() const;
    void iterate(double merit);
    bool findStep(bool reuse);

    double slope() const;
};

}  // namespace cgarods
