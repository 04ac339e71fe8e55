// Reference solutions (see references.h).
#include "references.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace cgarods::accuracy {

double timoshenkoTipDeflection(const Beam& b, double P) {
    return P * b.L * b.L * b.L / (3 * b.E * b.inertia()) + P * b.L / (b.shearCoefficient() * b.shearModulus() * b.area());
}

double timoshenkoFirstFrequency(const Beam& b) {
    // Degrees of freedom per node: deflection w and section rotation phi; node 0 clamped.
    const int elements = 2000, nodes = elements + 1, n = 2 * (nodes - 1);
    const double le = b.L / elements, EI = b.E * b.inertia(), kGA = b.shearCoefficient() * b.shearModulus() * b.area();
    const double rhoA = b.rho * b.area(), rhoI = b.rho * b.inertia();
    std::vector<Eigen::Triplet<double>> kt, mt;
    for (int e = 0; e < elements; ++e) {
        // Bending: EI/le [phi1 phi2] [[1,-1],[-1,1]]; shear, one-point (midpoint) rule on
        // gamma = (w2 - w1)/le - (phi1 + phi2)/2; consistent masses rhoA (w) and rhoI (phi).
        const int dof[4] = {2 * e - 2, 2 * e - 1, 2 * e, 2 * e + 1};  // w1 phi1 w2 phi2 (node e-1 base)
        const double B[4] = {-1 / le, -0.5, 1 / le, -0.5};
        double K[4][4] = {}, M[4][4] = {};
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) K[i][j] = kGA * le * B[i] * B[j];
        K[1][1] += EI / le, K[3][3] += EI / le, K[1][3] -= EI / le, K[3][1] -= EI / le;
        const double mw = rhoA * le / 6, mp = rhoI * le / 6;
        M[0][0] = M[2][2] = 2 * mw, M[0][2] = M[2][0] = mw;
        M[1][1] = M[3][3] = 2 * mp, M[1][3] = M[3][1] = mp;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) {
                if (dof[i] < 0 || dof[j] < 0) continue;  // the clamped node
                kt.emplace_back(dof[i], dof[j], K[i][j]);
                if (M[i][j] != 0) mt.emplace_back(dof[i], dof[j], M[i][j]);
            }
    }
    Eigen::SparseMatrix<double> K(n, n), M(n, n);
    K.setFromTriplets(kt.begin(), kt.end());
    M.setFromTriplets(mt.begin(), mt.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(K);
    if (solver.info() != Eigen::Success) throw std::runtime_error("timoshenkoFirstFrequency: factorisation failed");
    Eigen::VectorXd x = Eigen::VectorXd::Ones(n);
    double lambda = 0;
    for (int it = 0; it < 500; ++it) {
        Eigen::VectorXd y = solver.solve(M * x);
        const double next = x.dot(M * x) / y.dot(M * x);  // Rayleigh quotient estimate of omega^2
        x = y / std::sqrt(y.dot(M * y));
        if (it > 10 && std::abs(next - lambda) < 1e-14 * next) {
            lambda = next;
            break;
        }
        lambda = next;
    }
    return std::sqrt(x.dot(K * x) / x.dot(M * x));
}

namespace {

// Integrates theta'' = -k cos(theta), theta(0) = 0, theta'(0) = c over s in [0, 1]; returns
// theta'(1) and the tip (x, y) = integral of (cos, sin) theta.
struct Shot {
    double endCurvature, x, y;
};

Shot shoot(double k, double c) {
    const int steps = 20000;
    const double ds = 1.0 / steps;
    double th = 0, om = c, x = 0, y = 0;
    auto f = [k](double t, double o, double& dt, double& dom) {
        dt = o;
        dom = -k * std::cos(t);
    };
    for (int i = 0; i < steps; ++i) {
        double a1, b1, a2, b2, a3, b3, a4, b4;
        f(th, om, a1, b1);
        f(th + 0.5 * ds * a1, om + 0.5 * ds * b1, a2, b2);
        f(th + 0.5 * ds * a2, om + 0.5 * ds * b2, a3, b3);
        f(th + ds * a3, om + ds * b3, a4, b4);
        const double t0 = th, t1 = th + 0.5 * ds * (a1 + a2) / 2, t2 = th + ds * (a1 + 2 * a2 + 2 * a3 + a4) / 6;
        // Simpson's rule for the position over the step, with the mid-step angle estimated.
        x += ds / 6 * (std::cos(t0) + 4 * std::cos(t1) + std::cos(t2));
        y += ds / 6 * (std::sin(t0) + 4 * std::sin(t1) + std::sin(t2));
        th = t2;
        om += ds * (b1 + 2 * b2 + 2 * b3 + b4) / 6;
    }
    return {om, x, y};
}

}  // namespace

Elastica elasticaTip(double k) {
    // theta measured downwards; the free end has no moment: theta'(1) = 0. theta'(0) lies in
    // (0, k] (the root moment is at most P L); bisection on the sign of theta'(1).
    double lo = 0, hi = k;
    for (int it = 0; it < 80; ++it) {
        const double mid = 0.5 * (lo + hi);
        (shoot(k, mid).endCurvature > 0 ? hi : lo) = mid;
    }
    const Shot s = shoot(k, 0.5 * (lo + hi));
    return {1 - s.x, s.y};
}

}  // namespace cgarods::accuracy
