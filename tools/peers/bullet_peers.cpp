// Bullet's deformable bodies on rod problems (see bullet_peers.h for what is mapped and how).
#include "bullet_peers.h"

// GCC's -Wmaybe-uninitialized fires inside Bullet's own templates (btAlignedObjectArray::resize
// with a default btVector3, instantiated from btModifiedGramSchmidt) depending on inlining; the
// code is Bullet's, so the warning is silenced for Bullet's headers only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <btBulletDynamicsCommon.h>
#include <BulletSoftBody/btDeformableBodySolver.h>
#include <BulletSoftBody/btDeformableCorotatedForce.h>
#include <BulletSoftBody/btDeformableGravityForce.h>
#include <BulletSoftBody/btDeformableLinearElasticityForce.h>
#include <BulletSoftBody/btDeformableMultiBodyConstraintSolver.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyHelpers.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace cgarods::peers {

const char* name(PeerModel model) {
    switch (model) {
        case PeerModel::SoftBody: return "softbody";
        case PeerModel::DeformableLinearElasticity: return "deformable-linear";
        case PeerModel::DeformableCorotated: return "deformable-corotated";
    }
    return "unknown";
}

namespace {

// Collision margin of the soft body, m: contacts start this far above the ground.
constexpr double kCollisionMargin = 1e-3;
// Half extents of the ground box, m (its top face is the ground plane).
constexpr double kGroundHalfWidth = 100.0;
constexpr double kGroundHalfThickness = 1.0;
// A position beyond this (m) counts as a blow-up.
constexpr double kHugePosition = 1e6;
// So does a node this many mesh diagonals from rest (plus what gravity and loads explain).
constexpr double kBlowUpDiagonals = 1000;

btVector3 toBt(const cga::Vec3& v) { return btVector3(v.x, v.y, v.z); }
cga::Vec3 toCga(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
bool finite(const cga::Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void require(bool condition, const std::string& what) {
    if (!condition) throw std::invalid_argument("PeerProblem." + what);
}

void checkIndex(int index, int nodeCount, const std::string& field) {
    require(index >= 0 && index < nodeCount, field + ": node " + std::to_string(index) +
                                                 " out of range [0, " + std::to_string(nodeCount - 1) +
                                                 "]");
}

// Every rejected input names its field. The mesh itself is checked by cgarods::validate.
void checkProblem(const PeerProblem& p) {
    require(p.mesh.order == ElementOrder::Linear,
            "mesh must have linear (4-node) tets: Bullet has no 10-node elements");
    validate(p.mesh);
    const int n = p.mesh.nodeCount();
    for (int i : p.pinned) checkIndex(i, n, "pinned");
    for (int i : p.probes) checkIndex(i, n, "probes");
    for (const auto& [i, f] : p.nodeForces) {
        checkIndex(i, n, "nodeForces");
        require(finite(f), "nodeForces: force on node " + std::to_string(i) + " must be finite");
    }
    require(finite(p.gravity), "gravity must be finite");
    require(std::isfinite(p.groundHeight), "groundHeight must be finite");
    require(std::isfinite(p.dt) && p.dt > 0, "dt must be > 0");
    require(std::isfinite(p.duration) && p.duration >= 0, "duration must be >= 0");
    require(p.solver.softBodyIterations >= 1, "solver.softBodyIterations must be >= 1");
    require(p.solver.cgMaxIterations >= 1, "solver.cgMaxIterations must be >= 1");
    require(std::isfinite(p.solver.cgTolerance) && p.solver.cgTolerance > 0,
            "solver.cgTolerance must be > 0");
    require(p.solver.newtonIterations >= 1, "solver.newtonIterations must be >= 1");
}

// Lumped masses: rho V / 4 to each corner of every tet (total rho * volume, as our rods);
// pinned nodes 0 (Bullet's "fixed").
std::vector<btScalar> lumpedMasses(const PeerProblem& p) {
    std::vector<btScalar> mass(p.mesh.nodes.size(), 0);
    const double rho = p.material.density();
    for (int e = 0; e < p.mesh.elementCount(); ++e) {
        const double quarter = 0.25 * rho * cornerVolume(p.mesh, e);
        for (int k = 0; k < 4; ++k) mass[p.mesh.elements[e][k]] += quarter;
    }
    for (int i : p.pinned) mass[i] = 0;
    return mass;
}

// The unique edges of the tets, each once (node pairs sorted).
std::vector<std::array<int, 2>> uniqueEdges(const TetMesh& mesh) {
    static constexpr int kEdges[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};
    std::vector<std::array<int, 2>> edges;
    edges.reserve(mesh.elements.size() * 6);
    for (const TetNodes& t : mesh.elements)
        for (const auto& e : kEdges)
            edges.push_back({std::min(t[e[0]], t[e[1]]), std::max(t[e[0]], t[e[1]])});
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    return edges;
}

// Constant dead loads on nodes as a Lagrangian force: in the deformable solver a node's m_f is
// never read, so loads must enter the residual as a force. No Jacobian (they are constant).
// Its type is BT_MASSSPRING_FORCE only because the world merges forces of equal type and no
// mass-spring force is ever added here.
class NodalLoadForce : public btDeformableLagrangianForce {
public:
    explicit NodalLoadForce(std::vector<std::pair<int, btVector3>> loads) : m_loads(std::move(loads)) {}

    void addScaledForces(btScalar scale, TVStack& force) override { addLoads(scale, force); }
    void addScaledExplicitForce(btScalar scale, TVStack& force) override { addLoads(scale, force); }
    void addScaledDampingForce(btScalar, TVStack&) override {}
    void addScaledDampingForceDifferential(btScalar, const TVStack&, TVStack&) override {}
    void addScaledElasticForceDifferential(btScalar, const TVStack&, TVStack&) override {}
    void buildDampingForceDifferentialDiagonal(btScalar, TVStack&) override {}
    btDeformableLagrangianForceType getForceType() override { return BT_MASSSPRING_FORCE; }

private:
    void addLoads(btScalar scale, TVStack& force) {
        for (int b = 0; b < m_softBodies.size(); ++b) {
            const btSoftBody* psb = m_softBodies[b];
            if (!psb->isActive()) continue;
            for (const auto& [i, f] : m_loads) {
                const btSoftBody::Node& node = psb->m_nodes[i];
                if (node.m_im > 0) force[node.index] += scale * f;
            }
        }
    }

    std::vector<std::pair<int, btVector3>> m_loads;
};

// Rayleigh damping for the corotated model: Bullet's linear-elasticity force with its elastic
// terms switched off, so only its damping (alpha M + beta K, implicit) acts. The predictor's
// effective mass (addScaledHessian, used for collision prediction only) is left undamped.
class RayleighDampingForce : public btDeformableLinearElasticityForce {
public:
    RayleighDampingForce(btScalar mu, btScalar lambda, btScalar alpha, btScalar beta)
        : btDeformableLinearElasticityForce(mu, lambda, alpha, beta) {}

    void addScaledElasticForce(btScalar, TVStack&) override {}
    void addScaledElasticForceDifferential(btScalar, const TVStack&, TVStack&) override {}
    void addScaledHessian(btScalar) override {}
    double totalElasticEnergy(btScalar) override { return 0; }
};

// btDeformableBodySolver keeps its CG and Newton settings protected and offers no setters.
class TunedDeformableBodySolver : public btDeformableBodySolver {
public:
    void tune(const PeerSolverSettings& s) {
        m_cg.m_maxIterations = s.cgMaxIterations;
        m_cg.setTolerance(s.cgTolerance);
        m_cr.m_maxIterations = s.cgMaxIterations;
        m_cr.setTolerance(s.cgTolerance);
        m_maxNewtonIterations = s.newtonIterations;
    }
};

// Everything one run creates, freed in reverse order of creation (the soft body and the ground
// leave the world first; the forces outlive the soft body's removal, which still reads them).
struct Scene {
    std::unique_ptr<btCollisionConfiguration> config;
    std::unique_ptr<btCollisionDispatcher> dispatcher;
    std::unique_ptr<btBroadphaseInterface> broadphase;
    std::unique_ptr<TunedDeformableBodySolver> deformableSolver;  // deformables only
    std::unique_ptr<btConstraintSolver> constraintSolver;
    std::unique_ptr<btDiscreteDynamicsWorld> world;
    btSoftBodyWorldInfo* worldInfo = nullptr;  // owned by the world
    std::vector<std::unique_ptr<btDeformableLagrangianForce>> forces;
    std::unique_ptr<btCollisionShape> groundShape;
    std::unique_ptr<btRigidBody> ground;
    std::unique_ptr<btSoftBody> body;

    Scene() = default;
    Scene(const Scene&) = delete;
    Scene& operator=(const Scene&) = delete;
    ~Scene() {
        if (world && body) world->removeCollisionObject(body.get());
        if (world && ground) world->removeRigidBody(ground.get());
        body.reset();
        forces.clear();
        ground.reset();
        groundShape.reset();
        world.reset();
        constraintSolver.reset();
        deformableSolver.reset();
        broadphase.reset();
        dispatcher.reset();
        config.reset();
    }
};

// The soft body: nodes with lumped masses, tetras, unique edges as links.
std::unique_ptr<btSoftBody> makeBody(btSoftBodyWorldInfo& info, const PeerProblem& p) {
    std::vector<btVector3> x;
    x.reserve(p.mesh.nodes.size());
    for (const cga::Vec3& v : p.mesh.nodes) x.push_back(toBt(v));
    const std::vector<btScalar> mass = lumpedMasses(p);
    auto psb = std::make_unique<btSoftBody>(&info, p.mesh.nodeCount(), &x[0], mass.data());
    for (const TetNodes& t : p.mesh.elements) psb->appendTetra(t[0], t[1], t[2], t[3]);
    for (const auto& e : uniqueEdges(p.mesh)) psb->appendLink(e[0], e[1], nullptr, false);
    psb->getCollisionShape()->setMargin(kCollisionMargin);
    // Contact hardness 1 against static and dynamic rigid bodies; friction 0.5 comes from the
    // ground (kDF multiplies it).
    psb->m_cfg.kKHR = 1;
    psb->m_cfg.kCHR = 1;
    psb->m_cfg.kDF = 1;
    // Never sleep: a settling cantilever is slow, not at rest.
    psb->m_sleepingThreshold = 0;
    psb->setActivationState(DISABLE_DEACTIVATION);
    return psb;
}

// The ground: the top face of a static box (see the header: SDF contacts need convex shapes).
void addGround(Scene& s, const PeerProblem& p) {
    double cx = 0, cy = 0;
    for (const cga::Vec3& v : p.mesh.nodes) {
        cx += v.x;
        cy += v.y;
    }
    cx /= p.mesh.nodeCount();
    cy /= p.mesh.nodeCount();
    s.groundShape = std::make_unique<btBoxShape>(
        btVector3(kGroundHalfWidth, kGroundHalfWidth, kGroundHalfThickness));
    btTransform pose;
    pose.setIdentity();
    pose.setOrigin(btVector3(cx, cy, p.groundHeight - kGroundHalfThickness));
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, s.groundShape.get());
    info.m_startWorldTransform = pose;
    info.m_friction = 0.5;
    s.ground = std::make_unique<btRigidBody>(info);
    s.world->addRigidBody(s.ground.get());
}

void buildSoftBodyScene(Scene& s, const PeerProblem& p, std::string& notes) {
    s.config = std::make_unique<btSoftBodyRigidBodyCollisionConfiguration>();
    s.dispatcher = std::make_unique<btCollisionDispatcher>(s.config.get());
    s.broadphase = std::make_unique<btDbvtBroadphase>();
    s.constraintSolver = std::make_unique<btSequentialImpulseConstraintSolver>();
    auto world = std::make_unique<btSoftRigidDynamicsWorld>(s.dispatcher.get(), s.broadphase.get(),
                                                            s.constraintSolver.get(), s.config.get());
    const btVector3 g = toBt(p.gravity);
    world->setGravity(g);
    s.worldInfo = &world->getWorldInfo();
    s.worldInfo->m_gravity = g;
    s.worldInfo->m_sparsesdf.Initialize();
    s.world = std::move(world);

    s.body = makeBody(*s.worldInfo, p);
    btSoftBody& sb = *s.body;
    sb.m_materials[0]->m_kLST = 1;  // stiffest links
    sb.m_cfg.piterations = p.solver.softBodyIterations;
    // Rayleigh alpha as a per-step velocity scale: dv/dt = -alpha v over one step.
    sb.m_cfg.kDP = 1 - std::exp(-p.material.rayleighAlpha() * p.dt);
    sb.m_cfg.collisions = btSoftBody::fCollision::SDF_RS;
    if (p.material.rayleighBeta() > 0)
        notes += "Rayleigh beta ignored (btSoftBody has no stiffness-proportional damping). ";
    static_cast<btSoftRigidDynamicsWorld*>(s.world.get())->addSoftBody(s.body.get());
    if (p.groundPlane) addGround(s, p);
}

void buildDeformableScene(Scene& s, PeerModel model, const PeerProblem& p) {
    s.config = std::make_unique<btSoftBodyRigidBodyCollisionConfiguration>();
    s.dispatcher = std::make_unique<btCollisionDispatcher>(s.config.get());
    s.broadphase = std::make_unique<btDbvtBroadphase>();
    s.deformableSolver = std::make_unique<TunedDeformableBodySolver>();
    s.deformableSolver->tune(p.solver);
    auto constraintSolver = std::make_unique<btDeformableMultiBodyConstraintSolver>();
    constraintSolver->setDeformableSolver(s.deformableSolver.get());
    auto world = std::make_unique<btDeformableMultiBodyDynamicsWorld>(
        s.dispatcher.get(), s.broadphase.get(), constraintSolver.get(), s.config.get(),
        s.deformableSolver.get());
    s.constraintSolver = std::move(constraintSolver);
    const btVector3 g = toBt(p.gravity);
    world->setGravity(g);
    s.worldInfo = &world->getWorldInfo();
    s.worldInfo->m_gravity = g;
    // Implicit backward Euler, CG with projection of the fixed nodes (mass preconditioner), no
    // line search; contact settings as in Bullet's VolumetricDeformable demo.
    world->setImplicit(true);
    world->setLineSearch(false);
    world->setUseProjection(true);
    btContactSolverInfo& si = world->getSolverInfo();
    si.m_deformable_erp = 0.3;
    si.m_deformable_maxErrorReduction = 200;
    si.m_leastSquaresResidualThreshold = 1e-3;
    si.m_splitImpulse = true;
    si.m_numIterations = 100;

    s.body = makeBody(*s.worldInfo, p);
    btSoftBody* psb = s.body.get();
    psb->m_cfg.collisions = btSoftBody::fCollision::SDF_RD | btSoftBody::fCollision::SDF_RDN;
    // What btSoftBodyHelpers::CreateFromVtkFile / CreateFromTetGenData do after the tetras.
    btSoftBodyHelpers::generateBoundaryFaces(psb);
    psb->initializeDmInverse();
    // Bullet's helpers resize with a default TetraScratch, whose matrices are uninitialised;
    // start from the rest state instead (updateDeformation overwrites it every step).
    btSoftBody::TetraScratch rest;
    rest.m_F.setIdentity();
    rest.m_trace = 3;
    rest.m_J = 1;
    rest.m_cofF.setIdentity();
    rest.m_corotation.setIdentity();
    psb->m_tetraScratches.resize(psb->m_tetras.size(), rest);
    psb->m_tetraScratchesTn.resize(psb->m_tetras.size(), rest);
    world->addSoftBody(psb);

    const double E = p.material.youngsModulus(), nu = p.material.poissonRatio();
    const double mu = E / (2 * (1 + nu));
    const double lambda = E * nu / ((1 + nu) * (1 - 2 * nu));
    const double alpha = p.material.rayleighAlpha(), beta = p.material.rayleighBeta();
    auto add = [&](std::unique_ptr<btDeformableLagrangianForce> force) {
        world->addForce(psb, force.get());
        s.forces.push_back(std::move(force));
    };
    add(std::make_unique<btDeformableGravityForce>(g));
    if (model == PeerModel::DeformableLinearElasticity) {
        add(std::make_unique<btDeformableLinearElasticityForce>(mu, lambda, alpha, beta));
    } else {
        add(std::make_unique<btDeformableCorotatedForce>(mu, lambda));
        if (alpha > 0 || beta > 0) add(std::make_unique<RayleighDampingForce>(mu, lambda, alpha, beta));
    }
    if (!p.nodeForces.empty()) {
        std::vector<std::pair<int, btVector3>> loads;
        for (const auto& [i, f] : p.nodeForces) loads.emplace_back(i, toBt(f));
        add(std::make_unique<NodalLoadForce>(std::move(loads)));
    }
    s.world = std::move(world);
    if (p.groundPlane) addGround(s, p);
}

}  // namespace

PeerResult runPeer(PeerModel model, const PeerProblem& problem) {
    checkProblem(problem);
    PeerResult result;
    std::string notes;
    Scene scene;
    if (model == PeerModel::SoftBody)
        buildSoftBodyScene(scene, problem, notes);
    else
        buildDeformableScene(scene, model, problem);
    btSoftBody& body = *scene.body;
    result.totalMass = body.getTotalMass();

    const int n = problem.mesh.nodeCount();
    const auto steps = static_cast<int>(std::llround(problem.duration / problem.dt));
    result.times.reserve(steps);
    result.probeTrajectory.reserve(steps);
    std::vector<cga::Vec3> last(problem.mesh.nodes);  // last finite positions
    std::vector<cga::Vec3> probe(problem.probes.size());
    const bool classicLoads = model == PeerModel::SoftBody && !problem.nodeForces.empty();

    // Blow-up bound on the distance from rest: 1000 mesh diagonals, plus twice the distance
    // that gravity and the loads could carry the free mass in time t.
    cga::Vec3 lo = problem.mesh.nodes.front(), hi = lo;
    for (const cga::Vec3& v : problem.mesh.nodes) {
        lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
        hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
    }
    const double diagonal = std::hypot(hi.x - lo.x, hi.y - lo.y, hi.z - lo.z);
    double loads = 0;
    for (const auto& load : problem.nodeForces) loads += toBt(load.second).length();
    const double drive = toBt(problem.gravity).length() + (result.totalMass > 0 ? loads / result.totalMass : 0);

    const auto start = std::chrono::steady_clock::now();
    for (int step = 1; step <= steps; ++step) {
        // btSoftBody::m_f is cleared every step; the deformables get their loads as a force.
        if (classicLoads)
            for (const auto& [i, f] : problem.nodeForces) body.addForce(toBt(f), i);
        const int done = scene.world->stepSimulation(problem.dt, 1, problem.dt);
        if (problem.groundPlane) scene.worldInfo->m_sparsesdf.GarbageCollect();

        const double t = step * problem.dt;
        const double reach = kBlowUpDiagonals * diagonal + drive * t * t;
        int bad = -1;
        for (int i = 0; i < n && bad < 0; ++i) {
            const cga::Vec3 x = toCga(body.m_nodes[i].m_x);
            const cga::Vec3& x0 = problem.mesh.nodes[i];
            if (!finite(x) || std::abs(x.x) > kHugePosition || std::abs(x.y) > kHugePosition ||
                std::abs(x.z) > kHugePosition || std::hypot(x.x - x0.x, x.y - x0.y, x.z - x0.z) > reach)
                bad = i;
        }
        if (done != 1 || bad >= 0) {
            std::ostringstream why;
            why.precision(6);
            if (done != 1)
                why << "Bullet ran " << done << " internal steps instead of 1 at step " << step;
            else
                why << "blew up at step " << step << " (t = " << t << " s): node " << bad
                    << " at (" << body.m_nodes[bad].m_x.x() << ", " << body.m_nodes[bad].m_x.y() << ", "
                    << body.m_nodes[bad].m_x.z() << ")";
            result.ok = false;
            notes = why.str() + ". " + notes;
            break;
        }
        for (int i = 0; i < n; ++i) last[i] = toCga(body.m_nodes[i].m_x);
        for (size_t k = 0; k < probe.size(); ++k) probe[k] = last[problem.probes[k]];
        result.times.push_back(step * problem.dt);
        result.probeTrajectory.push_back(probe);
        result.steps = step;
    }
    result.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    result.finalPositions = std::move(last);
    while (!notes.empty() && notes.back() == ' ') notes.pop_back();
    result.message = notes;
    return result;
}

}  // namespace cgarods::peers
