// The accuracy sweep's problems (see problems.h).
#include "problems.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

namespace cgarods::accuracy {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kElasticaK = 10;
constexpr double kGravity = 9.81;

// What every run of a problem shares: the mesh, its loads and how the result is read.
struct Setup {
    TetMesh mesh;
    std::vector<int> root, tip;
    std::vector<std::pair<int, cga::Vec3>> loads;  // dead nodal forces, N
    cga::Vec3 gravity{0, 0, 0};
    double alpha = 0;  // mass damping, 1/s
    bool ground = false;
};

double firstOmega() {
    static const double w = timoshenkoFirstFrequency(beam());
    return w;
}

// Consistent nodal forces of a total force F spread evenly over the tip face (x = L).
std::vector<std::pair<int, cga::Vec3>> tipFaceForces(const TetMesh& mesh, const cga::Vec3& F) {
    const double L = beam().L;
    std::vector<std::pair<int, double>> shares;
    double area = 0;
    for (const FaceNodes& face : boundaryFaces(mesh)) {
        bool on = true;
        for (int k = 0; k < 3; ++k) on = on && mesh.nodes[static_cast<size_t>(face[static_cast<size_t>(k)])].x > L - 1e-9;
        if (!on) continue;
        const cga::Vec3 &a = mesh.nodes[static_cast<size_t>(face[0])], &b = mesh.nodes[static_cast<size_t>(face[1])],
                        &c = mesh.nodes[static_cast<size_t>(face[2])];
        const double A = 0.5 * cga::norm(cga::cross(b - a, c - a));
        area += A;
        // Linear triangle: a third at each corner; quadratic (6-node) triangle: a third at each
        // midside node and none at the corners (its consistent load).
        for (int k = 0; k < 3; ++k)
            shares.emplace_back(face[static_cast<size_t>(mesh.order == ElementOrder::Quadratic ? 3 + k : k)], A / 3);
    }
    std::vector<double> w(static_cast<size_t>(mesh.nodeCount()), 0.0);
    for (const auto& [node, A] : shares) w[static_cast<size_t>(node)] += A / area;
    std::vector<std::pair<int, cga::Vec3>> out;
    for (int i = 0; i < mesh.nodeCount(); ++i)
        if (w[static_cast<size_t>(i)] > 0) out.emplace_back(i, w[static_cast<size_t>(i)] * F);
    return out;
}

Setup setup(Problem p, const MeshChoice& m) {
    const Beam& b = beam();
    RodMeshSettings ms;
    ms.length = b.L;
    ms.width = ms.height = b.h;
    ms.cellsAlong = m.along;
    ms.cellsAcross = m.across;
    ms.order = m.order;
    Setup s;
    s.mesh = generateRod(ms);
    for (int i = 0; i < s.mesh.nodeCount(); ++i) {
        const double x = s.mesh.nodes[static_cast<size_t>(i)].x;
        if (x < 1e-9) s.root.push_back(i);
        if (x > b.L - 1e-9) s.tip.push_back(i);
    }
    switch (p) {
    case Problem::Static: {
        const double P = 0.01 * b.L / timoshenkoTipDeflection(b, 1.0);
        s.loads = tipFaceForces(s.mesh, {0, 0, -P});
        s.alpha = 2 * firstOmega();
        break;
    }
    case Problem::Frequency: {
        // A uniform load that sags the tip by 1% of L (Timoshenko), as a weaker gravity: real
        // gravity would bend this soft beam by 59% of its length, far outside linear vibration.
        const double q = 0.01 * b.L / (std::pow(b.L, 4) / (8 * b.E * b.inertia()) +
                                       b.L * b.L / (2 * b.shearCoefficient() * b.shearModulus() * b.area()));
        s.gravity = {0, 0, -q / (b.rho * b.area())};
        break;
    }
    case Problem::Elastica:
        s.loads = tipFaceForces(s.mesh, {0, 0, -kElasticaK * b.E * b.inertia() / (b.L * b.L)});
        s.alpha = 2 * firstOmega();
        break;
    case Problem::Rest:
        for (cga::Vec3& x : s.mesh.nodes) x.z += 0.5 * b.h;  // lying on z = 0
        s.root.clear();
        s.gravity = {0, 0, -kGravity};
        s.alpha = 2;
        s.ground = true;
        break;
    }
    return s;
}

// The mean of some nodes' positions.
cga::Vec3 mean(const std::vector<cga::Vec3>& x, const std::vector<int>& nodes) {
    cga::Vec3 m{0, 0, 0};
    for (int i : nodes) m = m + x[static_cast<size_t>(i)];
    return (1.0 / static_cast<double>(nodes.size())) * m;
}

// A problem's error from the final state (and, for the frequency, the tip's history).
struct Reader {
    Problem problem;
    const Setup& setup;
    std::vector<double> times, tipZ;  // frequency only

    void record(double t, const std::vector<cga::Vec3>& x) {
        if (problem != Problem::Frequency) return;
        times.push_back(t);
        tipZ.push_back(mean(x, setup.tip).z);
    }

    // Relative error, or NaN when it cannot be read (then the message says why).
    double error(const std::vector<cga::Vec3>& x, std::string& why) const {
        const Beam& b = beam();
        switch (problem) {
        case Problem::Static: {
            const double want = 0.01 * b.L;
            return std::abs(-mean(x, setup.tip).z - want) / want;
        }
        case Problem::Elastica: {
            static const Elastica e = elasticaTip(kElasticaK);
            const cga::Vec3 tip = mean(x, setup.tip);
            const double h = b.L - tip.x, v = -tip.z;
            return std::hypot(h - e.horizontal * b.L, v - e.vertical * b.L) / (b.L * std::hypot(e.horizontal, e.vertical));
        }
        case Problem::Rest: {
            std::vector<int> all(x.size());
            for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
            const cga::Vec3 c = mean(x, all), c0 = mean(setup.mesh.nodes, all);
            return (std::abs(c.z - 0.5 * b.h) + std::hypot(c.x - c0.x, c.y - c0.y)) / b.h;
        }
        case Problem::Frequency: {
            if (tipZ.size() < 3) break;
            const auto [lo, hi] = std::minmax_element(tipZ.begin(), tipZ.end());
            const double mid = 0.5 * (*lo + *hi);
            std::vector<double> crossings;
            for (size_t k = 1; k < tipZ.size(); ++k) {
                const double a = tipZ[k - 1] - mid, c = tipZ[k] - mid;
                if ((a < 0) != (c < 0)) crossings.push_back(times[k - 1] + (times[k] - times[k - 1]) * a / (a - c));
            }
            if (crossings.size() < 3) {
                why = "fewer than 3 mid-level crossings";
                return NAN;
            }
            const double halfPeriod = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
            const double omega = M_PI / halfPeriod;
            return std::abs(omega - firstOmega()) / firstOmega();
        }
        }
        why = "no reading";
        return NAN;
    }
};

}  // namespace

const char* name(Problem p) {
    switch (p) {
    case Problem::Static: return "static";
    case Problem::Frequency: return "frequency";
    case Problem::Elastica: return "elastica";
    case Problem::Rest: return "rest";
    }
    return "?";
}

double duration(Problem p) {
    switch (p) {
    case Problem::Static: return 3.0;
    case Problem::Frequency: return 2.25 * 2 * M_PI / firstOmega();
    case Problem::Elastica: return 4.0;
    case Problem::Rest: return 1.0;
    }
    return 0;
}

std::string describe(const MeshChoice& m) {
    char s[64];
    std::snprintf(s, sizeof s, "%s %dx%dx%d", m.order == ElementOrder::Linear ? "linear" : "quadratic", m.along, m.across, m.across);
    return s;
}

std::string describe(const RodChoice& c) {
    const char* integrator = c.integrator == Integrator::ExplicitIC ? "explicit IC" : c.integrator == Integrator::VerletIC ? "Verlet IC" : "implicit";
    const char* warping = c.warping == Warping::None ? "none" : c.warping == Warping::PerVertex ? "per vertex" : "per element";
    char s[96];
    if (c.integrator == Integrator::Implicit)
        std::snprintf(s, sizeof s, "%s dt %.3g ms, warping %s", integrator, 1e3 * c.dt, warping);
    else
        std::snprintf(s, sizeof s, "%s %.2g dt_crit, warping %s", integrator, c.dtFactor, warping);
    return s;
}

const Beam& beam() {
    static const Beam b;
    return b;
}

Outcome runRod(Problem p, const MeshChoice& m, const RodChoice& choice) {
    const Setup s = setup(p, m);
    Material material;
    material.setYoungsModulus(beam().E).setPoissonRatio(beam().nu).setDensity(beam().rho).setRayleighDamping(s.alpha, 0);
    auto settings = std::make_shared<RodSettings>(s.mesh, material, choice.integrator, choice.warping);
    Rod rod(settings);
    if (!s.root.empty()) rod.pin(s.root);
    rod.setGravity(s.gravity);
    for (const auto& [node, F] : s.loads) rod.setExternalWrench(node, cga::wrench({0, 0, 0}, F));
    if (s.ground) rod.addPlane(cga::plane({0, 0, 1}, 0.0));
    Outcome o;
    o.nodes = rod.nodeCount();
    const double stable = rod.maxStableTimeStep(s.ground);
    o.dt = choice.integrator == Integrator::Implicit ? std::min(choice.dt, 0.9 * stable) : choice.dtFactor * stable;
    const double T = duration(p);
    o.steps = std::lround(std::ceil(T / o.dt));
    o.dt = T / static_cast<double>(o.steps);
    Reader reader{p, s, {}, {}};
    reader.record(0, rod.positions());
    const auto start = Clock::now();
    for (long k = 0; k < o.steps; ++k) {
        const StepReport r = rod.step(o.dt);
        if (!r.ok) {
            o.ok = false;
            o.message = r.message;
            break;
        }
        reader.record(static_cast<double>(k + 1) * o.dt, rod.positions());
    }
    o.wallPerSecond = std::chrono::duration<double>(Clock::now() - start).count() / T;
    if (o.ok) {
        o.error = reader.error(rod.positions(), o.message);
        o.ok = std::isfinite(o.error);
    }
    return o;
}

Outcome runPeer(Problem p, const MeshChoice& m, peers::PeerModel model, double dt) {
    if (m.order != ElementOrder::Linear) throw std::invalid_argument("runPeer: Bullet's deformables have linear tetrahedra only");
    const Setup s = setup(p, m);
    peers::PeerProblem q;
    q.mesh = s.mesh;
    q.material.setYoungsModulus(beam().E).setPoissonRatio(beam().nu).setDensity(beam().rho).setRayleighDamping(s.alpha, 0);
    q.pinned = s.root;
    q.gravity = s.gravity;
    q.nodeForces = s.loads;
    q.groundPlane = s.ground;
    q.groundHeight = 0;
    q.dt = dt;
    q.duration = duration(p);
    if (p == Problem::Frequency) q.probes = s.tip;
    const peers::PeerResult r = peers::runPeer(model, q);
    Outcome o;
    o.nodes = s.mesh.nodeCount();
    o.dt = dt;
    o.steps = r.steps;
    o.wallPerSecond = r.wallSeconds / q.duration;
    if (!r.ok) {
        o.ok = false;
        o.message = r.message;
        return o;
    }
    Reader reader{p, s, {}, {}};
    if (p == Problem::Frequency) {
        // The probes are the tip nodes, in order: their mean is the tip's position.
        std::vector<cga::Vec3> x(s.mesh.nodes);
        reader.record(0, x);
        for (size_t k = 0; k < r.probeTrajectory.size(); ++k) {
            for (size_t j = 0; j < s.tip.size(); ++j) x[static_cast<size_t>(s.tip[j])] = r.probeTrajectory[k][j];
            reader.record(r.times[k], x);
        }
    }
    o.error = reader.error(r.finalPositions, o.message);
    o.ok = std::isfinite(o.error);
    return o;
}

}  // namespace cgarods::accuracy
