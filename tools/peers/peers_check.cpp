// peers_check: are the Bullet peers set up right? Runs each peer on a cantilever (1 x 0.1 x 0.1
// m, E = 1e7 Pa, nu = 0.3, rho = 1000 kg/m^3, root face x = 0 pinned, gravity -z) and prints
//  - mass: a free rod pulled by one nodal force; the centre of mass must move as F t^2 / (2 M)
//    whatever the elasticity (checks the lumped masses and the nodal loads);
//  - static: the settled tip deflection (Rayleigh alpha = 2 omega_1) against Euler-Bernoulli
//    w = q L^4 / (8 E I), q = rho g A, I = h^4 / 12, and against a linear static FE solve of the
//    same mesh with the same lumped loads (column "same-mesh FE");
//  - frequency: released from rest, undamped; the tip's frequency against Euler-Bernoulli
//    f1 = 1.8751^2 / (2 pi) sqrt(E I / (rho A L^4)) and against the same release of the same
//    mesh as linear FE (lumped mass, Newmark), measured alike;
//  - ground: a free rod dropped onto the ground plane comes to rest on it.
// Linear tets lock in bending: coarse meshes come out too stiff and refine towards
// Euler-Bernoulli; a correct Bullet set-up matches the same-mesh FE column instead. The
// SoftBody peer has no E or nu: its numbers are whatever Bullet gives.
// Not a test: it prints, it does not assert.
//
// Usage: peers_check [--model NAME]... [--mesh ALONG:ACROSS]... [--dt S] [--duration S]
//                    [--tests mass,ground,static,frequency] [--cg-iterations N] [--cg-tolerance X]
//                    [--newton N] [--softbody-iterations N]
// NAME is softbody, deformable-linear or deformable-corotated; defaults: all three, meshes
// 10:1 20:2 40:4, dt 1e-3, duration 3.
#include <Eigen/Dense>
#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bullet_peers.h"
#include "cgarods_reference/beam.h"
#include "cgarods_reference/nodes.h"

using cgarods::peers::PeerModel;
using cgarods::peers::PeerProblem;
using cgarods::peers::PeerResult;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kLength = 1.0, kSide = 0.1, kE = 1e7, kNu = 0.3, kRho = 1000, kG = 9.81;

struct Mesh {
    int along, across;
};

struct Options {
    std::vector<PeerModel> models;
    std::vector<Mesh> meshes;
    double dt = 1e-3;
    double duration = 3.0;
    std::string tests = "mass,ground,static,frequency";
    cgarods::peers::PeerSolverSettings solver;
};

// The cantilever and its Euler-Bernoulli figures (cgarods_reference/beam.h).
cgarods::reference::Beam beam() {
    cgarods::reference::Beam b;
    b.length = kLength;
    b.width = b.height = kSide;
    b.E = kE;
    b.nu = kNu;
    b.rho = kRho;
    return b;
}
double area() { return beam().area(); }
double staticTip() { return cgarods::reference::eulerBernoulliUniformLoadTipDeflection(beam(), kRho * kG * area()); }
double firstFrequency() {
    return cgarods::reference::eulerBernoulliFirstOmega(beam()) / (2 * kPi);
}

PeerProblem cantilever(const Mesh& m, const Options& o, double duration) {
    PeerProblem p;
    p.mesh = beam().mesh(cgarods::ElementOrder::Linear, m.along, m.across);
    p.material = beam().material();
    p.pinned = cgarods::reference::nodesWhere(p.mesh, cgarods::reference::onPlaneX(0, 1e-12));
    p.probes = cgarods::reference::nodesWhere(p.mesh, cgarods::reference::onPlaneX(kLength, 1e-12));
    p.gravity = {0, 0, -kG};
    p.dt = o.dt;
    p.duration = duration;
    p.solver = o.solver;
    return p;
}

std::vector<double> lumpedMasses(const cgarods::TetMesh& mesh) {
    std::vector<double> mass(mesh.nodeCount(), 0);
    for (int e = 0; e < mesh.elementCount(); ++e) {
        const double quarter = 0.25 * kRho * cgarods::cornerVolume(mesh, e);
        for (int k = 0; k < 4; ++k) mass[mesh.elements[e][k]] += quarter;
    }
    return mass;
}

// Frequency from the upward crossings of z(t) through its mean (linear interpolation).
double crossingFrequency(const std::vector<double>& t, const std::vector<double>& z) {
    if (z.size() < 3) return 0;
    double mean = 0;
    for (double v : z) mean += v;
    mean /= z.size();
    std::vector<double> up;
    for (size_t s = 1; s < z.size(); ++s) {
        const double a = z[s - 1] - mean, b = z[s] - mean;
        if (a < 0 && b >= 0) up.push_back(t[s - 1] + (t[s] - t[s - 1]) * (-a / (b - a)));
    }
    return up.size() >= 2 ? (up.size() - 1) / (up.back() - up.front()) : 0;
}

// The same mesh as small-strain linear FE, with the same lumped masses and loads:
//  - tip: the static solution of K u = f;
//  - frequency: the same release from rest, integrated by Newmark's average-acceleration rule
//    (no numerical damping) at the same dt, through the same crossing counter. A modal
//    frequency would not do: the Kuhn split makes the section's principal axes the diagonals
//    y +- z, so gravity along z excites two close bending modes and the tip's z motion beats.
struct FeReference {
    double tip = 0;        // mean -u_z of the tip nodes, m
    double frequency = 0;  // Hz
};

FeReference linearFe(const PeerProblem& p, double duration) {
    const cgarods::TetMesh& mesh = p.mesh;
    const int n = mesh.nodeCount();
    std::vector<int> dof(3 * n, 0);
    for (int i : p.pinned) dof[3 * i] = dof[3 * i + 1] = dof[3 * i + 2] = -1;
    int free = 0;
    for (int& d : dof)
        if (d == 0) d = free++;
    const double lambda = kE * kNu / ((1 + kNu) * (1 - 2 * kNu)), mu = kE / (2 * (1 + kNu));
    Eigen::Matrix<double, 6, 6> D = Eigen::Matrix<double, 6, 6>::Zero();
    D.topLeftCorner<3, 3>().setConstant(lambda);
    D.topLeftCorner<3, 3>().diagonal().array() += 2 * mu;
    D.bottomRightCorner<3, 3>().diagonal().setConstant(mu);
    std::vector<Eigen::Triplet<double>> triplets;
    for (int e = 0; e < mesh.elementCount(); ++e) {
        const auto& t = mesh.elements[e];
        Eigen::Matrix3d Dm;
        for (int c = 0; c < 3; ++c) {
            const cga::Vec3 &a = mesh.nodes[t[c + 1]], &o = mesh.nodes[t[0]];
            Dm.col(c) << a.x - o.x, a.y - o.y, a.z - o.z;
        }
        const double V = Dm.determinant() / 6;
        const Eigen::Matrix3d Dinv = Dm.inverse();
        Eigen::Matrix<double, 4, 3> grad;  // shape-function gradients, one row per corner
        grad.bottomRows<3>() = Dinv;
        grad.row(0) = -Dinv.colwise().sum();
        Eigen::Matrix<double, 6, 12> B = Eigen::Matrix<double, 6, 12>::Zero();
        for (int k = 0; k < 4; ++k) {
            const double gx = grad(k, 0), gy = grad(k, 1), gz = grad(k, 2);
            B(0, 3 * k) = gx, B(1, 3 * k + 1) = gy, B(2, 3 * k + 2) = gz;
            B(3, 3 * k) = gy, B(3, 3 * k + 1) = gx;
            B(4, 3 * k + 1) = gz, B(4, 3 * k + 2) = gy;
            B(5, 3 * k) = gz, B(5, 3 * k + 2) = gx;
        }
        const Eigen::Matrix<double, 12, 12> Ke = V * B.transpose() * D * B;
        for (int a = 0; a < 12; ++a)
            for (int b = 0; b < 12; ++b) {
                const int ra = dof[3 * t[a / 3] + a % 3], rb = dof[3 * t[b / 3] + b % 3];
                if (ra >= 0 && rb >= 0) triplets.emplace_back(ra, rb, Ke(a, b));
            }
    }
    Eigen::SparseMatrix<double> K(free, free);
    K.setFromTriplets(triplets.begin(), triplets.end());
    const std::vector<double> mass = lumpedMasses(mesh);
    Eigen::VectorXd f = Eigen::VectorXd::Zero(free), M = Eigen::VectorXd::Zero(free);
    for (int i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c)
            if (dof[3 * i + c] >= 0) {
                M[dof[3 * i + c]] = mass[i];
                if (c == 2) f[dof[3 * i + c]] = -kG * mass[i];
            }
    auto tip = [&](const Eigen::VectorXd& u) {
        double z = 0;
        for (int i : p.probes) z += u[dof[3 * i + 2]];
        return z / p.probes.size();
    };
    FeReference r;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> statics(K);
    r.tip = -tip(statics.solve(f));
    if (duration <= 0) return r;

    const double dt = p.dt, c0 = 4 / (dt * dt);
    Eigen::SparseMatrix<double> Keff = K;
    for (int k = 0; k < free; ++k) Keff.coeffRef(k, k) += c0 * M[k];
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> dynamics(Keff);
    Eigen::VectorXd u = Eigen::VectorXd::Zero(free), v = u, a = f.cwiseQuotient(M);
    const auto steps = static_cast<int>(std::llround(duration / dt));
    std::vector<double> t, z;
    for (int s = 1; s <= steps; ++s) {
        const Eigen::VectorXd next = dynamics.solve(f + M.cwiseProduct(c0 * u + (4 / dt) * v + a));
        const Eigen::VectorXd an = c0 * (next - u) - (4 / dt) * v - a;
        v += 0.5 * dt * (a + an);
        a = an;
        u = next;
        t.push_back(s * dt);
        z.push_back(tip(u));
    }
    r.frequency = crossingFrequency(t, z);
    return r;
}

// Mean z displacement of the probes (the tip face) at step s.
double tipZ(const PeerProblem& p, const PeerResult& r, size_t s) {
    double sum = 0;
    for (size_t k = 0; k < p.probes.size(); ++k) sum += r.probeTrajectory[s][k].z - p.mesh.nodes[p.probes[k]].z;
    return sum / p.probes.size();
}

const char* status(const PeerResult& r) { return r.ok ? "ok" : r.message.c_str(); }

void header(const char* test, const char* value) {
    std::printf("\n== %s\n%-21s %-6s %5s %5s  %11s %9s %8s %11s %8s %9s\n", test, "model", "mesh", "nodes",
                "tets", value, "E-B", "/E-B", "same-mesh FE", "/FE", "wall/sim");
}

void row(PeerModel model, const Mesh& m, const PeerProblem& p, double value, double euler, double fe,
         const PeerResult& r) {
    const double simulated = r.steps * p.dt;
    std::printf("%-21s %2dx%-3d %5d %5d  %11.5g %9.5g %8.4f %11.5g %8.4f %9.4g  %s\n",
                cgarods::peers::name(model), m.along, m.across, p.mesh.nodeCount(), p.mesh.elementCount(),
                value, euler, value / euler, fe, value / fe, simulated > 0 ? r.wallSeconds / simulated : 0.0,
                status(r));
    std::fflush(stdout);
}

// A free rod (no pins, no gravity) pulled along +y at one tip node by 1 N for 0.05 s. The centre
// of mass moves as backward Euler moves it: y_n = a dt^2 n (n + 1) / 2 with a = F / M.
void massCheck(PeerModel model, const Mesh& m, const Options& o) {
    PeerProblem p = cantilever(m, o, 0.05);
    p.pinned.clear();
    p.gravity = {0, 0, 0};
    p.nodeForces = {{p.probes.front(), {0, 1.0, 0}}};
    const PeerResult r = cgarods::peers::runPeer(model, p);
    const std::vector<double> mass = lumpedMasses(p.mesh);
    double total = 0, y = 0;
    for (int i = 0; i < p.mesh.nodeCount(); ++i) {
        total += mass[i];
        y += mass[i] * (r.finalPositions[i].y - p.mesh.nodes[i].y);
    }
    y /= total;
    const double n = r.steps;
    const double expected = (1.0 / total) * o.dt * o.dt * n * (n + 1) / 2;
    std::printf("%-21s %2dx%-3d Bullet mass %.6g kg (rho V = %.6g)  com dy %.6g m (expected %.6g, ratio %.6f)  %s\n",
                cgarods::peers::name(model), m.along, m.across, r.totalMass, kRho * kLength * area(), y, expected,
                y / expected, status(r));
}

void staticCheck(PeerModel model, const Mesh& m, const Options& o, const FeReference& fe) {
    PeerProblem p = cantilever(m, o, o.duration);
    p.material.setRayleighDamping(2 * 2 * kPi * firstFrequency(), 0);
    const PeerResult r = cgarods::peers::runPeer(model, p);
    double w = 0, drift = 0;
    if (r.steps > 0) {
        const size_t end = r.steps - 1;
        w = -tipZ(p, r, end);
        // How far from settled: the tip's change over the last 0.5 s.
        const auto back = static_cast<size_t>(std::llround(0.5 / o.dt));
        if (end >= back) drift = std::abs(tipZ(p, r, end) - tipZ(p, r, end - back));
    }
    row(model, m, p, w, staticTip(), fe.tip, r);
    if (r.ok && drift > 1e-3 * std::abs(w))
        std::printf("%40s not settled: the tip moved %.3g m in the last 0.5 s\n", "", drift);
}

void frequencyCheck(PeerModel model, const Mesh& m, const Options& o, const FeReference& fe) {
    PeerProblem p = cantilever(m, o, o.duration);
    const PeerResult r = cgarods::peers::runPeer(model, p);
    std::vector<double> z;
    for (int s = 0; s < r.steps; ++s) z.push_back(tipZ(p, r, s));
    row(model, m, p, crossingFrequency(r.times, z), firstFrequency(), fe.frequency, r);
}

// A free rod dropped from 5 cm onto the ground (z = -0.1, the rod's underside at -0.05): after
// 1 s it must rest on it, its lowest node within the 1 mm collision margin above the plane.
void groundCheck(PeerModel model, const Mesh& m, const Options& o) {
    PeerProblem p = cantilever(m, o, 1.0);
    p.pinned.clear();
    p.groundPlane = true;
    p.groundHeight = -0.1;
    p.material.setRayleighDamping(20, 0);
    const PeerResult r = cgarods::peers::runPeer(model, p);
    double lowest = 1e300, mean = 0;
    for (const cga::Vec3& x : r.finalPositions) {
        lowest = std::min(lowest, x.z);
        mean += x.z;
    }
    mean /= r.finalPositions.size();
    std::printf("%-21s %2dx%-3d lowest node z %.6g m (ground %.6g), mean z %.6g m (resting: %.6g)  %s\n",
                cgarods::peers::name(model), m.along, m.across, lowest, p.groundHeight, mean,
                p.groundHeight + kSide / 2, status(r));
}

PeerModel parseModel(const char* s) {
    for (PeerModel m : {PeerModel::SoftBody, PeerModel::DeformableLinearElasticity, PeerModel::DeformableCorotated})
        if (std::strcmp(s, cgarods::peers::name(m)) == 0) return m;
    std::fprintf(stderr, "peers_check: unknown model '%s'\n", s);
    std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        const bool more = i + 1 < argc;
        const char* a = argv[i];
        if (!std::strcmp(a, "--model") && more) {
            o.models.push_back(parseModel(argv[++i]));
        } else if (!std::strcmp(a, "--mesh") && more) {
            Mesh m{};
            if (std::sscanf(argv[++i], "%d:%d", &m.along, &m.across) != 2) {
                std::fprintf(stderr, "peers_check: --mesh wants ALONG:ACROSS\n");
                return 2;
            }
            o.meshes.push_back(m);
        } else if (!std::strcmp(a, "--dt") && more) {
            o.dt = std::atof(argv[++i]);
        } else if (!std::strcmp(a, "--duration") && more) {
            o.duration = std::atof(argv[++i]);
        } else if (!std::strcmp(a, "--tests") && more) {
            o.tests = argv[++i];
        } else if (!std::strcmp(a, "--cg-iterations") && more) {
            o.solver.cgMaxIterations = std::atoi(argv[++i]);
        } else if (!std::strcmp(a, "--cg-tolerance") && more) {
            o.solver.cgTolerance = std::atof(argv[++i]);
        } else if (!std::strcmp(a, "--newton") && more) {
            o.solver.newtonIterations = std::atoi(argv[++i]);
        } else if (!std::strcmp(a, "--softbody-iterations") && more) {
            o.solver.softBodyIterations = std::atoi(argv[++i]);
        } else {
            std::fprintf(stderr, "peers_check: bad argument '%s' (see the comment at the top of peers_check.cpp)\n", a);
            return 2;
        }
    }
    if (o.models.empty())
        o.models = {PeerModel::SoftBody, PeerModel::DeformableLinearElasticity, PeerModel::DeformableCorotated};
    if (o.meshes.empty()) o.meshes = {{10, 1}, {20, 2}, {40, 4}};

    std::printf("cantilever %g x %g x %g m, E = %g Pa, nu = %g, rho = %g kg/m^3, g = %g m/s^2, dt = %g s, %g s\n",
                kLength, kSide, kSide, kE, kNu, kRho, kG, o.dt, o.duration);
    std::printf("Euler-Bernoulli: static tip deflection %.6g m, f1 = %.6g Hz\n", staticTip(), firstFrequency());
    std::vector<FeReference> fe;
    const bool frequency = o.tests.find("frequency") != std::string::npos;
    for (const Mesh& m : o.meshes) fe.push_back(linearFe(cantilever(m, o, 0), frequency ? o.duration : 0));

    if (o.tests.find("mass") != std::string::npos) {
        std::printf("\n== mass and nodal load (free rod, 1 N on one tip node, 0.05 s)\n");
        for (PeerModel model : o.models) massCheck(model, o.meshes.front(), o);
    }
    if (o.tests.find("ground") != std::string::npos) {
        std::printf("\n== ground contact (free rod dropped 5 cm, 1 s)\n");
        for (PeerModel model : o.models) groundCheck(model, o.meshes.front(), o);
    }
    if (o.tests.find("static") != std::string::npos) {
        header("static tip deflection, m (Rayleigh alpha = 2 omega_1)", "tip w");
        for (PeerModel model : o.models)
            for (size_t k = 0; k < o.meshes.size(); ++k) staticCheck(model, o.meshes[k], o, fe[k]);
    }
    if (frequency) {
        header("first frequency, Hz (undamped, released from rest)", "f1");
        for (PeerModel model : o.models)
            for (size_t k = 0; k < o.meshes.size(); ++k) frequencyCheck(model, o.meshes[k], o, fe[k]);
    }
    return 0;
}
