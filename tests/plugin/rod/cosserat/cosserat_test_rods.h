// The Cosserat tests' rods: the reference beams of tools/reference as Cosserat rods, and a
// circular rod of a given material.
#pragma once

#include "cgarods/rod/cosserat.h"
#include "cgarods_reference/beam.h"

namespace cgarods::test {

/// A reference beam (rectangular section, its E, nu, rho) as a Cosserat rod of `segments`
/// segments along +x, clamped at x = 0.
inline CosseratRod cosseratCantilever(const reference::Beam& b, int segments) {
    CosseratRod rod(b.cosserat(segments));
    rod.clamp(0);
    return rod;
}

/// A circular rod's settings: length, segments, diameter, E and density (nu 0.3).
inline CosseratSettings circularRod(double length, int segments, double diameter, double E, double rho) {
    CosseratSettings s;
    s.length = length;
    s.segments = segments;
    s.section = CosseratSection::circle(diameter);
    s.material.setYoungsModulus(E).setPoissonRatio(0.3).setDensity(rho);
    return s;
}

}  // namespace cgarods::test
