// Real-time FEM: patch tests, masses, the cantilever against beam theory (both element orders).
#include <cstdio>

#include "rod_test_util.h"

namespace cgarods::test {
namespace {

TEST(Material, RejectsBadValuesNamingTheField) {
    auto expectReject = [](const std::function<void()>& f, const std::string& field) {
        try {
            f();
            ADD_FAILURE() << "accepted a bad " << field;
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
        }
    };
    Material m;
    expectReject([&] { m.setYoungsModulus(0); }, "Material.youngsModulus");
    expectReject([&] { m.setYoungsModulus(-1e6); }, "Material.youngsModulus");
    expectReject([&] { m.setYoungsModulus(std::nan("")); }, "Material.youngsModulus");
    expectReject([&] { m.setPoissonRatio(0.5); }, "Material.poissonRatio");
    expectReject([&] { m.setPoissonRatio(-1.0); }, "Material.poissonRatio");
    expectReject([&] { m.setPoissonRatio(std::nan("")); }, "Material.poissonRatio");
    expectReject([&] { m.setDensity(0); }, "Material.density");
    expectReject([&] { m.setDensity(INFINITY); }, "Material.density");
    expectReject([&] { m.setRayleighDamping(-1, 0); }, "Material.rayleighAlpha");
    expectReject([&] { m.setRayleighDamping(0, -1e-3); }, "Material.rayleighBeta");
    expectReject([&] { m.setRayleighDamping(0, std::nan("")); }, "Material.rayleighBeta");
    // A rejected value leaves the material as it was.
    EXPECT_EQ(m.youngsModulus(), Material().youngsModulus());
    m.setYoungsModulus(2e11).setPoissonRatio(0.49).setDensity(7800).setRayleighDamping(0.1, 1e-4);
    EXPECT_EQ(m.youngsModulus(), 2e11);
    EXPECT_EQ(m.rayleighBeta(), 1e-4);
}

class BothOrders : public ::testing::TestWithParam<ElementOrder> {};

TEST_P(BothOrders, PatchTestUniformStrainIsExact) {
    Beam beam;
    const TetMesh mesh = beam.mesh(GetParam(), 4, 2);
    // Displacement gradient = a symmetric strain tensor: u = eps x.
    const double eps[3][3] = {{1e-3, 2e-4, -3e-4}, {2e-4, -5e-4, 1e-4}, {-3e-4, 1e-4, 7e-4}};
    Eigen::VectorXd u(3 * mesh.nodeCount());
    for (int i = 0; i < mesh.nodeCount(); ++i) {
        const cga::Vec3& x = mesh.nodes[static_cast<size_t>(i)];
        for (int r = 0; r < 3; ++r) u[3 * i + r] = eps[r][0] * x.x + eps[r][1] * x.y + eps[r][2] * x.z;
    }
    Vector6d want;
    want << eps[0][0], eps[1][1], eps[2][2], 2 * eps[0][1], 2 * eps[1][2], 2 * eps[2][0];
    for (int e = 0; e < mesh.elementCount(); ++e) ASSERT_LT((elementStrain(mesh, e, u) - want).norm(), 1e-14) << "element " << e;
    // Interior nodes are in equilibrium: (K u) vanishes there.
    const StiffnessMatrix K = assembleStiffness(mesh, beam.material());
    const Eigen::VectorXd f = K * u;
    const double scale = beam.E * 1e-3 * beam.area();
    int interior = 0;
    for (int i = 0; i < mesh.nodeCount(); ++i) {
        const cga::Vec3& x = mesh.nodes[static_cast<size_t>(i)];
        const bool inside = x.x > 1e-9 && x.x < beam.length - 1e-9 && std::abs(x.y) < 0.05 - 1e-9 && std::abs(x.z) < 0.05 - 1e-9;
        if (!inside) continue;
        ++interior;
        ASSERT_LT(f.segment<3>(3 * i).norm(), 1e-10 * scale) << "node " << i;
    }
    EXPECT_GT(interior, 0);
}

TEST_P(BothOrders, RigidTranslationIsFreeRigidRotationIsNot) {
    Beam beam;
    const TetMesh mesh = beam.mesh(GetParam(), 4, 2);
    const StiffnessMatrix K = assembleStiffness(mesh, beam.material());
    const int n = mesh.nodeCount();
    Eigen::VectorXd t(3 * n), rot(3 * n), stretch(3 * n);
    const cga::Rotor R = cga::rotor({1, 2, 3}, M_PI / 2);
    for (int i = 0; i < n; ++i) {
        const cga::Vec3& x = mesh.nodes[static_cast<size_t>(i)];
        t.segment<3>(3 * i) << 0.3, -0.2, 0.7;
        const cga::Vec3 d = cga::apply(R, x) - x;
        rot.segment<3>(3 * i) << d.x, d.y, d.z;
        stretch.segment<3>(3 * i) << 0.01 * x.x, 0, 0;  // 1% stretch
    }
    const double stretchForce = (K * stretch).norm();
    EXPECT_LT((K * t).norm(), 1e-9 * stretchForce);
    // The linear model's known defect (paper, section 5): a rigid turn strains it.
    const double spurious = (K * rot).norm();
    std::printf("  rigid 90-degree turn: spurious elastic force %.3g N = %.1f x the force of a 1%% stretch\n", spurious,
                spurious / stretchForce);
    EXPECT_GT(spurious, 10.0 * stretchForce);
}

TEST_P(BothOrders, LumpedMassesArePositiveAndSumToTheMass) {
    Beam beam;
    const TetMesh mesh = beam.mesh(GetParam(), 3, 2);
    const std::vector<double> m = lumpedMasses(mesh, beam.rho);
    double total = 0, volume = 0;
    for (double mi : m) {
        EXPECT_GT(mi, 0.0);
        total += mi;
    }
    for (int e = 0; e < mesh.elementCount(); ++e) volume += elementVolume(mesh, e);
    EXPECT_NEAR(volume, beam.length * beam.area(), 1e-12);
    EXPECT_NEAR(total, beam.rho * beam.length * beam.area(), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Fem, BothOrders, ::testing::Values(ElementOrder::Linear, ElementOrder::Quadratic),
                         [](const auto& info) { return info.param == ElementOrder::Linear ? "Linear" : "Quadratic"; });

TEST(Fem, HrzLumpingOfAStraightQuadraticTet) {
    // One straight quadratic element: HRZ gives the corners rho V / 36 and the midside nodes
    // 4 rho V / 27 (row sums would give the corners -rho V / 20).
    TetMesh one;
    one.nodes = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    one.elements = {{0, 1, 2, 3, -1, -1, -1, -1, -1, -1}};
    const TetMesh q = toQuadratic(one);
    const std::vector<double> m = lumpedMasses(q, 6.0);  // rho V = 1
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(m[static_cast<size_t>(i)], 1.0 / 36.0, 1e-14);
    for (int i = 4; i < 10; ++i) EXPECT_NEAR(m[static_cast<size_t>(i)], 4.0 / 27.0, 1e-14);
}

// Static tip deflection of the clamped cantilever under a small tip load, relative to Timoshenko.
double cantileverError(ElementOrder order, int along, int across, int* elements) {
    Beam beam;
    auto settings = std::make_shared<RodSettings>(beam.mesh(order, along, across), beam.material(), Integrator::VerletIC,
                                                  Warping::None);
    const TetMesh& mesh = settings->mesh();
    *elements = mesh.elementCount();
    const std::vector<int> root = nodesWhere(mesh, atRoot());
    FreeSystem sys(*settings, root);
    const double P = -1.0;  // N, along -z
    const Eigen::VectorXd f = sys.restrict(faceLoad(mesh, beam.length, {0, 0, P}));
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(sys.K);
    const Eigen::VectorXd u = sys.expand(ldlt.solve(f));
    const double tip = tipDeflection(mesh, u, beam.length);
    return tip / reference::timoshenkoTipDeflection(beam, P) - 1.0;
}

TEST(Cantilever, TipDeflectionAgainstTimoshenko) {
    struct Row {
        ElementOrder order;
        int along, across;
    };
    const Row rows[] = {{ElementOrder::Linear, 10, 2}, {ElementOrder::Linear, 20, 2}, {ElementOrder::Linear, 40, 4}, {ElementOrder::Linear, 80, 8},
                        {ElementOrder::Quadratic, 5, 1}, {ElementOrder::Quadratic, 10, 1}, {ElementOrder::Quadratic, 20, 2}};
    std::printf("  cantilever 1 x 0.1 x 0.1 m, tip load: error of the tip deflection against Timoshenko\n");
    std::printf("  | order | cells | tetrahedra | error |\n  |---|---|---|---|\n");
    double previous[2] = {-1, -1};
    for (const Row& r : rows) {
        int elements = 0;
        const double err = cantileverError(r.order, r.along, r.across, &elements);
        const int o = r.order == ElementOrder::Linear ? 0 : 1;
        std::printf("  | %s | %dx%dx%d | %d | %+.2f%% |\n", o ? "quadratic" : "linear", r.along, r.across, r.across, elements,
                    100 * err);
        if (previous[o] >= 0) {
            EXPECT_LT(std::abs(err), previous[o]) << "error must fall as the mesh is refined";
        }
        previous[o] = std::abs(err);
        if (o == 1 && elements <= 1000 && r.along >= 20) {
            EXPECT_LT(std::abs(err), 0.03);
        }
    }
    // Linear tetrahedra lock in bending: far off at a size where quadratic ones are close.
    int elements = 0;
    EXPECT_GT(std::abs(cantileverError(ElementOrder::Linear, 20, 2, &elements)), 0.2);
}

TEST(Cantilever, FirstBendingFrequencyAgainstBeamTheory) {
    Beam beam;
    auto settings = std::make_shared<RodSettings>(beam.mesh(ElementOrder::Quadratic, 20, 2), beam.material(),
                                                  Integrator::VerletIC, Warping::None);
    const TetMesh& mesh = settings->mesh();
    ASSERT_LE(mesh.elementCount(), 1000);
    FreeSystem sys(*settings, nodesWhere(mesh, atRoot()));
    // Inverse iteration K x = lambda M x: converges to the lowest mode (first bending).
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(sys.K);
    Eigen::VectorXd x = Eigen::VectorXd::Ones(sys.K.rows());
    double lambda = 0;
    for (int it = 0; it < 200; ++it) {
        const Eigen::VectorXd Mx = sys.M.cwiseProduct(x);  // not aliased with x in the solve
        x = ldlt.solve(Mx);
        x /= std::sqrt(x.dot(sys.M.cwiseProduct(x)));
        const double next = x.dot(sys.K * x);
        if (std::abs(next - lambda) < 1e-12 * next) break;
        lambda = next;
    }
    const double omega = std::sqrt(lambda), want = reference::eulerBernoulliFirstOmega(beam);
    std::printf("  first bending frequency: %.3f Hz (FEM, %d quadratic tets), %.3f Hz (beta1 L = 1.87510): %+.2f%%\n",
                omega / (2 * M_PI), mesh.elementCount(), want / (2 * M_PI), 100 * (omega / want - 1));
    EXPECT_NEAR(omega / want, 1.0, 0.03);
}

}  // namespace
}  // namespace cgarods::test
