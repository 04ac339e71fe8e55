// The elastica of a cantilever under a dead tip load (see elastica.h).
#include "cgarods_reference/elastica.h"

#include <cmath>

namespace cgarods::reference {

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

ElasticaTip elasticaTip(double k) {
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

}  // namespace cgarods::reference
