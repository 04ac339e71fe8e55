// Headless CGA sanity run: the main job until the scene demos land (tools/demo.sh runs it).
// It computes a few things the rods will rely on, prints them next to what they must be, and
// exits non-zero if any is off.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cga/elements.h"

namespace {

int g_failures = 0;

void report(const char* what, double got, double want, double tol = 1e-12) {
    const bool ok = std::abs(got - want) <= tol;
    g_failures += ok ? 0 : 1;
    std::printf("  %-58s %14.9f  (expected %14.9f) %s\n", what, got, want, ok ? "ok" : "FAIL");
}

}  // namespace

int main() {
    using namespace cga;
    std::printf("cgarods: conformal geometric algebra sanity run\n\n");

    std::printf("Screws (eq. 1-4, 11): a node turning at 2 rad/s about +z and moving 0.5 m/s in x\n");
    const Twist T = twist({0, 0, 2.0}, {0.5, 0, 0});
    Motor S = rigidMotion(Rotor{}, {1, 0, 0});  // node at (1, 0, 0)
    const double dt = 1e-3;
    for (int step = 0; step < 1000; ++step) S = S * exp(0.5 * dt * T);  // eq. (11), body twist
    const Vec3 x = location(S);                                          // S e0 ~S
    // In the body frame the node moves on a circle of radius v/w = 0.25 about (1, 0.25, 0).
    report("location x after 1 s", x.x, 1.0 + 0.25 * std::sin(2.0));
    report("location y after 1 s", x.y, 0.25 * (1.0 - std::cos(2.0)));
    report("unit motor, S ~S - 1", normSquared(S) - 1.0, 0.0);

    std::printf("\nDistances by inner products (eq. 19)\n");
    const Plane ground = plane(apply(rotor({1, 1, 0}, 0.5), Vec3{0, 0, 1}), 0.2);
    const Vec3 p{0.3, -0.4, 1.0};
    report("plane . point", signedDistance(ground, p), dot(p, Vec3{ground.e1, ground.e2, ground.e3}) - 0.2);
    report("point to sphere surface", signedDistance(p, sphere({0, 0, 0}, 0.5)), norm(p) - 0.5);
    report("sphere to sphere", signedDistance(sphere({0, 0, 0}, 0.5), sphere({2, 0, 0}, 0.7)), 0.8);

    std::printf("\nExponential and logarithm of a screw motion about an arbitrary axis\n");
    const Motor M = screwMotion({1, 2, 3}, {0.2, -1, 0.4}, 2.5, 0.3);
    const Motor back = exp(log(M));
    report("|exp(log M) - M| (largest coefficient)", (toMultivector(back) - toMultivector(M)).maxAbs(), 0.0);

    std::printf("\nBest rotor (stiffness warping): a frame turned by 0.7 rad about (1, 2, 3)\n");
    const Rotor R = rotor({1, 2, 3}, 0.7);
    const Vec3 from[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    const Vec3 to[3] = {apply(R, from[0]), apply(R, from[1]), apply(R, from[2])};
    const Rotor fit = bestRotor(from, to, nullptr, 3);
    report("rotor scalar part", fit.s, R.s);
    report("rotation angle (rad)", 2.0 * std::acos(std::min(1.0, fit.s)), 0.7, 1e-9);

    std::printf("\n%s\n", g_failures ? "SOME CHECKS FAILED" : "all checks passed");
    return g_failures ? 1 : 0;
}
