// Typed elements: construction, conversion, motors, exp/log, distances, best rotor.
#include "cga/elements.h"

#include <Eigen/Eigenvalues>
#include <cstring>
#include <stdexcept>
#include <string>

namespace cga {

namespace {

// Blade index (Gaalop order, multivector.h) of each field of each type, in declaration order.
template <class T>
struct Layout;
#define CGA_LAYOUT(Type, ...)                                                     \
    template <>                                                                   \
    struct Layout<Type> {                                                         \
        static constexpr int blades[] = {__VA_ARGS__};                            \
        static constexpr size_t count = sizeof(blades) / sizeof(int);             \
        static_assert(sizeof(Type) == count * sizeof(double), "layout of " #Type); \
    };
CGA_LAYOUT(Point, 1, 2, 3, 4, 5)
CGA_LAYOUT(Sphere, 1, 2, 3, 4, 5)
CGA_LAYOUT(SphereOpns, 26, 27, 28, 29, 30)
CGA_LAYOUT(Plane, 1, 2, 3, 4)
CGA_LAYOUT(PlaneOpns, 26, 28, 29, 30)
CGA_LAYOUT(Line, 6, 7, 8, 10, 11, 13)
CGA_LAYOUT(LineOpns, 17, 19, 21, 22, 24, 25)
CGA_LAYOUT(Circle, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
CGA_LAYOUT(CircleOpns, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25)
CGA_LAYOUT(PointPair, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25)
CGA_LAYOUT(PointPairOpns, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
CGA_LAYOUT(Rotor, 0, 6, 7, 10)
CGA_LAYOUT(Translator, 0, 8, 11, 13)
CGA_LAYOUT(Motor, 0, 6, 7, 10, 8, 11, 13, 26)
CGA_LAYOUT(Twist, 6, 7, 10, 8, 11, 13)
CGA_LAYOUT(Wrench, 6, 7, 10, 9, 12, 14)
#undef CGA_LAYOUT

template <class T>
Multivector toMv(const T& a) {
    double v[Layout<T>::count];
    std::memcpy(v, &a, sizeof(T));
    Multivector m;
    for (size_t i = 0; i < Layout<T>::count; ++i) m[Layout<T>::blades[i]] = v[i];
    return m;
}

template <class T>
T fromMv(const Multivector& m) {
    double v[Layout<T>::count];
    for (size_t i = 0; i < Layout<T>::count; ++i) v[i] = m[Layout<T>::blades[i]];
    T a;
    std::memcpy(&a, v, sizeof(T));
    return a;
}

void requireFinite(const Vec3& v, const char* what, const char* fn) {
    if (!isFinite(v)) throw std::invalid_argument(std::string("cga::") + fn + ": " + what + " is not finite");
}

void requireFinite(double v, const char* what, const char* fn) {
    if (!std::isfinite(v)) throw std::invalid_argument(std::string("cga::") + fn + ": " + what + " is not finite");
}

const Multivector kEinf = Multivector::blade(4);

// cos(t), sin(t)/t and (sin(t)/t - cos(t))/t^2 without dividing by a small t. Below 0.1 by
// their Taylor series in t^2, where the direct forms of sc and k lose digits to cancellation:
//   cos = sum (-1)^n t^2n / (2n)!,  sc = sum (-1)^n t^2n / (2n+1)!,
//   k = sum_{n>=0} (-1)^n t^2n (2n+2) / (2n+3)!
// with 5 terms (truncation below 3e-18 at t = 0.1), or 3 below t = 1e-3 (below 1e-21): the
// integrator's small steps take the short branch, which needs no sin or cos at all.
constexpr int kSeriesTerms = 5;
struct SeriesCoefficients {
    double cos[kSeriesTerms], sc[kSeriesTerms], k[kSeriesTerms];
    constexpr SeriesCoefficients() : cos(), sc(), k() {
        double f[2 * kSeriesTerms + 3] = {};  // n!
        f[0] = 1.0;
        for (int n = 1; n < 2 * kSeriesTerms + 3; ++n) f[n] = f[n - 1] * n;
        for (int n = 0; n < kSeriesTerms; ++n) {
            const double sign = (n % 2) ? -1.0 : 1.0;
            cos[n] = sign / f[2 * n];
            sc[n] = sign / f[2 * n + 1];
            k[n] = sign * (2.0 * n + 2.0) / f[2 * n + 3];
        }
    }
};
constexpr SeriesCoefficients kSeries;

template <int Terms>
void series(double t2, double& c, double& sc, double& k) {
    c = kSeries.cos[Terms - 1];
    sc = kSeries.sc[Terms - 1];
    k = kSeries.k[Terms - 1];
    for (int n = Terms - 2; n >= 0; --n) {
        c = c * t2 + kSeries.cos[n];
        sc = sc * t2 + kSeries.sc[n];
        k = k * t2 + kSeries.k[n];
    }
}

// From t^2, so that the series branches need no square root either.
void cosSincAndK(double t2, double& c, double& sc, double& k) {
    if (t2 < 1e-6) {
        series<3>(t2, c, sc, k);
    } else if (t2 < 1e-2) {
        series<kSeriesTerms>(t2, c, sc, k);
    } else {
        const double t = std::sqrt(t2);
        c = std::cos(t);
        sc = std::sin(t) / t;
        k = (sc - c) / t2;
    }
}

}  // namespace

#define CGA_CONVERSIONS(Type)                                              \
    Multivector toMultivector(const Type& a) { return toMv(a); }           \
    template <>                                                            \
    Type fromMultivector<Type>(const Multivector& m) { return fromMv<Type>(m); }
CGA_CONVERSIONS(Point)
CGA_CONVERSIONS(Sphere)
CGA_CONVERSIONS(SphereOpns)
CGA_CONVERSIONS(Plane)
CGA_CONVERSIONS(PlaneOpns)
CGA_CONVERSIONS(Line)
CGA_CONVERSIONS(LineOpns)
CGA_CONVERSIONS(Circle)
CGA_CONVERSIONS(CircleOpns)
CGA_CONVERSIONS(PointPair)
CGA_CONVERSIONS(PointPairOpns)
CGA_CONVERSIONS(Rotor)
CGA_CONVERSIONS(Translator)
CGA_CONVERSIONS(Motor)
CGA_CONVERSIONS(Twist)
CGA_CONVERSIONS(Wrench)
#undef CGA_CONVERSIONS

// --- Construction ----------------------------------------------------------------------------

Point point(const Vec3& x) {
    requireFinite(x, "x", "point");
    return kernels::pointFromCoordinates(x);
}

Vec3 euclidean(const Point& P) {
    if (!(P.e0 != 0) || !std::isfinite(P.e0))
        throw std::invalid_argument("cga::euclidean: the point is at infinity (e0 = 0) or not finite");
    const Vec3 x{P.e1 / P.e0, P.e2 / P.e0, P.e3 / P.e0};
    requireFinite(x, "the point", "euclidean");
    return x;
}

Sphere sphere(const Vec3& c, double r) {
    requireFinite(c, "centre", "sphere");
    requireFinite(r, "radius", "sphere");
    if (r < 0) throw std::invalid_argument("cga::sphere: radius is negative");
    const Point P = kernels::pointFromCoordinates(c);
    return {P.e1, P.e2, P.e3, P.einf - 0.5 * r * r, P.e0};
}

Vec3 center(const Sphere& S) { return euclidean(Point{S.e1, S.e2, S.e3, S.einf, S.e0}); }

double radiusSquared(const Sphere& S) {
    const Vec3 c = center(S);
    return dot(c, c) - 2.0 * S.einf / S.e0;
}

Plane plane(const Vec3& n, double d) {
    requireFinite(n, "normal", "plane");
    requireFinite(d, "distance", "plane");
    const double len = norm(n);
    if (!(len > 0)) throw std::invalid_argument("cga::plane: normal has zero length");
    return {n.x / len, n.y / len, n.z / len, d / len};
}

Line line(const Plane& a, const Plane& b) { return fromMv<Line>(op(toMv(a), toMv(b))); }
Circle circle(const Sphere& a, const Sphere& b) { return fromMv<Circle>(op(toMv(a), toMv(b))); }
PointPair pointPair(const Sphere& a, const Sphere& b, const Sphere& c) {
    return fromMv<PointPair>(op(op(toMv(a), toMv(b)), toMv(c)));
}
SphereOpns sphereThrough(const Point& a, const Point& b, const Point& c, const Point& d) {
    return fromMv<SphereOpns>(op(op(op(toMv(a), toMv(b)), toMv(c)), toMv(d)));
}
PlaneOpns planeThrough(const Point& a, const Point& b, const Point& c) {
    return fromMv<PlaneOpns>(op(op(op(toMv(a), toMv(b)), toMv(c)), kEinf));
}
LineOpns lineThrough(const Point& a, const Point& b) { return kernels::lineThroughPoints(a, b); }
CircleOpns circleThrough(const Point& a, const Point& b, const Point& c) {
    return fromMv<CircleOpns>(op(op(toMv(a), toMv(b)), toMv(c)));
}
PointPairOpns pointPairOf(const Point& a, const Point& b) { return fromMv<PointPairOpns>(op(toMv(a), toMv(b))); }

#define CGA_DUALS(Ipns, Opns)                                                     \
    Opns toOpns(const Ipns& a) { return fromMv<Opns>(dual(toMv(a))); }             \
    Ipns toIpns(const Opns& a) { return fromMv<Ipns>(undual(toMv(a))); }
CGA_DUALS(Sphere, SphereOpns)
CGA_DUALS(Plane, PlaneOpns)
CGA_DUALS(Line, LineOpns)
CGA_DUALS(Circle, CircleOpns)
CGA_DUALS(PointPair, PointPairOpns)
#undef CGA_DUALS

Rotor rotor(const Vec3& axis, double angle) {
    requireFinite(axis, "axis", "rotor");
    requireFinite(angle, "angle", "rotor");
    const double len = norm(axis);
    if (!(len > 0)) throw std::invalid_argument("cga::rotor: axis has zero length");
    const double s = std::sin(0.5 * angle) / len;
    // R = cos(phi/2) - sin(phi/2) i n,  i n = n1 e23 - n2 e13 + n3 e12
    return {std::cos(0.5 * angle), -s * axis.z, s * axis.y, -s * axis.x};
}

Translator translator(const Vec3& t) {
    requireFinite(t, "translation", "translator");
    return {1.0, -0.5 * t.x, -0.5 * t.y, -0.5 * t.z};  // eq. (2): T = 1 - t einf / 2
}

Motor toMotor(const Rotor& R) { return {R.s, R.e12, R.e13, R.e23, 0, 0, 0, 0}; }
Motor toMotor(const Translator& T) { return {T.s, 0, 0, 0, T.e1inf, T.e2inf, T.e3inf, 0}; }
Motor motor(const Rotor& R, const Translator& T) { return toMotor(R) * toMotor(T); }
Motor rigidMotion(const Rotor& R, const Vec3& t) { return toMotor(translator(t)) * toMotor(R); }

Motor screwMotion(const Vec3& pointOnAxis, const Vec3& axis, double angle, double slide) {
    requireFinite(pointOnAxis, "point on the axis", "screwMotion");
    requireFinite(slide, "slide", "screwMotion");
    const Rotor R = rotor(axis, angle);  // checks the axis and the angle
    const Vec3 n = (1.0 / norm(axis)) * axis;
    // Move the axis to the origin, turn, slide along the axis, move back.
    return toMotor(translator(pointOnAxis + slide * n)) * toMotor(R) * toMotor(translator(-pointOnAxis));
}




Motor normalised(const Motor& M) {
    if (!isFinite(M)) throw std::invalid_argument("cga::normalised: motor is not finite");
    // M ~M = a + b I4 with I4 = e1^e2^e3^einf, which squares to 0 and commutes with motors, so
    // 1/sqrt(M ~M) = (1 - b/(2a) I4) / sqrt(a).
    const Motor mm = M * reverse(M);
    const double a = mm.s;
    if (!(a > 0)) throw std::invalid_argument("cga::normalised: motor has no rotational part (M ~M = 0)");
    const double inv = 1.0 / std::sqrt(a);
    const double beta = -0.5 * mm.e123inf / a;
    // M I4 = s e123inf - e12 e3inf + e13 e2inf - e23 e1inf (Euclidean part of M times I4).
    return {inv * M.s,
            inv * M.e12,
            inv * M.e13,
            inv * M.e23,
            inv * (M.e1inf - beta * M.e23),
            inv * (M.e2inf + beta * M.e13),
            inv * (M.e3inf - beta * M.e12),
            inv * (M.e123inf + beta * M.s)};
}

Vec3 translationPart(const Motor& M) { return kernels::screwLocation(M); }

// --- Twists and wrenches ---------------------------------------------------------------------

Twist twistOfScrew(const Vec3& s, const Vec3& b, double h, double omega) {
    requireFinite(s, "axis", "twistOfScrew");
    requireFinite(b, "point on the axis", "twistOfScrew");
    requireFinite(h, "pitch", "twistOfScrew");
    requireFinite(omega, "angular speed", "twistOfScrew");
    const double len = norm(s);
    if (!(len > 0)) throw std::invalid_argument("cga::twistOfScrew: axis has zero length");
    const Vec3 n = (1.0 / len) * s;
    return twist(omega * n, omega * (cross(b, n) + h * n));  // eq. (6)
}


std::array<double, 6> toPlucker(const Twist& T) {
    const Vec3 w = angular(T), v = linear(T);
    return {w.x, w.y, w.z, v.x, v.y, v.z};
}

Twist twistFromPlucker(const std::array<double, 6>& p) { return twist({p[0], p[1], p[2]}, {p[3], p[4], p[5]}); }


std::array<double, 6> toPlucker(const Wrench& W) {
    const Vec3 t = torque(W), f = force(W);
    return {t.x, t.y, t.z, f.x, f.y, f.z};
}

Wrench wrenchFromPlucker(const std::array<double, 6>& p) { return wrench({p[0], p[1], p[2]}, {p[3], p[4], p[5]}); }

double power(const Wrench& W, const Twist& T) { return dot(torque(W), angular(T)) + dot(force(W), linear(T)); }

// --- exp and log -----------------------------------------------------------------------------

Motor exp(const Twist& B) {
    if (!std::isfinite(B.e12) || !std::isfinite(B.e13) || !std::isfinite(B.e23) || !std::isfinite(B.e1inf) ||
        !std::isfinite(B.e2inf) || !std::isfinite(B.e3inf))
        throw std::domain_error("cga::exp: bivector is not finite");
    double c, sc, k;
    cosSincAndK(B.e12 * B.e12 + B.e13 * B.e13 + B.e23 * B.e23, c, sc, k);  // theta^2 = -BE^2
    return kernels::motorExp(B, c, sc, k);
}

Twist log(const Motor& Min) {
    if (!isFinite(Min)) throw std::domain_error("cga::log: motor is not finite");
    const double rho = std::sqrt(normSquared(Min));
    if (!(rho > 0)) throw std::domain_error("cga::log: motor has no rotational part");
    // M and -M are the same motion: take the one with s >= 0, the shorter rotation.
    const double f = (Min.s < 0 ? -1.0 : 1.0) / rho;
    const Motor M{f * Min.s, f * Min.e12, f * Min.e13, f * Min.e23, f * Min.e1inf, f * Min.e2inf, f * Min.e3inf,
                  f * Min.e123inf};
    const double sinTheta = std::sqrt(M.e12 * M.e12 + M.e13 * M.e13 + M.e23 * M.e23);
    const double theta = std::atan2(sinTheta, M.s);  // in [0, pi/2]
    double c, sc, k;
    cosSincAndK(theta * theta, c, sc, k);  // sc >= 2 / pi for theta <= pi / 2
    return kernels::motorLog(M, 1.0 / sc, k);
}

// --- Distances -------------------------------------------------------------------------------

double signedDistance(const Vec3& x, const Sphere& S) {
    const double r2 = radiusSquared(S);
    if (!(r2 >= 0)) throw std::invalid_argument("cga::signedDistance: imaginary sphere (r^2 < 0)");
    const Sphere s{S.e1 / S.e0, S.e2 / S.e0, S.e3 / S.e0, S.einf / S.e0, 1.0};
    const double ps = kernels::pointSphereInner(kernels::pointFromCoordinates(x), s);  // (r^2 - |x-c|^2)/2
    return std::sqrt(std::max(0.0, r2 - 2.0 * ps)) - std::sqrt(r2);
}

double signedDistance(const Sphere& a, const Sphere& b) {
    const double ra2 = radiusSquared(a), rb2 = radiusSquared(b);
    if (!(ra2 >= 0) || !(rb2 >= 0))
        throw std::invalid_argument("cga::signedDistance: imaginary sphere (r^2 < 0)");
    const Sphere na{a.e1 / a.e0, a.e2 / a.e0, a.e3 / a.e0, a.einf / a.e0, 1.0};
    const Sphere nb{b.e1 / b.e0, b.e2 / b.e0, b.e3 / b.e0, b.einf / b.e0, 1.0};
    const double ab = kernels::sphereSphereInner(na, nb);  // (ra^2 + rb^2 - |ca - cb|^2)/2
    return std::sqrt(std::max(0.0, ra2 + rb2 - 2.0 * ab)) - std::sqrt(ra2) - std::sqrt(rb2);
}

// --- Frames ----------------------------------------------------------------------------------

Rotor bestRotor(const Vec3* from, const Vec3* to, const double* weights, int n) {
    // Horn (1987): the unit quaternion maximising sum w b . (q a q*) is the eigenvector of the
    // largest eigenvalue of a symmetric 4x4 matrix built from the correlation S = sum w a b^T.
    double S[3][3] = {};
    for (int k = 0; k < n; ++k) {
        const double w = weights ? weights[k] : 1.0;
        requireFinite(from[k], "a 'from' vector", "bestRotor");
        requireFinite(to[k], "a 'to' vector", "bestRotor");
        requireFinite(w, "a weight", "bestRotor");
        const double a[3] = {from[k].x, from[k].y, from[k].z};
        const double b[3] = {to[k].x, to[k].y, to[k].z};
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) S[i][j] += w * a[i] * b[j];
    }
    Eigen::Matrix4d N;
    N << S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0],
        S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2],
        S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1],
        S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2];
    if (N.cwiseAbs().maxCoeff() == 0) return Rotor{};  // nothing to fit: the identity
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(N);
    Eigen::Vector4d q = eig.eigenvectors().col(3);  // eigenvalues ascend
    if (q[0] < 0) q = -q;
    q.normalize();
    // Quaternion (w, x, y, z) about axis (x, y, z) -> rotor s - (i v): e23 = -x, e13 = y, e12 = -z.
    return {q[0], -q[3], q[2], -q[1]};
}

Rotor polarRotor(const std::array<double, 9>& A, const Rotor& start, int maxIterations, double tolerance) {
    double scale = 0;
    for (double a : A) {
        if (!std::isfinite(a)) throw std::invalid_argument("cga::polarRotor: matrix is not finite");
        scale = std::max(scale, std::abs(a));
    }
    if (scale == 0) return start;
    const Vec3 from[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    const Vec3 to[3] = {{A[0], A[3], A[6]}, {A[1], A[4], A[7]}, {A[2], A[5], A[8]}};
    // An inverted (or flat) A has a maximum that the iteration can miss: Horn's exact fit.
    if (dot(to[0], cross(to[1], to[2])) <= 0) return bestRotor(from, to, nullptr, 3);
    // Maximise f(R) = trace(R^T A) over rotations. With B = m(R)^T A and its symmetric part Bs,
    // turning R by a body rotation Omega changes f by g . Omega - 1/2 Omega^T H Omega, where
    // g = (B32 - B23, B13 - B31, B21 - B12) and H = trace(Bs) I - Bs. Newton's step
    // Omega = H^-1 g converges quadratically near the maximum; where H is not positive
    // definite (far from it, or an inverted A), Mueller et al.'s step g / |trace B| is taken.
    Motor R = toMotor(start);
    double trace = 0;
    bool converged = false;
    for (int it = 0; it < maxIterations; ++it) {
        const std::array<double, 9> m = toMatrix(rotorPart(R));
        double B[3][3];  // m^T A
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                B[r][c] = m[static_cast<size_t>(r)] * A[static_cast<size_t>(c)] + m[static_cast<size_t>(3 + r)] * A[static_cast<size_t>(3 + c)] +
                          m[static_cast<size_t>(6 + r)] * A[static_cast<size_t>(6 + c)];
        const double g[3] = {B[2][1] - B[1][2], B[0][2] - B[2][0], B[1][0] - B[0][1]};
        trace = B[0][0] + B[1][1] + B[2][2];
        // H = trace(Bs) I - Bs, symmetric; positive definite by Sylvester's criterion.
        const double h00 = trace - B[0][0], h11 = trace - B[1][1], h22 = trace - B[2][2];
        const double h01 = -0.5 * (B[0][1] + B[1][0]), h02 = -0.5 * (B[0][2] + B[2][0]), h12 = -0.5 * (B[1][2] + B[2][1]);
        const double c00 = h11 * h22 - h12 * h12, c01 = h02 * h12 - h01 * h22, c02 = h01 * h12 - h02 * h11;
        const double det = h00 * c00 + h01 * c01 + h02 * c02;
        const bool newton = h00 > 0 && h00 * h11 - h01 * h01 > 0 && det > 1e-12 * scale * scale * scale;
        Vec3 omega;
        if (newton) {
            // H^-1 g by the adjugate.
            const double c11 = h00 * h22 - h02 * h02, c12 = h01 * h02 - h00 * h12, c22 = h00 * h11 - h01 * h01;
            omega = {(c00 * g[0] + c01 * g[1] + c02 * g[2]) / det, (c01 * g[0] + c11 * g[1] + c12 * g[2]) / det,
                     (c02 * g[0] + c12 * g[1] + c22 * g[2]) / det};
        } else {
            const double k = 1.0 / (std::abs(trace) + 1e-9 * scale);
            omega = {k * g[0], k * g[1], k * g[2]};
        }
        const double step2 = dot(omega, omega);
        if (!std::isfinite(step2)) break;  // Horn's method below
        if (step2 < tolerance * tolerance) {
            converged = true;
            break;
        }
        R = R * exp(0.5 * twist(omega, {0, 0, 0}));  // body-frame turn
        trace = NAN;  // of the turned R: not known yet
        // Newton converges quadratically: after a Newton step of size s the error is about s^2.
        if (newton && step2 < tolerance) {
            converged = true;
            break;
        }
    }
    if (std::isnan(trace)) {
        const std::array<double, 9> m = toMatrix(rotorPart(R));
        trace = 0;
        for (int k = 0; k < 9; ++k) trace += m[static_cast<size_t>(k)] * A[static_cast<size_t>(k)];
    }
    // The saddle of a half turn, or no convergence in maxIterations: Horn's exact fit.
    if (!(trace > 0) || !converged) return bestRotor(from, to, nullptr, 3);
    const Rotor r = rotorPart(R);
    const double n = std::sqrt(r.s * r.s + r.e12 * r.e12 + r.e13 * r.e13 + r.e23 * r.e23);
    return {r.s / n, r.e12 / n, r.e13 / n, r.e23 / n};
}

std::array<double, 9> toMatrix(const Rotor& R) {
    const double w = R.s, x = -R.e23, y = R.e13, z = -R.e12;
    return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
            2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

Vec3 apply(const Rotor& R, const Vec3& x) { return kernels::applyMotorToPoint(toMotor(R), x); }

}  // namespace cga
