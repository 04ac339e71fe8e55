// Small helpers that the rod's source files share (private: not installed). Rotors and 3 x 3
// matrices as the rod's step loop uses them, the range check of a node argument, and a
// contact's normal damper.
#pragma once

#include <algorithm>
#include <array>
#include <sstream>
#include <stdexcept>

#include "cga/elements.h"
#include "cgarods/rod/rod.h"

namespace cgarods::detail {

inline cga::Rotor inverse(const cga::Rotor& R) { return {R.s, -R.e12, -R.e13, -R.e23}; }

inline bool isIdentity(const cga::Rotor& R) { return R.s == 1.0 && R.e12 == 0.0 && R.e13 == 0.0 && R.e23 == 0.0; }

// R x ~R; a node's frame is usually not turned, and then this costs a compare.
inline cga::Vec3 turn(const cga::Rotor& R, const cga::Vec3& x) { return isIdentity(R) ? x : cga::apply(R, x); }

// Stops the body's velocity into its supports (BodySupport; rod_contact.cpp).
void holdOnSupports(CouplingBody& body);
// Whether it rests on supports that all stick: the rigid solver holds it where it is.
bool restsOnSupports(const CouplingBody& body);

// m x, for a row-major 3 x 3 matrix m.
inline cga::Vec3 times(const std::array<double, 9>& m, const cga::Vec3& x) {
    return {m[0] * x.x + m[1] * x.y + m[2] * x.z, m[3] * x.x + m[4] * x.y + m[5] * x.z,
            m[6] * x.x + m[7] * x.y + m[8] * x.z};
}

// m^T x.
inline cga::Vec3 timesTransposed(const std::array<double, 9>& m, const cga::Vec3& x) {
    return {m[0] * x.x + m[3] * x.y + m[6] * x.z, m[1] * x.x + m[4] * x.y + m[7] * x.z,
            m[2] * x.x + m[5] * x.y + m[8] * x.z};
}

// The rotation extraction of one step: warm-started, so a few Newton iterations at most.
constexpr int kRotationIterations = 8;

// Throws std::invalid_argument "Rod::<fn>: node <node> out of range [0, n - 1]".
inline void requireNode(const Rod& rod, int node, const char* fn) {
    if (node < 0 || node >= rod.nodeCount()) {
        std::ostringstream msg;
        msg << "Rod::" << fn << ": node " << node << " out of range [0, " << rod.nodeCount() - 1 << "]";
        throw std::invalid_argument(msg.str());
    }
}

// A contact's normal damper at depth eps (> 0: touching) and normal speed vn (< 0: closing),
// eq. (20)'s c grown over `ramp` m from first touch (ImplicitSettings::contactDampingDepth; 0:
// eq. 20's c at any depth): the coefficient c min(1, eps / ramp), and the spring that the ramp
// adds to Newton's matrix below its end, d(-c (eps / ramp) vn) / d eps = -c vn / ramp while
// closing (none while parting: A stays positive definite).
struct NormalDamper {
    double damping = 0;     // N s/m
    double stiffening = 0;  // N/m
};
inline NormalDamper normalDamper(double c, double eps, double vn, double ramp) {
    if (!(ramp > 0) || eps >= ramp) return {c, 0.0};
    return {c * std::max(0.0, eps) / ramp, std::max(0.0, -c * vn / ramp)};
}

}  // namespace cgarods::detail

namespace cgarods::detail {

// out += Ra B Rb^T for 3 x 3 blocks (row-major): a block of K turned by the rotations of its row
// and its column, as the warped K_R = R K R^T assembles.
inline void addTurnedBlock(double* out, const std::array<double, 9>& Ra, const double* B, const std::array<double, 9>& Rb) {
    double T[9];  // B Rb^T
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
            double t = 0;
            for (int q = 0; q < 3; ++q) t += B[3 * r + q] * Rb[static_cast<size_t>(3 * c + q)];
            T[3 * r + c] = t;
        }
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
            double t = 0;
            for (int q = 0; q < 3; ++q) t += Ra[static_cast<size_t>(3 * r + q)] * T[3 * q + c];
            out[3 * r + c] += t;
        }
}

}  // namespace cgarods::detail
