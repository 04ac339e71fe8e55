// The elastic models' tangent stiffness against central differences of their own forces: the
// exact corotational tangent (PerElement, rotations differentiated) matches them to round-off,
// K_R alone does not (what made large-rotation Newton solves converge linearly).
#include <cmath>
#include <random>

#include "../../../../plugin/rod/src/elastic_model.h"
#include "../rod_test_util.h"

namespace cgarods::test {
namespace {

// The nodes bent into an arc of 1 rad about z, turned 70 degrees about (1, 1, 1), shaken by
// 1 mm: far from rest and from any axis.
std::vector<cga::Vec3> deformed(const TetMesh& mesh) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> shake(-1e-3, 1e-3);
    const cga::Rotor turn = cga::rotor(cga::Vec3{1, 1, 1}, 70.0 * M_PI / 180.0);
    std::vector<cga::Vec3> x;
    for (const cga::Vec3& X : mesh.nodes) {
        const double radius = 1.0, angle = X.x / radius;  // arc length along x
        const cga::Vec3 bent{(radius - X.y) * std::sin(angle), radius - (radius - X.y) * std::cos(angle), X.z};
        x.push_back(cga::apply(turn, bent) + cga::Vec3{shake(rng), shake(rng), shake(rng)});
    }
    return x;
}

struct TangentError {
    double exact = 0, heldRotations = 0;  // largest |df/dx d + K d| / |K d| over the directions
};

TangentError tangentError(ElementOrder order) {
    Beam beam;
    RodSettings settings(beam.mesh(order, 8, 2), beam.material(), Integrator::Implicit, Warping::PerElement);
    const TetMesh& mesh = settings.mesh();
    const size_t n = mesh.nodes.size();
    auto model = makeElasticModel(settings, mesh.nodes, cga::Rotor{});
    const std::vector<cga::Motor> screws(n);
    const std::vector<cga::Vec3> v(n), x = deformed(mesh);
    std::vector<cga::Vec3> f(n), fPlus(n), fMinus(n);
    // Converge the warm-started rotations at x first.
    for (int k = 0; k < 4; ++k) model->forces({screws, x, v}, 0.0, f, nullptr, true);
    std::vector<double> exact, held;
    {
        const double* t = model->tangent({screws, x, v}, true);
        exact.assign(t, t + model->pattern().values().size());
        t = model->tangent({screws, x, v}, false);
        held.assign(t, t + model->pattern().values().size());
    }
    std::mt19937 rng(3);
    std::normal_distribution<double> normal;
    TangentError worst;
    const double h = 1e-7;
    for (int trial = 0; trial < 4; ++trial) {
        std::vector<double> d(3 * n), Kd(3 * n), Kd0(3 * n);
        for (double& di : d) di = normal(rng);
        std::vector<cga::Vec3> xp = x, xm = x;
        for (size_t i = 0; i < n; ++i) {
            const cga::Vec3 di{d[3 * i], d[3 * i + 1], d[3 * i + 2]};
            xp[i] = x[i] + h * di;
            xm[i] = x[i] - h * di;
        }
        // From the rotations at x, iterated to convergence at each side.
        for (int k = 0; k < 3; ++k) model->forces({screws, xp, v}, 0.0, fPlus, nullptr, true);
        for (int k = 0; k < 6; ++k) model->forces({screws, xm, v}, 0.0, fMinus, nullptr, true);
        model->pattern().multiply(d.data(), Kd.data(), exact.data());
        model->pattern().multiply(d.data(), Kd0.data(), held.data());
        double e = 0, e0 = 0, scale = 0;
        for (size_t i = 0; i < n; ++i) {
            const cga::Vec3 df = (0.5 / h) * (fPlus[i] - fMinus[i]);
            const cga::Vec3 k{Kd[3 * i], Kd[3 * i + 1], Kd[3 * i + 2]}, k0{Kd0[3 * i], Kd0[3 * i + 1], Kd0[3 * i + 2]};
            e = std::max(e, cga::norm(df + k));
            e0 = std::max(e0, cga::norm(df + k0));
            scale = std::max(scale, cga::norm(k));
        }
        worst.exact = std::max(worst.exact, e / scale);
        worst.heldRotations = std::max(worst.heldRotations, e0 / scale);
        for (int k = 0; k < 6; ++k) model->forces({screws, x, v}, 0.0, f, nullptr, true);
    }
    return worst;
}

TEST(Tangent, ExactCorotationalTangentMatchesTheForcesDerivative) {
    for (ElementOrder order : {ElementOrder::Linear, ElementOrder::Quadratic}) {
        const TangentError e = tangentError(order);
        std::printf("%s elements: exact tangent error %.2e, K_R alone %.2e\n",
                    order == ElementOrder::Linear ? "linear" : "quadratic", e.exact, e.heldRotations);
        EXPECT_LT(e.exact, 1e-5);
        EXPECT_GT(e.heldRotations, 100 * e.exact);
    }
}

}  // namespace
}  // namespace cgarods::test
