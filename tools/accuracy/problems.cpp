// The accuracy sweep's problems (see problems.h).
#include "problems.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include "cgarods_reference/elastica.h"
#include "cgarods_reference/face_load.h"
#include "cgarods_reference/nodes.h"

namespace cgarods::accuracy {

using reference::Beam;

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
    static const double w = reference::timoshenkoFirstOmega(beam());
    return w;
}

Setup setup(Problem p, const MeshChoice& m) {
    const Beam& b = beam();
    RodMeshSettings ms;
    Setup s;
    s.mesh = b.mesh(m.order, m.along, m.across);
    s.root = reference::nodesWhere(s.mesh, reference::atRoot());
    s.tip = reference::nodesWhere(s.mesh, reference::atTip(b.length));
    switch (p) {
    case Problem::Static: {
        const double P = 0.01 * b.length / reference::timoshenkoTipDeflection(b, 1.0);
        s.loads = reference::tipFaceForces(s.mesh, b.length, {0, 0, -P});
        s.alpha = 2 * firstOmega();
        break;
    }
    case Problem::Frequency: {
        // A uniform load that sags the tip by 1% of L (Timoshenko), as a weaker gravity: real
        // gravity would bend this soft beam by 59% of its length, far outside linear vibration.
        const double q = 0.01 * b.length / reference::timoshenkoUniformLoadTipDeflection(b, 1.0);
        s.gravity = {0, 0, -q / (b.rho * b.area())};
        break;
    }
    case Problem::Elastica:
        s.loads = reference::tipFaceForces(s.mesh, b.length, {0, 0, -kElasticaK * b.E * b.inertia() / (b.length * b.length)});
        s.alpha = 2 * firstOmega();
        break;
    case Problem::Rest:
        for (cga::Vec3& x : s.mesh.nodes) x.z += 0.5 * b.height;  // lying on z = 0
        s.root.clear();
        s.gravity = {0, 0, -kGravity};
        s.alpha = 2;
        s.ground = true;
        break;
    }
    return s;
}

using reference::meanPosition;

// A problem's error from the final state (and, for the frequency, the tip's history).
struct Reader {
    Problem problem;
    const Setup& setup;
    std::vector<double> times, tipZ;  // frequency only

    void record(double t, const std::vector<cga::Vec3>& x) {
        if (problem != Problem::Frequency) return;
        times.push_back(t);
        tipZ.push_back(meanPosition(x, setup.tip).z);
    }

    // Frequency: the amplitude lost a period, 1 - A2 / A1, A1 and A2 the first mode's amplitude
    // in the first and the second period: the tip's deviation from its period's mean projected
    // on cos and sin of omega_1 t over the period. (Troughs read higher modes too: 1.5-2% "lost"
    // by the undamped explicit integrators.)
    double decay() const {
        if (problem != Problem::Frequency) return NAN;
        const double omega = firstOmega(), period = 2 * M_PI / omega;
        double amplitude[2] = {0, 0};
        for (int p = 0; p < 2; ++p) {
            // The samples' intervals inside period p, midpoint rule.
            auto each = [&](const auto& f) {
                for (size_t k = 1; k < times.size(); ++k)
                    if (times[k - 1] >= p * period && times[k] <= (p + 1) * period)
                        f(0.5 * (times[k - 1] + times[k]), 0.5 * (tipZ[k - 1] + tipZ[k]), times[k] - times[k - 1]);
            };
            double sum = 0, span = 0, c = 0, s = 0;
            each([&](double, double z, double dt) { sum += z * dt, span += dt; });
            if (!(span > 0.9 * period)) return NAN;
            const double mean = sum / span;
            each([&](double t, double z, double dt) {
                c += (z - mean) * std::cos(omega * t) * dt;
                s += (z - mean) * std::sin(omega * t) * dt;
            });
            amplitude[p] = std::hypot(c, s);
        }
        return amplitude[0] > 0 ? 1 - amplitude[1] / amplitude[0] : NAN;
    }

    // Relative error, or NaN when it cannot be read (then the message says why).
    double error(const std::vector<cga::Vec3>& x, std::string& why) const {
        const Beam& b = beam();
        switch (problem) {
        case Problem::Static: {
            const double want = 0.01 * b.length;
            return std::abs(-meanPosition(x, setup.tip).z - want) / want;
        }
        case Problem::Elastica: {
            static const reference::ElasticaTip e = reference::elasticaTip(kElasticaK);
            const cga::Vec3 tip = meanPosition(x, setup.tip);
            const double h = b.length - tip.x, v = -tip.z;
            return std::hypot(h - e.horizontal * b.length, v - e.vertical * b.length) /
                   (b.length * std::hypot(e.horizontal, e.vertical));
        }
        case Problem::Rest: {
            std::vector<int> all(x.size());
            for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
            const cga::Vec3 c = meanPosition(x, all), c0 = meanPosition(setup.mesh.nodes, all);
            return (std::abs(c.z - 0.5 * b.height) + std::hypot(c.x - c0.x, c.y - c0.y)) / b.height;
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

// o.steps steps of o.dt, each by step() (empty, or why it failed), the positions recorded for
// the reader; the stepping's wall time per simulated second (T), then the reading.
template <class Step, class Positions>
void timedRun(Outcome& o, Reader& reader, double T, Step step, Positions positions) {
    reader.record(0, positions());
    const auto start = Clock::now();
    for (long k = 0; k < o.steps; ++k) {
        const std::string why = step();
        if (!why.empty()) {
            o.ok = false;
            o.message = why;
            break;
        }
        reader.record(static_cast<double>(k + 1) * o.dt, positions());
    }
    o.wallPerSecond = std::chrono::duration<double>(Clock::now() - start).count() / T;
    if (o.ok) {
        o.error = reader.error(positions(), o.message);
        o.ok = std::isfinite(o.error);
        o.decay = reader.decay();
    }
}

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
        std::snprintf(s, sizeof s, "%s%s dt %.3g ms, warping %s", integrator, c.scheme == ImplicitScheme::BDF2 ? " BDF2" : "",
                      1e3 * c.dt, warping);
    else
        std::snprintf(s, sizeof s, "%s %.2g dt_crit, warping %s", integrator, c.dtFactor, warping);
    return s;
}

const Beam& beam() {
    static const Beam b = [] {
        Beam c;
        c.width = c.height = 0.05;
        c.nu = 0;
        return c;
    }();
    return b;
}

Outcome runRod(Problem p, const MeshChoice& m, const RodChoice& choice) {
    const Setup s = setup(p, m);
    Material material;
    material.setYoungsModulus(beam().E).setPoissonRatio(beam().nu).setDensity(beam().rho).setRayleighDamping(s.alpha, 0);
    auto settings = std::make_shared<RodSettings>(s.mesh, material, choice.integrator, choice.warping);
    Rod rod(settings);
    ImplicitSettings implicit = rod.implicitSettings();
    implicit.scheme = choice.scheme;
    rod.setImplicitSettings(implicit);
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
    timedRun(o, reader, T, [&] {
        const StepReport r = rod.step(o.dt);
        return r.ok ? std::string() : r.message;
    }, [&] { return rod.positions(); });
    return o;
}

std::string describe(const CosseratChoice& c) {
    const char* integrator = c.integrator == CosseratIntegrator::Implicit ? "implicit"
                             : c.integrator == CosseratIntegrator::Verlet ? "Verlet IC"
                                                                          : "explicit IC";
    char s[96];
    if (c.dtFactor > 0)
        std::snprintf(s, sizeof s, "%s %.2g dt_crit", integrator, c.dtFactor);
    else
        std::snprintf(s, sizeof s, "%s dt %.3g ms", integrator, 1e3 * c.dt);
    return s;
}

Outcome runCosserat(Problem p, const CosseratChoice& choice) {
    Outcome o;
    if (p == Problem::Rest) {
        o.ok = false;
        o.message = "the Cosserat rod has no contact yet";
        return o;
    }
    const Beam& b = beam();
    // The tet mesh's set-up gives the loads (summed onto the tip node), gravity and damping.
    const Setup tet = setup(p, {ElementOrder::Linear, 1, 1});
    CosseratSettings settings = b.cosserat(choice.segments);
    settings.material.setRayleighDamping(tet.alpha, 0);
    CosseratRod rod(settings);
    rod.clamp(0);
    rod.setGravity(tet.gravity);
    cga::Vec3 load{0, 0, 0};
    for (const auto& nodeForce : tet.loads) load = load + nodeForce.second;
    rod.setNodeLoad(rod.nodeCount() - 1, load, {0, 0, 0});
    Setup s;
    s.mesh.nodes = rod.positions();
    s.root = {0};
    s.tip = {rod.nodeCount() - 1};
    o.nodes = rod.nodeCount();
    const double T = duration(p);
    const double dt = choice.dtFactor > 0 ? choice.dtFactor * rod.maxStableTimeStep() : choice.dt;
    o.steps = std::lround(std::ceil(T / dt));
    o.dt = T / static_cast<double>(o.steps);
    Reader reader{p, s, {}, {}};
    timedRun(o, reader, T, [&] {
        try {
            rod.step(o.dt, choice.integrator);
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string();
    }, [&] { return rod.positions(); });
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
    o.decay = reader.decay();
    return o;
}

}  // namespace cgarods::accuracy
