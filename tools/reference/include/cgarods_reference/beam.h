// Beam theory of the straight cantilever: the references that the tests, the accuracy sweep, the
// benchmarks and the peers' check hold a 3D rod against. Euler-Bernoulli (no shear) and
// Timoshenko (shear, and in the frequency rotary inertia) for a rectangular section; SI units.
#pragma once

#include "cgarods/rod/cosserat.h"
#include "cgarods/rod/material.h"
#include "cgarods/rod/mesh.h"

namespace cgarods::reference {

/// A straight cantilever along +x of rectangular section, clamped at x = 0: the tests' beam by
/// default (1 x 0.1 x 0.1 m, E = 1e7 Pa, nu = 0.3, rho = 1000 kg/m^3).
struct Beam {
    double length = 1.0;  ///< L along x, m, > 0
    double width = 0.1;   ///< b along y, m, > 0
    double height = 0.1;  ///< h along z (the bending direction), m, > 0
    double E = 1e7;       ///< Young's modulus, Pa, > 0
    double nu = 0.3;      ///< Poisson ratio, in [0, 0.5)
    double rho = 1000.0;  ///< density, kg/m^3, > 0

    /// Section area b h, m^2.
    double area() const { return width * height; }
    /// Second moment of area about y, b h^3 / 12, m^4 (bending in z).
    double inertia() const { return width * height * height * height / 12.0; }
    /// Shear modulus E / (2 (1 + nu)), Pa.
    double shearModulus() const { return E / (2 * (1 + nu)); }
    /// Timoshenko's shear coefficient of a rectangle, 10 (1 + nu) / (12 + 11 nu) (G. R. Cowper,
    /// "The shear coefficient in Timoshenko's beam theory", J. Appl. Mech. 33 (1966) 335, Table 1).
    double shearCoefficient() const { return 10 * (1 + nu) / (12 + 11 * nu); }
    /// The beam's material (E, nu, rho; no damping).
    Material material() const;
    /// The beam as a generated rod mesh (generateRod): order, cells along x, cells across y and z.
    TetMesh mesh(ElementOrder order, int along, int across) const;
    /// The beam as a Cosserat rod's settings (its rectangle, E, nu, rho; no damping).
    CosseratSettings cosserat(int segments) const;
};

/// Euler-Bernoulli tip deflection under a transverse tip load P (N): P L^3 / (3 E I), m
/// (S. P. Timoshenko, J. M. Gere, "Mechanics of Materials", cantilever with an end load).
double eulerBernoulliTipDeflection(const Beam& beam, double P);

/// Euler-Bernoulli tip deflection under a uniform load q (N/m): q L^4 / (8 E I), m (same source).
double eulerBernoulliUniformLoadTipDeflection(const Beam& beam, double q);

/// First bending angular frequency of the Euler-Bernoulli cantilever, rad/s:
/// (beta1 L)^2 / L^2 sqrt(E I / (rho A)) with beta1 L = 1.87510, the first root of
/// cos(x) cosh(x) = -1 (R. D. Blevins, "Formulas for Natural Frequency and Mode Shape", Table 8-1).
double eulerBernoulliFirstOmega(const Beam& beam);

/// Timoshenko tip deflection under a transverse tip load P (N): P L^3 / (3 E I) + P L / (k G A),
/// m, with Cowper's k (S. P. Timoshenko, J. M. Gere, "Mechanics of Materials", shear deflection).
double timoshenkoTipDeflection(const Beam& beam, double P);

/// Timoshenko tip deflection under a uniform load q (N/m): q L^4 / (8 E I) + q L^2 / (2 k G A), m.
double timoshenkoUniformLoadTipDeflection(const Beam& beam, double q);

/// First bending angular frequency (rad/s) of the Timoshenko cantilever (shear and rotary
/// inertia): 1D finite elements (2000 two-node elements, reduced-integration shear, consistent
/// mass with rotary inertia), lowest eigenvalue by inverse iteration. Converged to ~1e-7; about
/// 10 ms, so callers that need it often keep it.
double timoshenkoFirstOmega(const Beam& beam);

}  // namespace cgarods::reference
