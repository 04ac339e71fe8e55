// Contacts between Cosserat rods (cosserat_body.h). Each contact sphere of one rod against the
// other rod's chords (the nearest point of its polyline: sphere against capsule chain) within
// the look-ahead. Of a pair, the rod stepped later in the substep takes the contacts in its
// step, against the earlier rod where that rod's step has just taken it (its chord moving at
// its end velocity: an obstacle that has already moved, so it does not yield in the step); the
// earlier rod gets the opposite impulses at its next step's start (staggered: momentum passes
// exactly, one substep late). Both rods' own elasticity then answers the push inside their own
// implicit steps: a soft rod pushed at two nodes alone, in the same step, bent round the other
// and fell through it.
#include <algorithm>
#include <cmath>

#include "convert.h"
#include "cosserat_spheres.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

using namespace detail;

namespace {

bool inBox(const cga::Vec3& x, const cga::Vec3& lo, const cga::Vec3& hi) {
    return x.x >= lo.x && x.y >= lo.y && x.z >= lo.z && x.x <= hi.x && x.y <= hi.y && x.z <= hi.z;
}

}  // namespace

void CosseratSystem::collideRods(CosseratBody& a, CosseratBody& b, double dt, std::vector<Found>& found) const {
    const double ra = a.contactRadius(), rb = b.contactRadius();
    const double ahead = 0.25 * std::min(ra, rb) + (a.m_fastest + b.m_fastest) * dt;
    // The nodes' boxes, kept by each rod (boxNodes, at the substep's start and after its step),
    // grown by the radii and the look-ahead.
    const cga::Vec3 growA{ra + ahead, ra + ahead, ra + ahead}, growB{rb, rb, rb};
    const cga::Vec3 alo = a.m_nodesMin - growA, ahi = a.m_nodesMax + growA;
    const cga::Vec3 blo = b.m_nodesMin - growB, bhi = b.m_nodesMax + growB;
    if (alo.x > bhi.x || alo.y > bhi.y || alo.z > bhi.z || blo.x > ahi.x || blo.y > ahi.y || blo.z > ahi.z) return;
    if (!filtersPass(&a, &b)) return;
    const std::vector<cga::Vec3> x = b.rod().positions(), xa = a.rod().positions();
    const cga::Vec3 grow{ra + ahead, ra + ahead, ra + ahead};
    for (int k = 0; k < sphereCount(a); ++k) {
        int s;
        double u;
        spherePlace(a, k, s, u);
        const cga::Vec3 c = (1 - u) * xa[size_t(s)] + u * xa[size_t(s) + 1];
        if (!inBox(c, blo - grow, bhi + grow)) continue;
        // The nearest point of b's chords.
        double best = INFINITY, bestT = 0;
        int bestSegment = -1;
        for (size_t q = 0; q + 1 < x.size(); ++q) {
            const cga::Vec3 d = x[q + 1] - x[q];
            const double len2 = cga::dot(d, d);
            const double t = len2 > 0 ? std::clamp(cga::dot(c - x[q], d) / len2, 0.0, 1.0) : 0.0;
            const double dist = cga::norm(c - (x[q] + t * d));
            if (dist < best) best = dist, bestT = t, bestSegment = static_cast<int>(q);
        }
        const double gap = best - ra - rb;
        if (bestSegment < 0 || gap > ahead || !(best > 1e-9)) continue;
        const size_t q = static_cast<size_t>(bestSegment);
        const cga::Vec3 p = x[q] + bestT * (x[q + 1] - x[q]);
        const cga::Vec3 n = (1.0 / best) * (c - p);
        Found f{&b, k, s, u, toBt(p + rb * n), toBt(n), gap};
        f.rod = true;
        f.otherSegment = bestSegment;
        f.otherU = bestT;  // its velocity when this rod steps (otherRodVelocity)
        found.push_back(f);
    }
}

btVector3 CosseratSystem::otherRodVelocity(const Found& f) {
    const CosseratRod& other = CosseratBody::upcast(f.object)->rod();
    const size_t q = static_cast<size_t>(f.otherSegment);
    return toBt((1 - f.otherU) * nodeVelocity(other, q) + f.otherU * nodeVelocity(other, q + 1));
}

void CosseratSystem::pushOtherRod(const Found& f, const btVector3& J) {
    CosseratBody* other = CosseratBody::upcast(f.object);
    if (!other) return;
    other->m_pending.push_back({f.otherSegment, toVec3(-(1 - f.otherU) * J)});
    other->m_pending.push_back({f.otherSegment + 1, toVec3(-f.otherU * J)});
}

void CosseratSystem::applyPending(CosseratBody& rod) {
    if (rod.m_error.empty())
        for (const auto& [node, J] : rod.m_pending) rod.m_rod.applyImpulse(node, J);
    rod.m_pending.clear();
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
