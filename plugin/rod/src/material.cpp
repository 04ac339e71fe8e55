// Material: every setter validates its value.
#include "cgarods/rod/material.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace cgarods {

namespace {

[[noreturn]] void reject(const char* field, const char* rule, double value) {
    std::ostringstream msg;
    msg << "Material." << field << " must be " << rule << ", got " << value;
    throw std::invalid_argument(msg.str());
}

}  // namespace

Material& Material::setYoungsModulus(double E) {
    if (!std::isfinite(E) || !(E > 0)) reject("youngsModulus", "finite and > 0 (Pa)", E);
    m_youngsModulus = E;
    return *this;
}

Material& Material::setPoissonRatio(double nu) {
    if (!std::isfinite(nu) || !(nu > -1.0 && nu < 0.5)) reject("poissonRatio", "in (-1, 0.5)", nu);
    m_poissonRatio = nu;
    return *this;
}

Material& Material::setDensity(double rho) {
    if (!std::isfinite(rho) || !(rho > 0)) reject("density", "finite and > 0 (kg/m^3)", rho);
    m_density = rho;
    return *this;
}

Material& Material::setRayleighDamping(double alpha, double beta) {
    if (!std::isfinite(alpha) || !(alpha >= 0)) reject("rayleighAlpha", "finite and >= 0 (1/s)", alpha);
    if (!std::isfinite(beta) || !(beta >= 0)) reject("rayleighBeta", "finite and >= 0 (s)", beta);
    m_alpha = alpha;
    m_beta = beta;
    return *this;
}

}  // namespace cgarods
