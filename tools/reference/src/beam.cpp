// Beam theory of the straight cantilever (see beam.h).
#include "cgarods_reference/beam.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace cgarods::reference {

Material Beam::material() const {
    Material m;
    m.setYoungsModulus(E).setPoissonRatio(nu).setDensity(rho);
    return m;
}

CosseratSettings Beam::cosserat(int segments) const {
    CosseratSettings s;
    s.length = length;
    s.segments = segments;
    s.section = CosseratSection::rectangle(width, height);
    s.material = material();
    return s;
}

TetMesh Beam::mesh(ElementOrder order, int along, int across) const {
    RodMeshSettings s;
    s.length = length;
    s.width = width;
    s.height = height;
    s.cellsAlong = along;
    s.cellsAcross = across;
    s.order = order;
    return generateRod(s);
}

double eulerBernoulliTipDeflection(const Beam& b, double P) {
    return P * b.length * b.length * b.length / (3 * b.E * b.inertia());
}

double eulerBernoulliUniformLoadTipDeflection(const Beam& b, double q) {
    return q * std::pow(b.length, 4) / (8 * b.E * b.inertia());
}

double eulerBernoulliFirstOmega(const Beam& b) {
    const double beta = 1.87510;
    return beta * beta / (b.length * b.length) * std::sqrt(b.E * b.inertia() / (b.rho * b.area()));
}

double timoshenkoTipDeflection(const Beam& b, double P) {
    return P * b.length * b.length * b.length / (3 * b.E * b.inertia()) +
           P * b.length / (b.shearCoefficient() * b.shearModulus() * b.area());
}

double timoshenkoUniformLoadTipDeflection(const Beam& b, double q) {
    return q * std::pow(b.length, 4) / (8 * b.E * b.inertia()) +
           q * b.length * b.length / (2 * b.shearCoefficient() * b.shearModulus() * b.area());
}

double timoshenkoFirstOmega(const Beam& b) {
    // Degrees of freedom per node: deflection w and section rotation phi; node 0 clamped.
    const int elements = 2000, nodes = elements + 1, n = 2 * (nodes - 1);
    const double le = b.length / elements, EI = b.E * b.inertia(), kGA = b.shearCoefficient() * b.shearModulus() * b.area();
    const double rhoA = b.rho * b.area(), rhoI = b.rho * b.inertia();
    std::vector<Eigen::Triplet<double>> kt, mt;
    for (int e = 0; e < elements; ++e) {
        // Bending: EI/le [phi1 phi2] [[1,-1],[-1,1]]; shear, one-point (midpoint) rule on
        // gamma = (w2 - w1)/le - (phi1 + phi2)/2; consistent masses rhoA (w) and rhoI (phi).
        const int dof[4] = {2 * e - 2, 2 * e - 1, 2 * e, 2 * e + 1};  // w1 phi1 w2 phi2 (node e-1 base)
        const double B[4] = {-1 / le, -0.5, 1 / le, -0.5};
        double K[4][4] = {}, M[4][4] = {};
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) K[i][j] = kGA * le * B[i] * B[j];
        K[1][1] += EI / le, K[3][3] += EI / le, K[1][3] -= EI / le, K[3][1] -= EI / le;
        const double mw = rhoA * le / 6, mp = rhoI * le / 6;
        M[0][0] = M[2][2] = 2 * mw, M[0][2] = M[2][0] = mw;
        M[1][1] = M[3][3] = 2 * mp, M[1][3] = M[3][1] = mp;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) {
                if (dof[i] < 0 || dof[j] < 0) continue;  // the clamped node
                kt.emplace_back(dof[i], dof[j], K[i][j]);
                if (M[i][j] != 0) mt.emplace_back(dof[i], dof[j], M[i][j]);
            }
    }
    Eigen::SparseMatrix<double> K(n, n), M(n, n);
    K.setFromTriplets(kt.begin(), kt.end());
    M.setFromTriplets(mt.begin(), mt.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(K);
    if (solver.info() != Eigen::Success) throw std::runtime_error("timoshenkoFirstOmega: factorisation failed");
    Eigen::VectorXd x = Eigen::VectorXd::Ones(n);
    double lambda = 0;
    for (int it = 0; it < 500; ++it) {
        Eigen::VectorXd y = solver.solve(M * x);
        const double next = x.dot(M * x) / y.dot(M * x);  // Rayleigh quotient estimate of omega^2
        x = y / std::sqrt(y.dot(M * y));
        if (it > 10 && std::abs(next - lambda) < 1e-14 * next) {
            lambda = next;
            break;
        }
        lambda = next;
    }
    return std::sqrt(x.dot(K * x) / x.dot(M * x));
}

}  // namespace cgarods::reference
