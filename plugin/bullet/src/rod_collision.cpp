// The rods' collision detection (see rod_world.h): a rod against a Bullet object (its nodes'
// spheres, its surface triangles, a box's corners and edges); a rod against a rod is
// rod_rod_collision.cpp. What it finds waits as the rods' pending contacts for the substep's
// couplings (rod_couplings.cpp).
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btManifoldResult.h>
#include <BulletCollision/CollisionShapes/btTriangleShape.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "cgarods/bullet/rod_world.h"
#include "collision_pass.h"
#include "contact_rules.h"
#include "convert.h"
#include "sphere_query.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

// Whether a triangle's feature at barycentric weights w with gap `gap` is new: nearer, by more
// than `tolerance`, than its corners' contacts make it there (their gaps interpolated). Against
// a round body (no edges, no corners) the triangle is new only where it is nearer than all its
// corners: its surface bulges between nodes but never comes down on a touching corner's
// triangle unseen.
bool isNewFeature(const std::array<double, 3>& cornerGaps, bool round, double tolerance, double gap, const btScalar* w) {
    if (round) return gap < std::min({cornerGaps[0], cornerGaps[1], cornerGaps[2]}) - tolerance;
    return gap < double(w[0]) * cornerGaps[0] + double(w[1]) * cornerGaps[1] + double(w[2]) * cornerGaps[2] - tolerance;
}

}  // namespace

namespace detail {

// The point of a rod's surface triangle nearest to x, its barycentric weights (Bullet's
// btVoronoiSimplexSolver::closestPtPointTriangle: Ericson, Real-Time Collision Detection 5.1.5, in
// btScalar), the distance, and the contact normal: from the point towards x, or the triangle's
// outward normal when x is behind it or on it.

SurfacePoint closestOnTriangle(const Rod& rod, const SurfaceTriangle& tri, const cga::Vec3& x) {
    const cga::Vec3 &a = rod.position(tri[0]), &b = rod.position(tri[1]), &c = rod.position(tri[2]);
    const cga::Vec3 ab = b - a, ac = c - a;
    btVoronoiSimplexSolver solver;
    btSubSimplexClosestResult closest;
    solver.closestPtPointTriangle(toBt(x), toBt(a), toBt(b), toBt(c), closest);
    const std::array<double, 3> w{double(closest.m_barycentricCoords[0]), double(closest.m_barycentricCoords[1]),
                                  double(closest.m_barycentricCoords[2])};
    SurfacePoint sp;
    sp.weights = w;
    sp.point = w[0] * a + w[1] * b + w[2] * c;
    cga::Vec3 face = cga::cross(ab, ac);
    const double faceNorm = cga::norm(face);
    face = faceNorm > 0 ? (1.0 / faceNorm) * face : cga::Vec3{0, 0, 1};
    const cga::Vec3 d = x - sp.point;
    const double dist = cga::norm(d);
    const bool behind = cga::dot(d, face) < 0;
    sp.distance = behind ? -dist : dist;
    sp.normal = behind || !(dist > 1e-12) ? face : (1.0 / dist) * d;
    return sp;
}

}  // namespace detail

using namespace detail;

void RodSystem::collide(RodBody& rod, const btCollisionObjectWrapper* other, const btDispatcherInfo& info) {
    // The pair's contacts of an earlier detection in the same substep (an app's own
    // performDiscreteCollisionDetection) are replaced, not added to.
    RodContactState& state = m_cache->of(rod);
    const btCollisionObject* object = other->getCollisionObject();
    auto& pending = state.pending;
    if (!state.firstDetection(object))  // the scan only then: it is O(pending) per pair
        pending.erase(std::remove_if(pending.begin(), pending.end(), [&](const PendingContact& p) { return p.object == object; }),
                      pending.end());
    const size_t first = pending.size();
    collideInto(rod, other, info, pending);
    if (gContactAddedCallback) contactsAdded(rod, other, pending, first);
}

void RodSystem::collideInto(RodBody& rod, const btCollisionObjectWrapper* other, const btDispatcherInfo& info,
                            std::vector<PendingContact>& out) {
    BT_PROFILE("cgarods: rod collision");
    const btCollisionObject* object = other->getCollisionObject();
    const double ahead = lookahead(rod, object, info.m_timeStep);
    const double r = rod.contactRadius();
    btVector3 lo, hi;
    other->getCollisionShape()->getAabb(other->getWorldTransform(), lo, hi);
    const cga::Vec3 grow{r + ahead, r + ahead, r + ahead};
    ObjectPass pass{rod, m_cache->of(rod), other, object, info, r, ahead, toVec3(lo) - grow, toVec3(hi) + grow,
                    object->getWorldTransform().inverse(), m_scratchGaps, out, m_querying};
    if (!nodeContacts(pass)) return;
    // The surface triangles against the object. A plane has none. A triangle mesh or a heightfield
    // meets them by its vertices and edges (as a box by its corners and edges): GJK between a rod
    // triangle and each mesh triangle gives one arbitrary point where they lie flat on each other,
    // and the rod never settled on a mesh with it.
    const btCollisionShape* shape = other->getCollisionShape();
    if (shape->getShapeType() == STATIC_PLANE_PROXYTYPE) return;
    if (shape->isConcave()) {
        collideMeshFeatures(pass, static_cast<const btConcaveShape*>(shape), other->getWorldTransform());
        return;
    }
    if (!triangleContacts(pass)) return;
    // A polyhedron's corners against the triangles: a corner that pokes into the rod's surface
    // presses the triangle it is under (GJK's least separation of a flat triangle and the body
    // may slide the triangle sideways off the corner instead).
    collideCorners(pass, shape, other->getWorldTransform());
}

// Each candidate node's contact sphere against the object (the nodes of the tree's leaves that
// reach into its box; may be none: a fin between nodes), by Bullet's closest-point algorithm for
// the pair (one algorithm serves all the rod's nodes against this object). Each node's least gap
// is kept for the triangles. False when Bullet has no algorithm for the pair.
bool RodSystem::nodeContacts(ObjectPass& pass) {
    const Rod& rodState = pass.rod.rod();
    std::vector<int>& candidates = m_scratchNodes;
    candidates.clear();
    pass.rod.sphereTree().nodesTouchingBox(pass.boxLo, pass.boxHi, pass.r, rodState.positions(), candidates);
    pass.gaps.assign(static_cast<size_t>(rodState.nodeCount()), INFINITY);
    btSphereShape sphere{btScalar(pass.r)};
    btCollisionObject probe;
    probe.setCollisionShape(&sphere);
    btCollisionObjectWrapper probeWrap(nullptr, &sphere, &probe, probe.getWorldTransform(), -1, -1);
    btCollisionAlgorithm* algorithm = m_dispatcher->findAlgorithm(&probeWrap, pass.other, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
    if (!algorithm) return false;
    for (int i : candidates) {
        probe.getWorldTransform().setOrigin(toBt(rodState.position(i)));
        NodeQueryResult result(&probeWrap, pass.other, btScalar(pass.ahead));
        algorithm->processCollision(&probeWrap, pass.other, pass.info, &result);
        for (int k = 0; k < result.count(); ++k) {
            const NodeQueryResult::Hit& h = result.hit(k);
            const double gap = double(h.distance);
            pass.wake(gap);
            pass.gaps[static_cast<size_t>(i)] = std::min(pass.gaps[static_cast<size_t>(i)], gap);
            btVector3 localPoint = pass.toLocal * h.pointOnObject, localNormal = pass.toLocal.getBasis() * h.normal;
            if (k == 0) pass.state.keepContactPlane(pass.object, i, pass.r, localPoint, localNormal);  // in the object's frame
            PendingContact pc{pass.object, i, localPoint, localNormal, nullptr, -1, -1};
            pc.mainPlane = k == 0;
            pass.out.push_back(pc);
        }
    }
    algorithm->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(algorithm);
    return true;
}

// One rod triangle as a Bullet shape, and Bullet's closest-point algorithm of it and the object.
struct RodSystem::TriangleProbe {
    btTriangleShape triangle{btVector3(0, 0, 0), btVector3(1, 0, 0), btVector3(0, 1, 0)};
    btCollisionObject object;
    btCollisionObjectWrapper wrap{nullptr, &triangle, &object, object.getWorldTransform(), -1, -1};
    btCollisionAlgorithm* algorithm = nullptr;
    btVoronoiSimplexSolver barycentric;
    bool compound = false, round = false;
    const btConvexShape* convex = nullptr;
};

// The surface triangles against the object: an edge or corner of it that comes between the nodes
// (a box's edge across a coarse rod, a thin fin, a cone's apex) is nearer to a triangle than to
// any of its corners. A box's features are probed one by one instead (collideCorners: corners,
// edges): GJK's single point per triangle would jump about a face lying flat on it. False when
// Bullet has no algorithm for the pair.
bool RodSystem::triangleContacts(ObjectPass& pass) {
    const btCollisionShape* shape = pass.other->getCollisionShape();
    TriangleProbe probe;
    probe.triangle.setMargin(0);
    probe.object.setCollisionShape(&probe.triangle);
    probe.algorithm = m_dispatcher->findAlgorithm(&probe.wrap, pass.other, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
    if (!probe.algorithm) return false;
    probe.compound = shape->isCompound();
    probe.convex = shape->isConvex() ? static_cast<const btConvexShape*>(shape) : nullptr;
    probe.round = probe.convex && !shape->isPolyhedral();
    const SphereTree& tree = pass.rod.sphereTree();
    if (shape->getShapeType() != BOX_SHAPE_PROXYTYPE)
        tree.query([&](const cga::Vec3& c, double radius) { return sphereTouchesBox(c, radius, pass.boxLo, pass.boxHi); },
                   [&](const SphereTree::Node& leaf) {
                       for (int t = leaf.first; t < leaf.first + leaf.count; ++t) triangleContact(pass, probe, t);
                   });
    probe.algorithm->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(probe.algorithm);
    return true;
}

void RodSystem::triangleContact(ObjectPass& pass, TriangleProbe& probe, int t) {
    const SurfaceTriangle& tri = pass.rod.sphereTree().triangles()[static_cast<size_t>(t)];
    // A feature is new only where the triangle is nearer than its corners' contacts make it (their
    // gaps interpolated at the point, a corner out of reach counting as the look-ahead): a flat
    // face under the triangle is the corners' already.
    std::array<double, 3> cornerGaps;
    for (size_t k = 0; k < 3; ++k) cornerGaps[k] = std::min(double(pass.ahead), pass.gaps[static_cast<size_t>(tri[k])]);
    btVector3 v[3];
    for (int k = 0; k < 3; ++k) v[k] = toBt(pass.rod.rod().position(tri[static_cast<size_t>(k)]));
    btVector3 face = (v[1] - v[0]).cross(v[2] - v[0]);
    if (!(face.length2() > btScalar(0))) return;
    face.normalize();
    // A round body's deepest point through the face (its support point along the inward normal)
    // when it lies over the triangle: the push is then into the face, where GJK/EPA's least
    // separation of a flat triangle may slide it sideways instead. (A polyhedron's support point
    // jumps between its corners as it rocks; its corners are probed one by one.)
    if (probe.round) {
        const btTransform& T = pass.other->getWorldTransform();
        const btVector3 s = T * probe.convex->localGetSupportingVertex(T.getBasis().transpose() * -face);
        btSubSimplexClosestResult bc;
        probe.barycentric.closestPtPointTriangle(s, v[0], v[1], v[2], bc);
        const double height = double(face.dot(s - v[0]));  // < 0: inside
        bool over = true;
        for (int k = 0; k < 3; ++k) over = over && bc.m_barycentricCoords[k] > btScalar(1e-6);
        const double gap = height - pass.r;
        if (over && gap < pass.ahead && height > -0.5 * pass.rod.section()) {
            if (isNewFeature(cornerGaps, true, 0.25 * pass.r, gap, bc.m_barycentricCoords)) {
                pass.wake(gap);
                PendingContact pc{pass.object, tri[0], pass.toLocal * s, pass.toLocal.getBasis() * -face, nullptr, -1, -1};
                pc.triangle = t;
                for (size_t w = 0; w < 3; ++w) pc.weights[w] = double(bc.m_barycentricCoords[w]);
                pass.out.push_back(pc);
            }
            return;
        }
    }
    // The triangle as it is; where its nearest point is a corner (which the node's own contact
    // holds) a second time shrunk by a tenth towards its centre, so that a touching corner does not
    // hide an edge coming down between nodes (GJK reports one nearest point per triangle).
    const btVector3 centre = (v[0] + v[1] + v[2]) / btScalar(3);
    for (int shrink = 0; shrink < 2; ++shrink) {
        const btScalar scale = shrink == 0 ? btScalar(1) : btScalar(0.9);
        for (int k = 0; k < 3; ++k) probe.triangle.m_vertices1[k] = centre + (v[k] - centre) * scale;
        const bool atCorner = gjkTriangleContacts(pass, probe, t, v, face, cornerGaps);
        if (!atCorner || probe.round) break;
    }
}

// The probe triangle's nearest points with the object by Bullet's GJK/EPA, each a contact where it
// is new; whether the nearest point was one of the triangle's corners.
bool RodSystem::gjkTriangleContacts(ObjectPass& pass, TriangleProbe& probe, int t, const btVector3* v, const btVector3& face,
                                    const std::array<double, 3>& cornerGaps) {
    const SurfaceTriangle& tri = pass.rod.sphereTree().triangles()[static_cast<size_t>(t)];
    NodeQueryResult result(&probe.wrap, pass.other, btScalar(pass.ahead));
    probe.algorithm->processCollision(&probe.wrap, pass.other, pass.info, &result);
    bool atCorner = false;
    for (int k = 0; k < result.count(); ++k) {
        const NodeQueryResult::Hit& h = result.hit(k);
        // The triangle's own gap is its distance less the skin.
        const double gap = double(h.distance) - pass.r;
        // Against a compound, only a push into the triangle's face (within 60 degrees of its inward
        // normal; the triangles are outward): a sideways one is an internal face, the seam of two
        // children.
        if (probe.compound && !(h.normal.dot(-face) > btScalar(0.5))) continue;
        const btVector3 onTriangle = h.pointOnObject + h.normal * h.distance;
        btSubSimplexClosestResult bc;
        probe.barycentric.closestPtPointTriangle(onTriangle, v[0], v[1], v[2], bc);
        const btScalar* w = bc.m_barycentricCoords;
        atCorner = atCorner || std::max({w[0], w[1], w[2]}) > btScalar(0.95);
        if (!isNewFeature(cornerGaps, probe.round, 0.25 * pass.r, gap, w)) continue;  // its corners touch first
        pass.wake(gap);
        PendingContact pc{pass.object, tri[0], pass.toLocal * h.pointOnObject, pass.toLocal.getBasis() * h.normal, nullptr, -1, -1};
        pc.triangle = t;
        for (size_t k2 = 0; k2 < 3; ++k2) pc.weights[k2] = std::clamp(double(w[k2]), 0.0, 1.0);
        const double sum = pc.weights[0] + pc.weights[1] + pc.weights[2];
        if (!(sum > 0)) continue;
        for (double& x : pc.weights) x /= sum;
        pass.out.push_back(pc);
    }
    return atCorner;
}

void RodSystem::collideObstacles(RodBody& rod, RodObstacles& obstacles, double dt) {
    // The plane memory in the object's frame is kept in Bullet's scalar: round to it, as the
    // contacts found against Bullet's shapes are, before the obstacle places the plane.
    const RodContactState& state = m_cache->of(rod);
    auto keep = [&](const void* obstacle, int node, cga::Vec3& localPoint, cga::Vec3& localNormal) {
        btVector3 p = toBt(localPoint), n = toBt(localNormal);
        state.keepContactPlane(obstacle, node, rod.contactRadius(), p, n);
        localPoint = toVec3(p);
        localNormal = toVec3(n);
    };
    const ObstacleQuery query{rod.rod(), rod.sphereTree(), rod.contactRadius(), rod.section(), state.pressureReach,
                              rod.maxNodeSpeed(), toVec3(rod.aabbMin()), toVec3(rod.aabbMax()), rod.isActive(), keep};
    ObstacleResult found;
    obstacles.collide(query, dt, found);
    if (found.wake) rod.activate();
    for (const ObstacleContact& c : found.contacts) {
        PendingContact pc{nullptr, c.node, toBt(c.point), toBt(c.normal), nullptr, -1, -1};
        pc.obstacle = c.obstacle;
        pc.velocity = toBt(c.velocity);
        pc.friction = c.friction;
        pc.obstaclePlane = {toBt(c.localPoint), toBt(c.localNormal)};
        pc.mainPlane = c.mainPlane;
        pc.triangle = c.triangle;
        pc.weights = c.weights;
        pc.sharp = c.sharp;
        m_cache->of(rod).pending.push_back(pc);
    }
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
