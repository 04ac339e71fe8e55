// Typed elements: sign conventions by their physical meaning, round trips, distances, frames,
// and bad input.
#include <Eigen/Dense>

#include "test_util.h"

namespace cga::test {
namespace {

void expectNear(const Vec3& a, const Vec3& b, double tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

Vec3 rodrigues(const Vec3& n, double phi, const Vec3& x) {
    return std::cos(phi) * x + std::sin(phi) * cross(n, x) + (1 - std::cos(phi)) * dot(n, x) * n;
}

TEST(Conventions, LinearTwistTranslatesByVdt) {
    const Vec3 v{0.3, -1.2, 2.0};
    const double dt = 0.01;
    const Motor M = exp(0.5 * dt * twist({0, 0, 0}, v));  // eq. (11) increment
    expectNear(location(M), dt * v, 1e-15);
    expectNear(apply(M, Vec3{1, 2, 3}), Vec3{1, 2, 3} + dt * v, 1e-15);
}

TEST(Conventions, PositiveTurnAboutZTurnsXTowardsY) {
    const double phi = 0.3;
    expectNear(apply(rotor({0, 0, 1}, phi), Vec3{1, 0, 0}), Vec3{std::cos(phi), std::sin(phi), 0}, 1e-15);
    // The same from an angular velocity +z integrated over dt.
    const double dt = 0.1, w = 3.0;
    const Motor M = exp(0.5 * dt * twist({0, 0, w}, {0, 0, 0}));
    expectNear(apply(M, Vec3{1, 0, 0}), Vec3{std::cos(w * dt), std::sin(w * dt), 0}, 1e-15);
    EXPECT_GT(apply(M, Vec3{1, 0, 0}).y, 0.0);
}

TEST(Conventions, MotorMatchesRodriguesPlusTranslation) {
    Random rnd(30);
    for (int i = 0; i < 500; ++i) {
        const Vec3 n = rnd.unitVec3(), t = rnd.vec3(3), x = rnd.vec3(2);
        const double phi = rnd.uniform(-M_PI, M_PI);
        const Rotor R = rotor(n, phi);
        // rigidMotion: turn, then translate.
        expectNear(apply(rigidMotion(R, t), x), rodrigues(n, phi, x) + t, 1e-13);
        // eq. (4), M = R T: translate, then turn.
        expectNear(apply(motor(R, translator(t)), x), rodrigues(n, phi, x + t), 1e-13);
        // The rotor alone, and its matrix.
        expectNear(apply(R, x), rodrigues(n, phi, x), 1e-14);
        const auto m = toMatrix(R);
        expectNear(Vec3{m[0] * x.x + m[1] * x.y + m[2] * x.z, m[3] * x.x + m[4] * x.y + m[5] * x.z,
                        m[6] * x.x + m[7] * x.y + m[8] * x.z},
                   rodrigues(n, phi, x), 1e-14);
        // The screw's location is its translation.
        expectNear(location(rigidMotion(R, t)), t, 1e-14);
        expectNear(translationPart(rigidMotion(R, t)), t, 1e-14);
    }
}

TEST(Conventions, CompositionAppliesRightFactorFirst) {
    Random rnd(31);
    for (int i = 0; i < 200; ++i) {
        const Motor A = rnd.motor(), B = rnd.motor();
        const Vec3 x = rnd.vec3(2);
        expectNear(apply(A * B, x), apply(A, apply(B, x)), 1e-13);
        expectNear(apply(A * reverse(A), x), x, 1e-13);
    }
}

TEST(Conventions, ScrewMotionAboutAnArbitraryAxis) {
    const Vec3 c{1, 2, -1}, axis{1, 1, 0.5};
    const Vec3 n = (1.0 / norm(axis)) * axis;
    const double phi = 2.0, slide = 0.7;
    const Motor M = screwMotion(c, axis, phi, slide);
    // Points on the axis slide along it; others turn about it.
    expectNear(apply(M, c + 3.0 * n), c + (3.0 + slide) * n, 1e-13);
    const Vec3 x{0.5, -0.2, 4.0};
    expectNear(apply(M, x), c + rodrigues(n, phi, x - c) + slide * n, 1e-13);
    // The twist of the same screw (eq. 5, 6) generates it: exp(1/2 T t) with omega t = phi.
    const double omega = 4.0, h = slide / phi;
    const Motor Mt = exp(0.5 * (phi / omega) * twistOfScrew(axis, c, h, omega));
    expectNear(apply(Mt, x), apply(M, x), 1e-13);
}

TEST(Conventions, PowerOfWrenchOnTwist) {
    Random rnd(32);
    for (int i = 0; i < 100; ++i) {
        const Vec3 tau = rnd.vec3(5), f = rnd.vec3(5), w = rnd.vec3(5), v = rnd.vec3(5);
        const Wrench W = wrench(tau, f);
        const Twist T = twist(w, v);
        EXPECT_NEAR(power(W, T), dot(tau, w) + dot(f, v), 1e-12);
        EXPECT_NEAR(ip(mv(W), mv(T))[0], dot(tau, w) + dot(f, v), 1e-12);  // W . T in the algebra
    }
}

TEST(RoundTrips, TwistAndWrenchPlucker) {
    Random rnd(33);
    for (int i = 0; i < 100; ++i) {
        const std::array<double, 6> p{rnd.uniform(), rnd.uniform(), rnd.uniform(),
                                      rnd.uniform(), rnd.uniform(), rnd.uniform()};
        const auto pt = toPlucker(twistFromPlucker(p));
        const auto pw = toPlucker(wrenchFromPlucker(p));
        for (int k = 0; k < 6; ++k) {
            EXPECT_EQ(pt[static_cast<size_t>(k)], p[static_cast<size_t>(k)]);
            EXPECT_EQ(pw[static_cast<size_t>(k)], p[static_cast<size_t>(k)]);
        }
        expectNear(angular(twist({p[0], p[1], p[2]}, {p[3], p[4], p[5]})), {p[0], p[1], p[2]}, 0);
        expectNear(force(wrench({p[0], p[1], p[2]}, {p[3], p[4], p[5]})), {p[3], p[4], p[5]}, 0);
    }
}

TEST(RoundTrips, ExpLog) {
    Random rnd(34);
    for (int i = 0; i < 1000; ++i) {
        // Half-angles below pi/2 (turns below pi) so that log returns the same bivector.
        Twist B = rnd.any<Twist>(0.85);
        if (i % 5 == 0) B = 1e-7 * B;
        if (i % 5 == 1) B.e12 = B.e13 = B.e23 = 0;
        const Twist L = log(exp(B));
        ASSERT_LT(relDiff(mv(L), mv(B), 1e-3), 1e-11) << "trial " << i;
    }
    for (int i = 0; i < 1000; ++i) {
        const Motor M = rnd.motor();
        const Motor E = exp(log(M));
        const double sign = (E.s * M.s < 0) ? -1.0 : 1.0;
        ASSERT_LT(relDiff(mv(E), sign * mv(M)), 1e-12) << "trial " << i;
    }
    // Exactly zero rotation, and the identity.
    const Motor T = exp(twist({0, 0, 0}, {1, 2, 3}));
    EXPECT_EQ(T.s, 1.0);
    const Twist L0 = log(Motor{});
    EXPECT_EQ(mv(L0).maxAbs(), 0.0);
}

TEST(RoundTrips, ExpIsContinuousAcrossTheSeriesSwitch) {
    const Vec3 n = (1.0 / std::sqrt(3.0)) * Vec3{1, 1, 1};
    for (double theta : {0.0, 1e-12, 1e-8, 1e-4, 0.9999999e-3, 1e-3, 0.05, 0.0999999, 0.1, 0.1000001, 0.5, 1.0}) {
        const Twist B = twist(2 * theta * n, {0.4, -0.1, 0.9});
        ASSERT_LT(relDiff(mv(exp(B)), expSeries(mv(B))), 1e-14) << "theta " << theta;
    }
}

TEST(Normalise, RestoresUnitMotor) {
    Random rnd(35);
    for (int i = 0; i < 100; ++i) {
        Motor M = rnd.motor();
        M.s *= 1.01;
        M.e2inf += 0.01;
        M.e123inf += 0.02;
        const Motor U = normalised(M);
        const Multivector mm = gp(mv(U), reverse(mv(U)));
        EXPECT_LT(relDiff(mm, Multivector::scalar(1.0)), 1e-13);
    }
}

TEST(Distances, PlanePointSphere) {
    // A plane tilted about a non-coordinate axis.
    const Vec3 n = apply(rotor({1, 2, 0.5}, 0.7), Vec3{0, 0, 1});
    const Plane pl = plane(3.0 * n, 3.0 * 0.25);  // x . n = 0.25, given unnormalised
    Random rnd(36);
    for (int i = 0; i < 100; ++i) {
        const Vec3 x = rnd.vec3(4);
        EXPECT_NEAR(signedDistance(pl, x), dot(x, n) - 0.25, 1e-14);
        EXPECT_NEAR(kernels::planePointDistance(pl, point(x)), dot(x, n) - 0.25, 1e-14);  // eq. (19)
        const Vec3 c = rnd.vec3(2);
        const double r = 0.1 + rnd.uniform(0, 1);
        EXPECT_NEAR(signedDistance(x, sphere(c, r)), dist(x, c) - r, 1e-12);
        const Vec3 c2 = rnd.vec3(2);
        const double r2 = 0.1 + rnd.uniform(0, 1);
        EXPECT_NEAR(signedDistance(sphere(c, r), sphere(c2, r2)), dist(c, c2) - r - r2, 1e-12);
    }
    // Inside is negative; a point on a sphere is at zero.
    EXPECT_NEAR(signedDistance(Vec3{0, 0, 0.5}, sphere({0, 0, 0}, 1)), -0.5, 1e-15);
    EXPECT_NEAR(signedDistance(Vec3{0, 1, 0}, sphere({0, 0, 0}, 1)), 0.0, 1e-15);
    EXPECT_NEAR(center(sphere({1, 2, 3}, 2)).y, 2.0, 1e-15);
    EXPECT_NEAR(radiusSquared(sphere({1, 2, 3}, 2)), 4.0, 1e-14);
}

TEST(Elements, OpnsAndIpnsFormsAgree) {
    Random rnd(37);
    for (int i = 0; i < 50; ++i) {
        const Vec3 a = rnd.vec3(2), b = rnd.vec3(2), c = rnd.vec3(2), d = rnd.vec3(2);
        const Point A = point(a), B = point(b), C = point(c), D = point(d);
        // Line: a third point on it is in its OPNS; in IPNS form the inner product vanishes.
        const LineOpns L = lineThrough(A, B);
        const Point onLine = point(a + 0.37 * (b - a));
        EXPECT_LT(op(mv(onLine), mv(L)).maxAbs(), 1e-12 * std::max(1.0, mv(L).maxAbs()));
        EXPECT_GT(op(mv(C), mv(L)).maxAbs(), 1e-6);
        EXPECT_LT(ip(mv(onLine), mv(toIpns(L))).maxAbs(), 1e-12 * std::max(1.0, mv(L).maxAbs()));
        // Point pair: both points lie on it.
        const PointPair pp = toIpns(pointPairOf(A, B));
        EXPECT_LT(ip(mv(A), mv(pp)).maxAbs(), 1e-12 * std::max(1.0, mv(pp).maxAbs()));
        EXPECT_LT(ip(mv(B), mv(pp)).maxAbs(), 1e-12 * std::max(1.0, mv(pp).maxAbs()));
        // Sphere through four points: its IPNS form has the circumcentre and radius.
        const Sphere S = toIpns(sphereThrough(A, B, C, D));
        const Vec3 cs = center(S);
        const double r = std::sqrt(radiusSquared(S));
        EXPECT_NEAR(dist(a, cs), r, 1e-8 * std::max(1.0, r));
        EXPECT_NEAR(dist(d, cs), r, 1e-8 * std::max(1.0, r));
        // Plane through three points.
        const Plane pl = toIpns(planeThrough(A, B, C));
        const Plane pn = plane({pl.e1, pl.e2, pl.e3}, pl.einf);
        EXPECT_NEAR(signedDistance(pn, a), 0.0, 1e-10);
        EXPECT_NEAR(signedDistance(pn, c), 0.0, 1e-10);
        EXPECT_GT(std::abs(signedDistance(pn, d)), 1e-6);
        // Circle through three points contains a fourth point of it only if on it.
        const CircleOpns Z = circleThrough(A, B, C);
        EXPECT_LT(op(mv(A), mv(Z)).maxAbs(), 1e-12 * std::max(1.0, mv(Z).maxAbs()));
        EXPECT_GT(op(mv(D), mv(Z)).maxAbs(), 1e-8);
        // IPNS constructions of Table 1 agree with the OPNS ones up to scale: line of two planes.
        const Plane p1 = plane(cross(b - a, c - a), dot(cross(b - a, c - a), a));
        const Plane p2 = plane(cross(b - a, d - a), dot(cross(b - a, d - a), a));
        const Line L2 = line(p1, p2);
        EXPECT_LT(ip(mv(onLine), mv(L2)).maxAbs(), 1e-10);
        EXPECT_LT(relDiff(mv(toIpns(toOpns(L2))), mv(L2)), 1e-15);  // the dual's round trip
    }
}

TEST(Elements, MotorsMoveEveryElementRigidly) {
    Random rnd(38);
    for (int i = 0; i < 50; ++i) {
        const Motor M = rnd.motor();
        const Vec3 c = rnd.vec3(2), x = rnd.vec3(2), y = rnd.vec3(2);
        const Sphere S = apply(M, sphere(c, 0.8));
        expectNear(center(S), apply(M, c), 1e-12);
        EXPECT_NEAR(radiusSquared(S), 0.64, 1e-12);
        const Plane pl = plane(rnd.unitVec3(), 0.3);
        EXPECT_NEAR(signedDistance(apply(M, pl), apply(M, x)), signedDistance(pl, x), 1e-12);
        const Point P = apply(M, point(x));
        expectNear(euclidean(P), apply(M, x), 1e-12);
        const LineOpns L = apply(M, lineThrough(point(x), point(y)));
        const Point mid = point(apply(M, 0.5 * (x + y)));
        EXPECT_LT(op(mv(mid), mv(L)).maxAbs(), 1e-10);
        const PointPairOpns pp = apply(M, pointPairOf(point(x), point(y)));
        EXPECT_LT(op(mv(point(apply(M, x))), mv(pp)).maxAbs(), 1e-10);
    }
}

// Kabsch by SVD: the reference for the best rotor.
Eigen::Matrix3d kabsch(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (size_t k = 0; k < a.size(); ++k)
        H += Eigen::Vector3d(a[k].x, a[k].y, a[k].z) * Eigen::Vector3d(b[k].x, b[k].y, b[k].z).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const double d = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
    return svd.matrixV() * Eigen::Vector3d(1, 1, d).asDiagonal() * svd.matrixU().transpose();
}

TEST(BestRotor, MatchesPolarDecomposition) {
    Random rnd(39);
    for (int i = 0; i < 200; ++i) {
        const Rotor R = rotor(rnd.unitVec3(), rnd.uniform(-M_PI, M_PI));
        std::vector<Vec3> a, b;
        for (int k = 0; k < 4; ++k) {
            a.push_back(rnd.vec3());
            b.push_back(apply(R, a.back()) + rnd.vec3(0.05));  // a deformed frame
        }
        const Rotor fit = bestRotor(a.data(), b.data(), nullptr, 4);
        const auto m = toMatrix(fit);
        const Eigen::Matrix3d K = kabsch(a, b);
        for (int r = 0; r < 3; ++r)
            for (int col = 0; col < 3; ++col) ASSERT_NEAR(m[static_cast<size_t>(3 * r + col)], K(r, col), 1e-9);
    }
}

TEST(BestRotor, DegenerateAndInvertedFrames) {
    // Nothing to fit: the identity.
    const Rotor id = bestRotor(nullptr, nullptr, nullptr, 0);
    EXPECT_EQ(id.s, 1.0);
    const Vec3 zero[2] = {{0, 0, 0}, {0, 0, 0}};
    EXPECT_EQ(bestRotor(zero, zero, nullptr, 2).s, 1.0);
    // Collinear: the line is mapped right.
    const Vec3 from[2] = {{1, 0, 0}, {2, 0, 0}}, to[2] = {{0, 1, 0}, {0, 2, 0}};
    const Rotor R = bestRotor(from, to, nullptr, 2);
    expectNear(apply(R, Vec3{1, 0, 0}), Vec3{0, 1, 0}, 1e-12);
    // Inverted (reflected) frame: still a proper, finite rotation.
    const Vec3 a[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, b[3] = {{-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
    const Rotor Ri = bestRotor(a, b, nullptr, 3);
    EXPECT_TRUE(std::isfinite(Ri.s) && std::isfinite(Ri.e12) && std::isfinite(Ri.e13) && std::isfinite(Ri.e23));
    EXPECT_NEAR(Ri.s * Ri.s + Ri.e12 * Ri.e12 + Ri.e13 * Ri.e13 + Ri.e23 * Ri.e23, 1.0, 1e-12);
    // Weights: a zero weight ignores a pair.
    const Vec3 fw[2] = {{1, 0, 0}, {0, 0, 1}}, tw[2] = {{0, 1, 0}, {5, 5, 5}};
    const double w[2] = {1.0, 0.0};
    expectNear(apply(bestRotor(fw, tw, w, 2), Vec3{1, 0, 0}), Vec3{0, 1, 0}, 1e-12);
}

template <class E, class F>
void expectThrowMentioning(F f, const std::string& what) {
    try {
        f();
        ADD_FAILURE() << "no exception; expected one mentioning '" << what << "'";
    } catch (const E& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

TEST(BadInput, IsRejectedWithAMessage) {
    const double nan = std::nan(""), inf = INFINITY;
    expectThrowMentioning<std::invalid_argument>([] { rotor({0, 0, 0}, 1.0); }, "axis has zero length");
    expectThrowMentioning<std::invalid_argument>([&] { rotor({nan, 0, 1}, 1.0); }, "axis is not finite");
    expectThrowMentioning<std::invalid_argument>([&] { rotor({0, 0, 1}, inf); }, "angle is not finite");
    expectThrowMentioning<std::invalid_argument>([] { plane({0, 0, 0}, 1.0); }, "normal has zero length");
    expectThrowMentioning<std::invalid_argument>([&] { plane({0, 1, 0}, nan); }, "distance is not finite");
    expectThrowMentioning<std::invalid_argument>([&] { point({0, inf, 0}); }, "x is not finite");
    expectThrowMentioning<std::invalid_argument>([&] { translator({nan, 0, 0}); }, "translation is not finite");
    expectThrowMentioning<std::invalid_argument>([] { sphere({0, 0, 0}, -1.0); }, "radius is negative");
    expectThrowMentioning<std::invalid_argument>([] { euclidean(Point{1, 2, 3, 4, 0}); }, "at infinity");
    expectThrowMentioning<std::invalid_argument>([] { screwMotion({0, 0, 0}, {0, 0, 0}, 1, 0); }, "axis");
    expectThrowMentioning<std::invalid_argument>([] { twistOfScrew({0, 0, 0}, {0, 0, 0}, 0, 1); }, "axis");
    expectThrowMentioning<std::invalid_argument>([] { normalised(Motor{0, 0, 0, 0, 1, 0, 0, 0}); }, "no rotational part");
    expectThrowMentioning<std::domain_error>([&] { exp(Twist{nan, 0, 0, 0, 0, 0}); }, "not finite");
    expectThrowMentioning<std::domain_error>([&] { log(Motor{inf, 0, 0, 0, 0, 0, 0, 0}); }, "not finite");
    expectThrowMentioning<std::domain_error>([] { log(Motor{0, 0, 0, 0, 1, 0, 0, 0}); }, "no rotational part");
    const Vec3 bad[1] = {{nan, 0, 0}}, good[1] = {{1, 0, 0}};
    expectThrowMentioning<std::invalid_argument>([&] { bestRotor(bad, good, nullptr, 1); }, "not finite");
    // Imaginary spheres have no signed distance.
    const Sphere imaginary{0, 0, 0, 0.5, 1};  // r^2 = -1
    expectThrowMentioning<std::invalid_argument>([&] { signedDistance(Vec3{1, 0, 0}, imaginary); }, "imaginary");
}

}  // namespace
}  // namespace cga::test

namespace cga::test {
namespace {

// Polar rotation by SVD (the reference): U V^T with the sign fixed to a proper rotation.
Eigen::Matrix3d polarBySvd(const Eigen::Matrix3d& A) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const double d = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    return svd.matrixU() * Eigen::Vector3d(1, 1, d).asDiagonal() * svd.matrixV().transpose();
}

TEST(PolarRotor, MatchesThePolarDecompositionBySvd) {
    Random rnd(40);
    int illConditioned = 0;
    for (int i = 0; i < 500; ++i) {
        // A deformation gradient: a rotation (any angle, up to a half turn) times a stretch.
        const Rotor R = rotor(rnd.unitVec3(), rnd.uniform(-M_PI, M_PI));
        const auto m = toMatrix(R);
        Eigen::Matrix3d Rm;
        Rm << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
        Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
        for (int r = 0; r < 3; ++r)
            for (int c = r; c < 3; ++c) S(r, c) = S(c, r) = S(r, c) + 0.3 * rnd.uniform();
        if (i % 5 == 0) S.col(0) *= -1;  // an inverted element
        const Eigen::Matrix3d A = Rm * S;
        std::array<double, 9> a;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) a[static_cast<size_t>(3 * r + c)] = A(r, c);
        const auto got = toMatrix(polarRotor(a));  // cold start from the identity
        const Eigen::Matrix3d want = polarBySvd(A);
        double err = 0;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) err = std::max(err, std::abs(got[static_cast<size_t>(3 * r + c)] - want(r, c)));
        // Where two singular values of an inverted A are near-equal the proper rotation is
        // ill-conditioned; the objective trace(R^T A) must still match.
        if (err > 1e-8) {
            const Eigen::Matrix3d G = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(got.data());
            EXPECT_NEAR((G.transpose() * A).trace(), (want.transpose() * A).trace(), 1e-9) << "case " << i;
            ++illConditioned;
        }
    }
    EXPECT_LT(illConditioned, 25);
}

TEST(PolarRotor, HalfTurnDegenerateAndNonFinite) {
    // A half turn from a cold start sits on the iteration's saddle: Horn's method takes over.
    const auto half = toMatrix(rotor({0.3, -1, 0.5}, M_PI));
    const auto got = toMatrix(polarRotor(half));
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(got[static_cast<size_t>(k)], half[static_cast<size_t>(k)], 1e-9);
    // Zero: the warm start comes back; rank-deficient: a finite rotation.
    const Rotor start = rotor({1, 0, 0}, 0.4);
    EXPECT_EQ(polarRotor({0, 0, 0, 0, 0, 0, 0, 0, 0}, start).s, start.s);
    const Rotor flat = polarRotor({1, 0, 0, 0, 1, 0, 0, 0, 0});
    EXPECT_TRUE(std::isfinite(flat.s) && std::isfinite(flat.e12));
    EXPECT_NEAR(flat.s, 1.0, 1e-12);
    EXPECT_THROW(polarRotor({std::nan(""), 0, 0, 0, 1, 0, 0, 0, 1}), std::invalid_argument);
    // Warm-started 1 mrad off with few iterations allowed: exact to round-off, by Newton or, if
    // those do not converge, by Horn's method.
    const auto A = toMatrix(rotor({1, 2, 3}, 1.0));
    const Rotor near = rotor({1, 2, 3}, 0.999);
    for (int iterations : {1, 2, 3}) {
        const auto got = toMatrix(polarRotor(A, near, iterations));
        for (int k = 0; k < 9; ++k) EXPECT_NEAR(got[static_cast<size_t>(k)], A[static_cast<size_t>(k)], 1e-12);
    }
}

}  // namespace
}  // namespace cga::test
