// The reference implementation of the conformal algebra: a full 32-component multivector and
// table-driven geometric, outer and inner products, reverse and dual.
//
// It is deliberately plain: every product is a loop over a 32 x 32 table of blade products built
// once, from the definition of the algebra (an orthonormal basis e1, e2, e3, e+, e- with
// e+^2 = 1, e-^2 = -1, and e0 = (e- - e+)/2, einf = e- + e+), the same way Gaalop builds its own
// tables. It is the oracle that the Gaalop-generated kernels in cga/kernels/ are tested against,
// and the fallback for operations that no kernel covers. It is not meant for the hot path.
//
// Blade order (Gaalop's, for the algebra "cga" with base vectors e1 e2 e3 einf e0):
//   0: 1
//   1-5: e1 e2 e3 einf e0
//   6-15: e1^e2 e1^e3 e1^einf e1^e0 e2^e3 e2^einf e2^e0 e3^einf e3^e0 einf^e0
//   16-25: e1^e2^e3 e1^e2^einf e1^e2^e0 e1^e3^einf e1^e3^e0 e1^einf^e0 e2^e3^einf e2^e3^e0
//          e2^einf^e0 e3^einf^e0
//   26-30: e1^e2^e3^einf e1^e2^e3^e0 e1^e2^einf^e0 e1^e3^einf^e0 e2^e3^einf^e0
//   31: e1^e2^e3^einf^e0
#pragma once

#include <array>
#include <string>

namespace cga {

/// Number of blades of the 5D conformal algebra.
inline constexpr int kBladeCount = 32;

/// Names of the blades in Gaalop's order, e.g. "e1^einf".
extern const std::array<const char*, kBladeCount> kBladeNames;

/// Grade of each blade in Gaalop's order.
extern const std::array<int, kBladeCount> kBladeGrades;

/// Index of the blade named like Gaalop does ("1", "e1", "e1^e2^einf", ...); -1 if unknown.
int bladeIndex(const std::string& name);

/// A general multivector: coefficient c[k] of blade k in Gaalop's order.
struct Multivector {
    std::array<double, kBladeCount> c{};

    /// Coefficient of blade k (0 <= k < 32).
    double& operator[](int k) { return c[static_cast<size_t>(k)]; }
    double operator[](int k) const { return c[static_cast<size_t>(k)]; }

    /// The scalar s.
    static Multivector scalar(double s);
    /// The single blade k with coefficient v.
    static Multivector blade(int k, double v = 1.0);

    /// Part of grade g (0..5).
    Multivector grade(int g) const;
    /// Largest absolute coefficient.
    double maxAbs() const;
    /// True if no coefficient is NaN or infinite.
    bool isFinite() const;
};

Multivector operator+(const Multivector& a, const Multivector& b);
Multivector operator-(const Multivector& a, const Multivector& b);
Multivector operator-(const Multivector& a);
Multivector operator*(double s, const Multivector& a);
Multivector operator*(const Multivector& a, double s);

/// Geometric product a b.
Multivector gp(const Multivector& a, const Multivector& b);
/// Outer product a ^ b.
Multivector op(const Multivector& a, const Multivector& b);
/// Inner product a . b as Gaalop (and CLUCalc) define it: for blades of grades r, s >= 1 the part
/// of grade |r - s| of their geometric product (left contraction when r <= s, right contraction
/// when r > s); zero when either is a scalar.
Multivector ip(const Multivector& a, const Multivector& b);
/// Left contraction a _| b.
Multivector lcont(const Multivector& a, const Multivector& b);
/// Reverse ~a: the grade-k part is multiplied by (-1)^(k(k-1)/2).
Multivector reverse(const Multivector& a);
/// Dual *a = a I^-1 = -a I with I = e1^e2^e3^einf^e0 (Gaalop's Dual macro); I^2 = -1.
Multivector dual(const Multivector& a);
/// Inverse of dual: a I.
Multivector undual(const Multivector& a);
/// exp(a) by scaling and squaring of the Taylor series; a slow oracle for the closed forms.
Multivector expSeries(const Multivector& a);

}  // namespace cga
