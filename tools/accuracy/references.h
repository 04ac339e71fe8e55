// Reference solutions of the accuracy sweep's problems, computed independently of any 3D mesh:
// Timoshenko beam theory for the small-deflection cantilever (static tip deflection, first
// natural frequency) and the elastica for the large-deflection one.
#pragma once

namespace cgarods::accuracy {

/// A straight cantilever of square section: length L, side h (m), E (Pa), nu, rho (kg/m^3).
struct Beam {
    double L = 1, h = 0.05, E = 1e7, nu = 0, rho = 1000;
    double area() const { return h * h; }
    double inertia() const { return h * h * h * h / 12; }
    double shearModulus() const { return E / (2 * (1 + nu)); }
    /// Timoshenko's shear coefficient of a rectangle (Cowper): 10 (1 + nu) / (12 + 11 nu).
    double shearCoefficient() const { return 10 * (1 + nu) / (12 + 11 * nu); }
};

/// Tip deflection under a transverse tip load P (N): P L^3 / (3 E I) + P L / (k G A).
double timoshenkoTipDeflection(const Beam& beam, double P);

/// First bending angular frequency (rad/s) of the Timoshenko cantilever (shear and rotary
/// inertia): 1D finite elements (2000 two-node elements, reduced-integration shear, consistent
/// mass with rotary inertia), lowest eigenvalue by inverse iteration. Converged to ~1e-7.
double timoshenkoFirstFrequency(const Beam& beam);

/// The elastica of a cantilever under a dead vertical tip load with k = P L^2 / (E I): the
/// tip's horizontal and vertical displacement over L (inextensible Euler-Bernoulli rod, shooting
/// on theta'' = -k cos(theta), RK4 with 20000 steps).
struct Elastica {
    double horizontal, vertical;
};
Elastica elasticaTip(double k);

}  // namespace cgarods::accuracy
