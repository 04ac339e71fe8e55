// The exact tangent of a corotational element (see corotational_tangent.h for the terms). With
// T = [t_a]x stacked (t_a = R^T (x_a - x_0)), W = [H^-1 [g_a]x] side by side (w = W R^T dx),
// Z = [z_b]x stacked (z_b = (Ke u)_b + q x g_b), Gb = [g_b]x stacked, y = Ke u:
//   L = Ke + (Ke T - Z) W - Gb G,
//   G = H^-1 ((Ke T)^T (T W + I) + Y W + [y_a]x - D),   Y = sum_a [y_a]x [t_a]x,
//   D = [q g_a^T - (g_a . q) I] - [S q]x W            (the derivative of H q),
// the world tangent R L R^T block by block.
#include "corotational_tangent.h"

#include <Eigen/Dense>
#include <cmath>

namespace cgarods::detail {
namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3e = Eigen::Vector3d;
constexpr int kMax = 30;  // 3 k for quadratic elements

// The element's matrices for N = 3 k DOFs (Eigen::Dynamic: any k up to quadratic's). Fixed sizes
// let Eigen unroll and vectorise the products: with runtime sizes its blocked product spent more on
// packing panels of these 30 x 3 and 3 x 30 factors than on their arithmetic (the tangent was a
// third of `many_rods`' instructions).
template <int N>
struct Shapes {
    static constexpr int Max = N == Eigen::Dynamic ? kMax : N;
    using Tall = Eigen::Matrix<double, N, 3, 0, Max, 3>;
    using Wide = Eigen::Matrix<double, 3, N, 0, 3, Max>;
    using Square = Eigen::Matrix<double, N, N, Eigen::RowMajor, Max, Max>;
    using Vector = Eigen::Matrix<double, N, 1, 0, Max, 1>;
    using Left = Eigen::Matrix<double, N, 6, 0, Max, 6>;
    using Right = Eigen::Matrix<double, 6, N, Eigen::RowMajor, 6, Max>;
};

Mat3 cross(const Vec3e& v) {
    Mat3 m;
    m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return m;
}

Mat3 matrix(const std::array<double, 9>& m) {
    return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(m.data());
}

template <int N>
bool tangentOf(const CorotationalElement& el, double* out) {
    using Tall = typename Shapes<N>::Tall;
    using Wide = typename Shapes<N>::Wide;
    using Square = typename Shapes<N>::Square;
    using Vector = typename Shapes<N>::Vector;
    const int k = el.k, n = 3 * k;
    const Eigen::Map<const Square> Ke(el.Ke, n, n);
    Eigen::Map<Square> L(out, n, n);
    L = Ke;
    const Mat3 R = matrix(*el.R), F = matrix(*el.F);
    Mat3 S = R.transpose() * F;
    S = 0.5 * (S + S.transpose()).eval();
    const Mat3 H = S.trace() * Mat3::Identity() - S;
    if (!(H.determinant() > 1e-12 * std::pow(std::abs(S.trace()), 3))) return false;  // a collapsed element
    const Mat3 Hinv = H.inverse();

    // Turned offsets t, displacements u, y = Ke u, and the gradients g.
    Vector u(n);
    Tall T(n, 3), Gb(n, 3);
    Wide W(3, n);
    const cga::Vec3 x0 = el.x[0], X0 = el.X[0];
    for (int a = 0; a < k; ++a) {
        const cga::Vec3 dx = el.x[a] - x0, dX = el.X[a] - X0;
        const Vec3e t = R.transpose() * Vec3e(dx.x, dx.y, dx.z);
        u.template segment<3>(3 * a) = t - Vec3e(dX.x, dX.y, dX.z);
        T.template block<3, 3>(3 * a, 0) = cross(t);
        const Vec3e g(el.gradients[3 * a], el.gradients[3 * a + 1], el.gradients[3 * a + 2]);
        Gb.template block<3, 3>(3 * a, 0) = cross(g);
        W.template block<3, 3>(0, 3 * a) = Hinv * cross(g);
    }
    const Vector y = Ke * u;

    // q = H^-1 tau, tau = sum y_a x t_a (the rotation's share of the forces); Y; z.
    Vec3e tau = Vec3e::Zero();
    Mat3 Y = Mat3::Zero();
    Wide Yy(3, n), D(3, n);
    for (int a = 0; a < k; ++a) {
        const cga::Vec3 dx = el.x[a] - x0;
        const Vec3e t = R.transpose() * Vec3e(dx.x, dx.y, dx.z);
        const Vec3e ya = y.template segment<3>(3 * a);
        tau += ya.cross(t);
        Y += cross(ya) * cross(t);
        Yy.template block<3, 3>(0, 3 * a) = cross(ya);
    }
    const Vec3e q = Hinv * tau;
    Tall Z(n, 3);
    for (int a = 0; a < k; ++a) {
        const Vec3e g(el.gradients[3 * a], el.gradients[3 * a + 1], el.gradients[3 * a + 2]);
        Z.template block<3, 3>(3 * a, 0) = cross(y.template segment<3>(3 * a) + q.cross(g));
        D.template block<3, 3>(0, 3 * a) = q * g.transpose() - g.dot(q) * Mat3::Identity();
    }
    D -= cross(S * q) * W;

    // The products coefficient by coefficient (lazyProduct, see Shapes), the two rank-3 updates
    // of L as one of rank 6.
    const Tall KT = Ke.lazyProduct(T);
    const Wide KTt = KT.transpose();
    const Wide G = Hinv * (KTt.lazyProduct(T) * W + KTt + Y * W + Yy - D);
    typename Shapes<N>::Left left(n, 6);
    left << KT - Z, -Gb;
    typename Shapes<N>::Right right(6, n);
    right << W, G;
    L.noalias() += left.lazyProduct(right);
    const Square sym = 0.5 * (L + L.transpose());
    L = sym;
    return true;
}

}  // namespace

bool corotationalTangent(const CorotationalElement& el, double* out) {
    if (el.k == 10) return tangentOf<30>(el, out);  // quadratic
    if (el.k == 4) return tangentOf<12>(el, out);   // linear
    return tangentOf<Eigen::Dynamic>(el, out);
}

}  // namespace cgarods::detail
