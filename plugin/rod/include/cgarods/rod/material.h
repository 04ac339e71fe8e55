// Linear elastic, isotropic material with Rayleigh damping.
#pragma once

namespace cgarods {

/// Material of a rod. Every setter checks its value and throws std::invalid_argument naming the
/// field ("Material.poissonRatio must be in (-1, 0.5), got 0.5"); a Material is always valid.
class Material {
public:
    /// Young's modulus E in Pa, > 0. Rubber ~1e6, wood ~1e10, steel ~2e11.
    Material& setYoungsModulus(double E);
    /// Poisson's ratio nu, in (-1, 0.5). Usually 0.3; near 0.5 the linear model locks.
    Material& setPoissonRatio(double nu);
    /// Density rho in kg/m^3, > 0.
    Material& setDensity(double rho);
    /// Rayleigh damping C = alpha M + beta K: alpha in 1/s, beta in s, both >= 0. Usually 0 and
    /// a small beta (1e-4 s) to calm the highest modes.
    Material& setRayleighDamping(double alpha, double beta);

    double youngsModulus() const { return m_youngsModulus; }
    double poissonRatio() const { return m_poissonRatio; }
    double density() const { return m_density; }
    double rayleighAlpha() const { return m_alpha; }
    double rayleighBeta() const { return m_beta; }
    /// Shear modulus G = E / (2 (1 + nu)) in Pa.
    double shearModulus() const { return m_youngsModulus / (2.0 * (1.0 + m_poissonRatio)); }

private:
    double m_youngsModulus = 1e7;
    double m_poissonRatio = 0.3;
    double m_density = 1000.0;
    double m_alpha = 0.0;
    double m_beta = 0.0;
};

}  // namespace cgarods
