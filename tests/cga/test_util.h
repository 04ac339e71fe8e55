// Shared helpers of the cga tests: seeded random elements and normwise comparisons.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "cga/elements.h"

namespace cga::test {

/// Deterministic random numbers (fixed seed per test).
class Random {
public:
    explicit Random(uint64_t seed) : m_engine(seed) {}
    /// Uniform in [lo, hi).
    double uniform(double lo = -1.0, double hi = 1.0) {
        // Built from the raw 64-bit draws so the sequence is the same on every standard library.
        return lo + (hi - lo) * (static_cast<double>(m_engine() >> 11) * 0x1.0p-53);
    }
    Vec3 vec3(double scale = 1.0) { return {scale * uniform(), scale * uniform(), scale * uniform()}; }
    Vec3 unitVec3() {
        Vec3 v;
        do v = vec3();
        while (norm(v) < 0.1 || norm(v) > 1.0);
        return (1.0 / norm(v)) * v;
    }
    /// A unit motor: a random rotation (any angle) and translation.
    Motor motor(double translationScale = 2.0) {
        return rigidMotion(rotor(unitVec3(), uniform(-M_PI, M_PI)), vec3(translationScale));
    }
    /// Uniform random coefficients on the blades of T (not necessarily a valid element).
    template <class T>
    T any(double scale = 1.0) {
        Multivector m;
        for (int k = 0; k < kBladeCount; ++k) m[k] = scale * uniform();
        return fromMultivector<T>(m);
    }

private:
    std::mt19937_64 m_engine;
};

/// Normwise relative difference max|a - b| / max(max|b|, floor).
inline double relDiff(const Multivector& a, const Multivector& b, double floor = 1.0) {
    return (a - b).maxAbs() / std::max(b.maxAbs(), floor);
}

inline Multivector mv(const Vec3& v) {
    Multivector m;
    m[1] = v.x;
    m[2] = v.y;
    m[3] = v.z;
    return m;
}

inline Multivector mv(double s) { return Multivector::scalar(s); }

template <class T>
Multivector mv(const T& x) {
    return toMultivector(x);
}

inline double dist(const Vec3& a, const Vec3& b) { return norm(a - b); }

}  // namespace cga::test
