// A Cosserat rod's contact spheres (private to the Bullet layer): where they are along its
// chords, their share of its mass, its fastest node, and what a sphere found in a substep. The rod's contacts with Bullet objects
// (cosserat_world.cpp) and with other Cosserat rods (cosserat_rod_contacts.cpp) use the same.
#pragma once

#include <algorithm>
#include <cmath>

#include "cga/elements.h"
#include "cgarods/bullet/cosserat_body.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {
namespace detail {

// Spheres per segment, spaced at most the radius apart along the rest chord (a gap between
// neighbours of at most 1 - sqrt(3)/2 = 13% of the radius); the rod's last node has one more.
inline int spheresPerSegment(const CosseratBody& body) {
    return std::max(1, static_cast<int>(std::ceil(body.rod().segmentLength() / body.contactRadius() - 1e-9)));
}

inline int sphereCount(const CosseratBody& body) { return body.rod().segmentCount() * spheresPerSegment(body) + 1; }

// Sphere k's segment s and place u along it: the point (1 - u) x_s + u x_{s+1}.
inline void spherePlace(const CosseratBody& body, int k, int& s, double& u) {
    const int per = spheresPerSegment(body);
    s = std::min(k / per, body.rod().segmentCount() - 1);
    u = double(k - s * per) / per;
}

// The mass of one contact sphere's share of the rod, kg.
inline double sphereMass(const CosseratBody& body) {
    const CosseratRod& rod = body.rod();
    const CosseratSettings& s = rod.settings();
    const double total = s.material.density() * s.section.area() * rod.segmentLength() * rod.segmentCount();
    return total / sphereCount(body);
}

// Bullet's broadphase filtering of two objects (group against mask, both ways).
inline bool filtersPass(const btCollisionObject* a, const btCollisionObject* b) {
    const btBroadphaseProxy *pa = a->getBroadphaseHandle(), *pb = b->getBroadphaseHandle();
    if (!pa || !pb) return false;
    return (pa->m_collisionFilterGroup & pb->m_collisionFilterMask) != 0 &&
           (pb->m_collisionFilterGroup & pa->m_collisionFilterMask) != 0;
}

// A node's world velocity, m/s.
inline cga::Vec3 nodeVelocity(const CosseratRod& rod, size_t i) {
    return cga::apply(cga::rotorPart(rod.motors()[i]), cga::linear(rod.twists()[i]));
}

// The greatest speed of the rod's nodes, m/s.
inline double fastestNode(const CosseratRod& rod) {
    double v = 0;
    for (const cga::Twist& V : rod.twists()) v = std::max(v, cga::norm(cga::linear(V)));
    return v;
}

}  // namespace detail

// What one contact sphere found against one object at the substep's start: a Bullet object, or
// another Cosserat rod's chord (`rod`: the point (1 - otherU) x_s + otherU x_{s+1} of its
// segment otherSegment).
struct CosseratSystem::Found {
    btCollisionObject* object;
    int sphere, segment;
    double u;
    btVector3 point, normal;  // on the object; from the object towards the rod
    double gap;
    double inverseMass = 0, tangentInverseMass = 0;  // the body's reply, its other contacts' included
    bool supported = false;  // Bullet has the body resting against the push (contactReplies)
    bool rod = false;
    int otherSegment = -1;
    double otherU = 0;
};

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
