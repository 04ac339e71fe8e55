// The large-deflection elastica of a cantilever under a dead tip load: the reference of the
// tests and tools that bend a rod far (warping, the accuracy sweep's elastica problem).
#pragma once

namespace cgarods::reference {

/// The tip's displacements over L of the elastica (see elasticaTip).
struct ElasticaTip {
    double horizontal;  ///< towards the root, u / L, >= 0
    double vertical;    ///< along the load, w / L, >= 0
};

/// The inextensible Euler-Bernoulli cantilever (the elastica) under a dead tip load
/// perpendicular to its straight axis, k = P L^2 / (E I) >= 0: theta'' = -k cos(theta) on
/// s in [0, 1], theta(0) = 0 (clamped), theta'(1) = 0 (no end moment), solved by shooting on
/// theta'(0) (bisection, RK4 with 20000 steps, the tip by Simpson's rule). The problem is
/// K. E. Bisshopp and D. C. Drucker, "Large deflection of cantilever beams", Quart. Appl. Math.
/// 3 (1945) 272; its figures agree with K. Mattiasson, "Numerical results from large deflection
/// beam and frame problems analysed by means of elliptic integrals", Int. J. Numer. Meth. Eng.
/// 17 (1981) 145 to his five digits (tests/tools/reference).
ElasticaTip elasticaTip(double k);

}  // namespace cgarods::reference
