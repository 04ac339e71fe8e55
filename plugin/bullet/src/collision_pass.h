// What the collision passes of one rod against one Bullet object share (private to the plugin):
// RodSystem::collideInto's nodes, triangles and polyhedron features (rod_collision.cpp,
// rod_collision_features.cpp) all read it and add to its contacts.
#pragma once

#include <btBulletDynamicsCommon.h>

#include <vector>

#include "cgarods/bullet/rod_world.h"
#include "contact_cache.h"
#include "contact_rules.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace detail {

struct ObjectPass {
    RodBody& rod;
    const RodContactState& state;
    const btCollisionObjectWrapper* other;
    const btCollisionObject* object;
    const btDispatcherInfo& info;
    double r, ahead;                  // the contact radius, the look-ahead beyond it, m
    cga::Vec3 boxLo, boxHi;           // the object's AABB grown by both
    btTransform toLocal;              // world to the object's frame
    std::vector<double>& gaps;        // each node's least gap to the object (the nodes' pass)
    std::vector<PendingContact>& out;
    bool querying;                    // a query's pass wakes nothing

    // A moving body that touches a sleeping rod wakes it (Bullet wakes a sleeping body that a
    // kinematic one touches in the same way).
    void wake(double distance) const {
        if (distance <= 0 && !querying && !rod.isActive() && object->isActive() && !isFixed(object)) rod.activate();
    }
};

}  // namespace detail
}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
