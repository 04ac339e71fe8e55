// Shared set-ups of the Bullet plugin tests: the shared scene (a RodDynamicsWorld with owned shapes
// and bodies), and the soft rubber-like rod most tests drop.
#pragma once

#include <gtest/gtest.h>

#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <memory>
#include <vector>

#include "cgarods/bullet/rod_world.h"
#include "cgarods_bullet_scene/scene.h"
#include "cgarods_reference/nodes.h"

namespace cgarods::test {

inline cga::Vec3 v3(const btVector3& v) { return {double(v.x()), double(v.y()), double(v.z())}; }
inline btVector3 toBtVector(const cga::Vec3& v) { return btVector3(btScalar(v.x), btScalar(v.y), btScalar(v.z)); }

/// The usual Bullet set-up around a RodDynamicsWorld (tools/bullet_scene, shared with the tools).
using bullet_scene::Scene;

/// A soft rod (E = 1e6 Pa, like rubber; rho 1000; Rayleigh damping alpha 2/s, beta 1e-4 s) of
/// quadratic elements along +x, centred on its placement, cells x 1 x 1 hexahedra (by default).
inline std::shared_ptr<RodSettings> softRod(double length = 0.6, double thickness = 0.04, int cells = 6,
                                            Integrator integrator = Integrator::VerletIC,
                                            Warping warping = Warping::None, double E = 1e6, double beta = 1e-4,
                                            double alpha = 2.0, ElementOrder order = ElementOrder::Quadratic,
                                            int cellsAcross = 1) {
    RodMeshSettings m;
    m.length = length;
    m.width = m.height = thickness;
    m.cellsAlong = cells;
    m.cellsAcross = cellsAcross;
    m.order = order;
    TetMesh mesh = generateRod(m);
    for (cga::Vec3& x : mesh.nodes) x.x -= 0.5 * length;  // centred
    Material mat;
    mat.setYoungsModulus(E).setPoissonRatio(0.3).setDensity(1000).setRayleighDamping(alpha, beta);
    return std::make_shared<RodSettings>(std::move(mesh), mat, integrator, warping);
}

inline btTransform at(double x, double y, double z, const btQuaternion& q = btQuaternion::getIdentity()) {
    return btTransform(q, btVector3(btScalar(x), btScalar(y), btScalar(z)));
}

/// Lowest and highest z of a rod's nodes.
inline std::pair<double, double> zRange(const Rod& rod) {
    double lo = INFINITY, hi = -INFINITY;
    for (const cga::Vec3& x : rod.positions()) lo = std::min(lo, x.z), hi = std::max(hi, x.z);
    return {lo, hi};
}

/// Nodes of a rod whose rest position satisfies `pred` (cgarods_reference/nodes.h).
using reference::restNodesWhere;

/// Linear and angular momentum (about the origin) of a rod's nodes (their spins are never driven
/// by contact, so they are left out) and of rigid bodies.
struct Momentum {
    cga::Vec3 linear{0, 0, 0}, angular{0, 0, 0};
    void add(const Rod& rod) {
        for (int i = 0; i < rod.nodeCount(); ++i) {
            const cga::Vec3 p = rod.settings().masses()[static_cast<size_t>(i)] * rod.velocity(i);
            linear = linear + p;
            angular = angular + cga::cross(rod.position(i), p);
        }
    }
    void add(const btRigidBody& b) {
        const cga::Vec3 p = (1.0 / double(b.getInvMass())) * v3(b.getLinearVelocity());
        linear = linear + p;
        btMatrix3x3 inertia = b.getInvInertiaTensorWorld().inverse();
        angular = angular + cga::cross(v3(b.getCenterOfMassPosition()), p) + v3(inertia * b.getAngularVelocity());
    }
};

/// Mean position of a rod's nodes.
inline cga::Vec3 meanPosition(const Rod& rod) {
    cga::Vec3 s{0, 0, 0};
    for (const cga::Vec3& x : rod.positions()) s = s + x;
    return (1.0 / rod.nodeCount()) * s;
}

}  // namespace cgarods::test
