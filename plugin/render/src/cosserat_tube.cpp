// A Cosserat rod's tube for the renderer (cosserat_tube.h).
#include "cosserat_tube.h"

#include <cmath>

#include "cga/elements.h"

namespace cgarods::render_detail {

namespace {

constexpr int kSides = 16;

void push(std::vector<float>& out, const cga::Vec3& p, const cga::Vec3& n, const std::array<float, 3>& c) {
    out.insert(out.end(), {float(p.x), float(p.y), float(p.z), float(n.x), float(n.y), float(n.z), c[0], c[1], c[2]});
}

struct Ring {
    cga::Vec3 centre, axis;
    std::array<cga::Vec3, kSides> point, normal;
};

// The ring of node i: angle phi from the section's y axis towards its z axis.
Ring ring(const CosseratRod& rod, int i) {
    const cga::Motor& M = rod.motors()[static_cast<size_t>(i)];
    const cga::Rotor R = cga::rotorPart(M);
    const cga::Vec3 x = cga::apply(R, {1, 0, 0}), y = cga::apply(R, {0, 1, 0}), z = cga::apply(R, {0, 0, 1});
    const CosseratSection& s = rod.settings().section;
    const double a = 0.5 * s.width(), b = 0.5 * (s.isCircle() ? s.width() : s.height());
    Ring r;
    r.centre = cga::location(M);
    r.axis = x;
    for (int k = 0; k < kSides; ++k) {
        const double phi = 2 * M_PI * (k + 0.5) / kSides, c = std::cos(phi), sn = std::sin(phi);
        r.point[size_t(k)] = r.centre + (a * c) * y + (b * sn) * z;
        const cga::Vec3 n = (c / a) * y + (sn / b) * z;  // the ellipse's normal
        r.normal[size_t(k)] = (1.0 / cga::norm(n)) * n;
    }
    return r;
}

void cap(std::vector<float>& out, const Ring& r, double side, const std::array<float, 3>& colour) {
    const cga::Vec3 n = side * r.axis;
    for (int k = 0; k < kSides; ++k) {
        const size_t a = size_t(k), b = size_t((k + 1) % kSides);
        push(out, r.centre, n, colour);
        push(out, side > 0 ? r.point[a] : r.point[b], n, colour);
        push(out, side > 0 ? r.point[b] : r.point[a], n, colour);
    }
}

}  // namespace

std::vector<float> cosseratTube(const CosseratRod& rod, const std::array<float, 3>& colour, const std::array<float, 3>& stripe) {
    std::vector<float> out;
    out.reserve(size_t(rod.segmentCount()) * kSides * 6 * 9 + 2 * kSides * 3 * 9);
    Ring previous = ring(rod, 0);
    cap(out, previous, -1, colour);
    for (int i = 1; i < rod.nodeCount(); ++i) {
        const Ring next = ring(rod, i);
        for (int k = 0; k < kSides; ++k) {
            const size_t a = size_t(k), b = size_t((k + 1) % kSides);
            // The sides either side of +y (phi = 0) are the stripe.
            const std::array<float, 3>& c = (k == kSides - 1) ? stripe : colour;
            push(out, previous.point[a], previous.normal[a], c);
            push(out, next.point[a], next.normal[a], c);
            push(out, next.point[b], next.normal[b], c);
            push(out, previous.point[a], previous.normal[a], c);
            push(out, next.point[b], next.normal[b], c);
            push(out, previous.point[b], previous.normal[b], c);
        }
        previous = next;
    }
    cap(out, previous, 1, colour);
    return out;
}

}  // namespace cgarods::render_detail
