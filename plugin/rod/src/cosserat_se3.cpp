// SE(3)'s right Jacobian, its inverse and the adjoint matrix (cosserat_se3.h).
#include "cosserat_se3.h"

#include <cmath>

namespace cgarods::detail {

namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

// The coefficients of SO(3)'s and SE(3)'s Jacobians at angle theta (theta2 = theta^2):
// a = (1 - cos) / t^2, b = (t - sin) / t^3, c = (t^2 + 2 cos - 2) / (2 t^4),
// d = (2 t - 3 sin + t cos) / (2 t^5), e = 1 / t^2 - (1 + cos) / (2 t sin). Their closed forms
// cancel to nothing near zero (d's numerator is t^5 / 60): Taylor series below 0.1 rad, where
// the next terms are below 1e-11 of the first.
struct Coefficients {
    double a, b, c, d, e;
};
Coefficients coefficients(double theta2) {
    if (theta2 < 1e-2) {
        const double t2 = theta2, t4 = theta2 * theta2;
        return {0.5 - t2 / 24 + t4 / 720, 1.0 / 6 - t2 / 120 + t4 / 5040, 1.0 / 24 - t2 / 720 + t4 / 40320,
                1.0 / 120 - t2 / 2520 + t4 / 120960, 1.0 / 12 + t2 / 720 + t4 / 30240};
    }
    const double t = std::sqrt(theta2), s = std::sin(t), c = std::cos(t);
    return {(1 - c) / theta2, (t - s) / (theta2 * t), (theta2 + 2 * c - 2) / (2 * theta2 * theta2),
            (2 * t - 3 * s + t * c) / (2 * theta2 * theta2 * t), 1 / theta2 - (1 + c) / (2 * t * s)};
}

// Barfoot's Q(rho, theta) (eq. 7.86), the off-diagonal block of SE(3)'s left Jacobian.
Mat3 barfootQ(const Vec3& rho, const Vec3& theta, const Coefficients& k) {
    const Mat3 P = hat(rho), T = hat(theta);
    const Mat3 TP = T * P, PT = P * T, TPT = T * P * T;
    return 0.5 * P + k.b * (TP + PT + TPT) + k.c * (T * TP + PT * T - 3 * TPT) + k.d * (TPT * T + T * TPT);
}

}  // namespace

Eigen::Matrix3d hat(const Eigen::Vector3d& a) {
    Mat3 m;
    m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
    return m;
}

Mat6 rightJacobian(const Vec6& xi) {
    const Vec3 w = xi.head<3>(), v = xi.tail<3>();
    const Coefficients k = coefficients(w.squaredNorm());
    const Mat3 W = hat(w);
    const Mat3 J = Mat3::Identity() - k.a * W + k.b * W * W;  // J_r(w) = J_l(-w)
    Mat6 out = Mat6::Zero();
    out.topLeftCorner<3, 3>() = J;
    out.bottomRightCorner<3, 3>() = J;
    out.bottomLeftCorner<3, 3>() = barfootQ(-v, -w, k);
    return out;
}

Mat6 rightJacobianInverse(const Vec6& xi) {
    const Vec3 w = xi.head<3>(), v = xi.tail<3>();
    const Coefficients k = coefficients(w.squaredNorm());
    const Mat3 W = hat(w);
    const Mat3 Jinv = Mat3::Identity() + 0.5 * W + k.e * W * W;  // J_r(w)^-1
    Mat6 out = Mat6::Zero();
    out.topLeftCorner<3, 3>() = Jinv;
    out.bottomRightCorner<3, 3>() = Jinv;
    out.bottomLeftCorner<3, 3>() = -Jinv * barfootQ(-v, -w, k) * Jinv;
    return out;
}

namespace {

// Q(rho, theta) x and Q(rho, theta)^T x by cross products (barfootQ's terms; P = rho^,
// T = theta^ are skew, so (T P)^T = P T, (T P T)^T = -T P T, (T T P)^T = -P T T, ...).
Vec3 barfootQTimes(const Vec3& rho, const Vec3& theta, const Coefficients& k, const Vec3& x, bool transposed) {
    auto P = [&](const Vec3& y) { return rho.cross(y); };
    auto T = [&](const Vec3& y) { return theta.cross(y); };
    const Vec3 Px = P(x), Tx = T(x), TPx = T(Px), PTx = P(Tx), TPTx = T(PTx);
    const Vec3 TTPx = T(TPx), PTTx = P(T(Tx)), TPTTx = T(PTTx), TTPTx = T(TPTx);
    const double sign = transposed ? -1.0 : 1.0;
    return sign * 0.5 * Px + k.b * (TPx + PTx + sign * TPTx) + sign * k.c * (TTPx + PTTx - 3 * TPTx) + k.d * (TPTTx + TTPTx);
}

}  // namespace

Vec6 rightJacobianInverseTimes(const Vec6& xi, const Vec6& x) {
    // [[Jinv, 0], [-Jinv Q Jinv, Jinv]] x, Jinv = 1 + W/2 + e W^2, Q = Q(-v, -w).
    const Vec3 w = xi.head<3>(), v = xi.tail<3>();
    const Coefficients k = coefficients(w.squaredNorm());
    auto Jinv = [&](const Vec3& y) {
        const Vec3 wy = w.cross(y);
        return Vec3(y + 0.5 * wy + k.e * w.cross(wy));
    };
    const Vec3 top = Jinv(x.head<3>());
    Vec6 out;
    out << top, Jinv(x.tail<3>() - barfootQTimes(-v, -w, k, top, false));
    return out;
}

Vec6 rightJacobianInverseTransposeTimes(const Vec6& xi, const Vec6& y) {
    // [[Jinv^T, -(Jinv Q Jinv)^T], [0, Jinv^T]] y, Jinv^T = 1 - W/2 + e W^2.
    const Vec3 w = xi.head<3>(), v = xi.tail<3>();
    const Coefficients k = coefficients(w.squaredNorm());
    auto JinvT = [&](const Vec3& z) {
        const Vec3 wz = w.cross(z);
        return Vec3(z - 0.5 * wz + k.e * w.cross(wz));
    };
    const Vec3 bottom = JinvT(y.tail<3>());
    Vec6 out;
    out << JinvT(y.head<3>() - barfootQTimes(-v, -w, k, bottom, true)), bottom;
    return out;
}

bool invertByBlocks(const Mat6& D, Mat6& out) {
    const Mat3 P = D.topLeftCorner<3, 3>(), Q = D.topRightCorner<3, 3>(), R = D.bottomLeftCorner<3, 3>();
    auto wellPosed = [](const Mat3& m, double det) {
        const double size = m.cwiseAbs().maxCoeff();
        return std::isfinite(det) && std::abs(det) > 1e-12 * size * size * size;
    };
    const double detP = P.determinant();
    if (wellPosed(P, detP)) {
        const Mat3 Pinv = P.inverse(), PinvQ = Pinv * Q;
        const Mat3 S = D.bottomRightCorner<3, 3>() - R * PinvQ;
        const double detS = S.determinant();
        if (wellPosed(S, detS)) {
            const Mat3 Sinv = S.inverse(), RPinv = R * Pinv;
            out.topRightCorner<3, 3>() = -PinvQ * Sinv;
            out.topLeftCorner<3, 3>() = Pinv - out.topRightCorner<3, 3>() * RPinv;
            out.bottomLeftCorner<3, 3>() = -Sinv * RPinv;
            out.bottomRightCorner<3, 3>() = Sinv;
            return out.allFinite();
        }
    }
    const Eigen::PartialPivLU<Mat6> lu(D);
    if (!(std::abs(lu.determinant()) > 0)) return false;
    out = lu.inverse();
    return out.allFinite();
}

Mat6 adjoint(const cga::Motor& M) {
    const std::array<double, 9> r = cga::toMatrix(cga::rotorPart(M));
    const Mat3 R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data());
    const cga::Vec3 t = cga::translationPart(M);
    Mat6 out = Mat6::Zero();
    out.topLeftCorner<3, 3>() = R;
    out.bottomRightCorner<3, 3>() = R;
    out.bottomLeftCorner<3, 3>() = hat({t.x, t.y, t.z}) * R;
    return out;
}

Mat6 ad(const Vec6& x) {
    Mat6 out = Mat6::Zero();
    const Mat3 W = hat(x.head<3>());
    out.topLeftCorner<3, 3>() = W;
    out.bottomRightCorner<3, 3>() = W;
    out.bottomLeftCorner<3, 3>() = hat(x.tail<3>());
    return out;
}

Mat6 bracketOfWrench(const Vec6& g) {
    Mat6 out = Mat6::Zero();
    const Mat3 F = hat(g.tail<3>());
    out.topLeftCorner<3, 3>() = hat(g.head<3>());
    out.topRightCorner<3, 3>() = F;
    out.bottomLeftCorner<3, 3>() = F;
    return out;
}

Mat6 inverseJacobianTransposeDerivative(const Vec6& xi, const Vec6& sigma) {
    // H = sum_n c_n sum_{k + m = n - 1} (ad^m)^T Gamma((ad^k)^T sigma)
    //   = sum_k Q_k Gamma(P_k), P_k = (ad^T)^k sigma, Q_k = sum_m c_{k + m + 1} (ad^T)^m.
    // ad's translation part is nilpotent: ad^n grows as n theta^(n-1) |v|, so the terms past
    // n = 2 are theta^2 / 120 of the first and past n = 4 theta^4 / 5040: two terms below 0.1
    // rad (a segment of a rod of 20 or more), four below 0.3 (1e-6 of H either way), all six
    // above.
    const double theta2 = xi.head<3>().squaredNorm();
    const int terms = theta2 < 1e-2 ? 2 : theta2 < 9e-2 ? 4 : 6;
    const double c[7] = {1.0, 0.5, 1.0 / 12, 0.0, -1.0 / 720, 0.0, 1.0 / 30240};
    const Mat6 At = ad(xi).transpose();
    Vec6 P = sigma;
    Mat6 H = Mat6::Zero();
    for (int k = 0; k < terms; ++k) {
        // Q_k by Horner's rule over m = 0 .. terms - 1 - k.
        Mat6 Q = c[terms] * Mat6::Identity();
        for (int n = terms - 1; n >= k + 1; --n) Q = At * Q + c[n] * Mat6::Identity();
        H += Q * bracketOfWrench(P);
        P = At * P;
    }
    return H;
}

}  // namespace cgarods::detail
