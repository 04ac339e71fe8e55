// The exact tangent stiffness of one corotational element (private: not installed).
#pragma once

#include <array>

#include "cga/elements.h"

namespace cgarods::detail {

/// One corotational element as its forces see it: k nodes, Ke (3k x 3k, row-major, the rest
/// frame's stiffness), the rest shape gradients dN_a/dX at the centroid (k rows of 3), the
/// polar rotation R of the centroid's deformation gradient F (both row-major), the present
/// positions x and the rest positions X of its nodes (k each).
struct CorotationalElement {
    int k = 0;
    const double* Ke = nullptr;
    const double* gradients = nullptr;
    const std::array<double, 9>* R = nullptr;
    const std::array<double, 9>* F = nullptr;
    const cga::Vec3* x = nullptr;
    const cga::Vec3* X = nullptr;
};

/// The element's tangent stiffness -df/dx in its rotated frame: L (3k x 3k, row-major), so that
/// the world tangent's block (a, b) is R L_ab R^T. It differentiates the element's whole force
/// f_b = -R ((Ke u)_b + q x g_b) (elastic_per_element.cpp), R and q = H^-1 tau with it: R's
/// derivative through the polar decomposition, dR = R [w]x with w = H^-1 vee(R^T dF - dF^T R),
/// H = tr(S) I - S. Each such term is a rank-3 product, so the whole costs about as much as
/// turning Ke. Symmetrised (the forces are the energy's gradient; what is left of the
/// asymmetry is the polar iteration's round-off). Returns false, with L = Ke, for an element
/// collapsed so far that H is singular.
bool corotationalTangent(const CorotationalElement& element, double* L);

}  // namespace cgarods::detail
