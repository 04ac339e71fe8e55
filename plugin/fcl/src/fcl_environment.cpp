// The FCL environment of the rods: FCL's dynamic AABB tree, the rods' sphere trees descended
// against its candidates, FCL's distance and collide queries at the leaves: each surface node's
// contact sphere, each surface triangle (FCL's GJK and EPA with the triangle as a TriangleP), a
// polyhedron's corners and a mesh's vertices and edges (fcl_mesh_features.cpp), as
// RodSystem::collide does against Bullet's shapes.
#include "cgarods/fcl/environment.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "fcl_pass.h"

namespace cgarods {

using namespace fcl_detail;

namespace {

// Broadphase candidates of a query object: the obstacles (user data set) it overlaps.
bool collectCandidate(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b, void* data) {
    auto* out = static_cast<std::vector<fcl::CollisionObjectd*>*>(data);
    out->push_back(a->getUserData() ? a : b);
    return false;  // all of them
}

// FCL's contacts of a probe with an object (up to `most`); false when FCL throws (libccd's EPA
// can, near contact): then the node has no contact with it this substep.
bool contactsOf(const fcl::CollisionObjectd& probe, const fcl::CollisionObjectd& object, size_t most,
                fcl::CollisionResultd& contacts) {
    try {
        fcl::collide(&probe, &object, fcl::CollisionRequestd(most, true), contacts);
        return true;
    } catch (const std::exception&) {
        return false;
    }
}

double boundingRadius(const fcl::CollisionObjectd& o) {
    const fcl::AABBd& box = o.getAABB();
    return 0.5 * (box.max_ - box.min_).norm();
}

// Below this distance (m) FCL's nearest points have no usable direction: the collide query's
// depth and normal are asked instead.
constexpr double kTouching = 1e-9;

// One hit per distinct normal, the nearest, up to four (as the Bullet side keeps them: an edge
// between two faces gives both, neighbouring mesh triangles the same face twice).
void addTriangleHit(std::vector<TriangleHit>& hits, const TriangleHit& h) {
    if (!h.normal.allFinite() || !std::isfinite(h.distance)) return;
    for (TriangleHit& k : hits)
        if (k.normal.dot(h.normal) > 0.95) {
            if (h.distance < k.distance) k = h;
            return;
        }
    if (hits.size() < 4) hits.push_back(h);
}

// FCL's collide query of a shape (at the origin) and a triangle touching it: EPA's depth and
// normal. FCL 0.7's own solver reports the normal from the triangle into the shape and the depth
// negative, the point midway between the two surfaces. False when EPA fails.
template <class Shape>
bool touchingTriangle(const fcl::detail::GJKSolver_indep<double>& solver, const Shape& s, const Triangle& q, TriangleHit& hit) {
    Eigen::Vector3d point, n;
    double depth = 0;
    if (!solver.shapeTriangleIntersect(s, fcl::Transform3d::Identity(), q[0], q[1], q[2], &point, &depth, &n)) return false;
    depth = std::abs(depth);
    if (!(n.norm() > 0.5) || !std::isfinite(depth) || !point.allFinite()) return false;
    const Eigen::Vector3d u = -n.normalized();
    hit = {point + 0.5 * depth * u, point - 0.5 * depth * u, u, -depth};
    return true;
}

// A convex shape (at the origin) against a rod triangle q (in the shape's frame): FCL's own
// GJK for the nearest points of the shape and the TriangleP (FCL's distance and collide queries
// take no TriangleP in 0.7: their function tables have no entry for it), EPA when they touch.
template <class Shape>
void convexAgainstTriangle(const fcl::detail::GJKSolver_indep<double>& solver, const Shape& s, const Triangle& q,
                           double ahead, std::vector<TriangleHit>& hits) {
    try {
        double d = -1;
        Eigen::Vector3d onShape, onTriangle;
        if (solver.shapeTriangleDistance(s, fcl::Transform3d::Identity(), q[0], q[1], q[2], &d, &onShape, &onTriangle) &&
            d > kTouching) {
            if (d <= ahead) addTriangleHit(hits, {onShape, onTriangle, (onTriangle - onShape) / d, d});
            return;
        }
        TriangleHit hit;
        if (touchingTriangle(solver, s, q, hit)) addTriangleHit(hits, hit);
    } catch (const std::exception&) {  // as for the nodes: no contact with it this substep
    }
}

// A sphere (radius R at the origin) against a rod triangle, in closed form: FCL's
// sphereTriangleIntersect takes the last edge within reach rather than the nearest point.
void sphereAgainstTriangle(double R, const Triangle& q, double ahead, std::vector<TriangleHit>& hits) {
    const OnTriangle on = closestOnTriangle(Eigen::Vector3d::Zero(), q);
    const double len = on.point.norm();
    if (!(len > 1e-12) || len - R > ahead) return;
    const Eigen::Vector3d u = on.point / len;
    addTriangleHit(hits, {R * u, on.point, u, len - R});
}

}  // namespace

namespace fcl_detail {

// The rod triangle q (in the object's frame) against the object: its hits, nearest per normal.
// Planes and half-spaces have no edges
// between the nodes and get none; meshes and octrees neither (a mesh's triangle lying flat on the
// rod's gave one arbitrary point each substep, and the rod never settled): a mesh's vertices and
// edges are its features (meshFeatureContacts); an octree's only its nodes' spheres touch.
void triangleHits(const fcl::detail::GJKSolver_indep<double>& solver, const fcl::CollisionObjectd& object,
                  const Triangle& q, double ahead, std::vector<TriangleHit>& hits) {
    const fcl::CollisionGeometryd* g = object.collisionGeometry().get();
    switch (object.getNodeType()) {
        case fcl::GEOM_SPHERE: sphereAgainstTriangle(static_cast<const fcl::Sphered*>(g)->radius, q, ahead, hits); break;
        case fcl::GEOM_BOX: convexAgainstTriangle(solver, *static_cast<const fcl::Boxd*>(g), q, ahead, hits); break;
        case fcl::GEOM_CAPSULE: convexAgainstTriangle(solver, *static_cast<const fcl::Capsuled*>(g), q, ahead, hits); break;
        case fcl::GEOM_CYLINDER: convexAgainstTriangle(solver, *static_cast<const fcl::Cylinderd*>(g), q, ahead, hits); break;
        case fcl::GEOM_CONE: convexAgainstTriangle(solver, *static_cast<const fcl::Coned*>(g), q, ahead, hits); break;
        case fcl::GEOM_CONVEX: convexAgainstTriangle(solver, *static_cast<const fcl::Convexd*>(g), q, ahead, hits); break;
        case fcl::GEOM_ELLIPSOID: convexAgainstTriangle(solver, *static_cast<const fcl::Ellipsoidd*>(g), q, ahead, hits); break;
        default: break;
    }
}

// A polyhedron's corners in its own frame (a box's eight, a convex shape's vertices), or none.
std::vector<Eigen::Vector3d> cornersOf(const fcl::CollisionObjectd& object) {
    const fcl::CollisionGeometryd* g = object.collisionGeometry().get();
    std::vector<Eigen::Vector3d> corners;
    if (object.getNodeType() == fcl::GEOM_BOX) {
        const Eigen::Vector3d h = 0.5 * static_cast<const fcl::Boxd*>(g)->side;
        for (int k = 0; k < 8; ++k) corners.emplace_back(k & 1 ? h.x() : -h.x(), k & 2 ? h.y() : -h.y(), k & 4 ? h.z() : -h.z());
    } else if (object.getNodeType() == fcl::GEOM_CONVEX) {
        const auto& vertices = static_cast<const fcl::Convexd*>(g)->getVertices();
        corners.assign(vertices.begin(), vertices.end());
    }
    return corners;
}

}  // namespace fcl_detail

FclEnvironment::FclEnvironment(ObstacleHost& host)
    : m_host(host), m_manager(std::make_unique<fcl::DynamicAABBTreeCollisionManagerd>()) {
    m_host.addObstacles(this);
}

FclEnvironment::~FclEnvironment() {
    m_host.removeObstacles(this);
    for (const auto& o : m_obstacles) m_host.objectRemoved(o.get());
}

int FclEnvironment::add(std::shared_ptr<fcl::CollisionObjectd> object, bool kinematic, double friction) {
    if (!object || !object->collisionGeometry()) throw std::invalid_argument("FclEnvironment::add: the object or its geometry is null");
    if (!std::isfinite(friction) || friction < 0) {
        std::ostringstream msg;
        msg << "FclEnvironment::add: friction must be finite and >= 0, got " << friction;
        throw std::invalid_argument(msg.str());
    }
    auto o = std::make_unique<Obstacle>();
    o->object = std::move(object);
    o->kinematic = kinematic;
    o->friction = friction;
    o->lastPose = o->object->getTransform();
    o->object->setUserData(o.get());
    o->object->computeAABB();
    m_manager->registerObject(o->object.get());
    m_setUp = false;
    m_obstacles.push_back(std::move(o));
    ++m_live;
    return static_cast<int>(m_obstacles.size()) - 1;
}

FclEnvironment::Obstacle& FclEnvironment::checked(int index, const char* fn) {
    if (index < 0 || index >= size() || !m_obstacles[static_cast<size_t>(index)]->object) {
        std::ostringstream msg;
        msg << "FclEnvironment::" << fn << ": no object " << index;
        throw std::invalid_argument(msg.str());
    }
    return *m_obstacles[static_cast<size_t>(index)];
}

const fcl::CollisionObjectd& FclEnvironment::object(int index) const {
    return *const_cast<FclEnvironment*>(this)->checked(index, "object").object;
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> FclEnvironment::velocity(int index) const {
    const Obstacle& o = const_cast<FclEnvironment*>(this)->checked(index, "velocity");
    return {o.linear, o.angular};
}

const void* FclEnvironment::key(int index) const { return m_obstacles.at(static_cast<size_t>(index)).get(); }

void FclEnvironment::setTransform(int index, const fcl::Transform3d& pose) {
    Obstacle& o = checked(index, "setTransform");
    if (!o.kinematic) throw std::invalid_argument("FclEnvironment::setTransform: object " + std::to_string(index) + " is static");
    if (!pose.matrix().allFinite()) throw std::invalid_argument("FclEnvironment::setTransform: the pose is not finite");
    // The velocity: the change of pose over the simulated time since the last one (Bullet's rule
    // for kinematic bodies). Without time between two calls, the last velocity stays.
    if (o.sinceLastPose > 0) {
        o.linear = (pose.translation() - o.lastPose.translation()) / o.sinceLastPose;
        const Eigen::AngleAxisd turn(Eigen::Matrix3d(pose.linear() * o.lastPose.linear().transpose()));
        o.angular = turn.axis() * (turn.angle() / o.sinceLastPose);
        o.interval = o.sinceLastPose;
    }
    o.lastPose = pose;
    o.sinceLastPose = 0;
    o.object->setTransform(pose);
    o.object->computeAABB();
    m_manager->update(o.object.get());
}

void FclEnvironment::remove(int index) {
    Obstacle& o = checked(index, "remove");
    m_manager->unregisterObject(o.object.get());
    o.object.reset();
    --m_live;
    m_host.objectRemoved(&o);
}

void FclEnvironment::beginSubstep(double dt) {
    for (const auto& o : m_obstacles) {
        if (!o->object || !o->kinematic) continue;
        o->sinceLastPose += dt;
        // Not moved since its last step: at rest.
        if (o->sinceLastPose > o->interval * (1 + 1e-9)) o->linear.setZero(), o->angular.setZero();
    }
}

namespace {

// A node's hits on an object: the point on the object, the normal towards the node; one per
// distinct normal, up to four.
struct NodeHits {
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> hits;
    bool touching = false;
    double gap = INFINITY;
    void add(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double g) {
        gap = std::min(gap, g);
        for (const auto& h : hits)
            if (h.second.dot(n) > 0.95) return;  // the same face again (neighbouring triangles)
        if (hits.size() < 4) hits.emplace_back(p, n);
    }
};

// A mesh: FCL 0.7 gives its nearest points in its local frame, but its contacts in the world: the
// contacts of a sphere grown by the look-ahead, each one's point on a triangle, the normal from
// it to the node. False when FCL fails.
bool meshHits(fcl::CollisionObjectd& inflated, const fcl::CollisionObjectd& object, const Eigen::Vector3d& x, double r,
              double ahead, NodeHits& out) {
    inflated.setTranslation(x);
    inflated.computeAABB();
    fcl::CollisionResultd contacts;
    if (!contactsOf(inflated, object, 8, contacts)) return false;
    std::vector<fcl::Contactd> found;
    contacts.getContacts(found);
    std::sort(found.begin(), found.end(), [&](const fcl::Contactd& a, const fcl::Contactd& b) {
        return (x - a.pos).squaredNorm() < (x - b.pos).squaredNorm();
    });
    for (const fcl::Contactd& c : found) {
        const Eigen::Vector3d d = x - c.pos;
        const double len = d.norm();
        if (len - r > ahead) continue;
        out.touching = out.touching || len <= r;
        out.add(c.pos, len > 1e-9 ? Eigen::Vector3d(d / len) : Eigen::Vector3d(c.normal.normalized()), len - r);
    }
    return true;
}

// A shape: apart, FCL's distance and nearest points; touching, its contacts (depth, normal).
// Against a sphere, box, capsule or cylinder FCL's own solver (GST_INDEP) has closed forms;
// libccd's GJK was 40 um off against a sphere. libccd for the rest. Unsigned: a touching node's
// depth comes from the collide query (FCL's signed distance asserts on contacts without depth,
// and libccd's EPA can throw). False when the node is out of reach or FCL fails.
bool shapeHits(fcl::CollisionObjectd& probe, const fcl::CollisionObjectd& object, const Eigen::Vector3d& x, double r,
               double ahead, NodeHits& out) {
    const fcl::NODE_TYPE type = object.getNodeType();
    const bool closedForm = type == fcl::GEOM_SPHERE || type == fcl::GEOM_BOX || type == fcl::GEOM_CAPSULE ||
                            type == fcl::GEOM_CYLINDER;
    probe.setTranslation(x);
    probe.computeAABB();
    fcl::DistanceRequestd request(true, false, 0.0, 0.0, 1e-9, closedForm ? fcl::GST_INDEP : fcl::GST_LIBCCD);
    fcl::DistanceResultd distance;
    try {
        fcl::distance(&probe, &object, request, distance);
    } catch (const std::exception&) {
        distance.min_distance = 0;
    }
    if (distance.min_distance > ahead) return false;
    if (distance.min_distance > kTouching) {
        const Eigen::Vector3d p = distance.nearest_points[1], d = x - p;
        if (d.norm() > 1e-12) out.add(p, d.normalized(), distance.min_distance);
        return true;
    }
    out.touching = true;
    fcl::CollisionResultd contacts;
    if (!contactsOf(probe, object, 4, contacts)) return false;
    for (size_t k = 0; k < contacts.numContacts(); ++k) {
        const fcl::Contactd& c = contacts.getContact(k);
        const Eigen::Vector3d n = -c.normal;  // FCL's points from the probe into the object
        if (!(n.norm() > 0.5) || !std::isfinite(c.penetration_depth)) continue;
        const Eigen::Vector3d u = n.normalized();
        out.add(x - u * (r - c.penetration_depth), u, -c.penetration_depth);
    }
    return true;
}

}  // namespace

void FclEnvironment::collide(const ObstacleQuery& rod, double dt, ObstacleResult& out) {
    if (m_live == 0) return;  // no FCL objects, no FCL work
    if (!m_setUp) {
        m_manager->setup();
        m_setUp = true;
    }
    const double r = rod.contactRadius;
    // The look-ahead beyond the contact spheres, as for Bullet's objects (RodSystem::lookahead):
    // what the rod and the object cover in the substep and a little more, at least half a
    // millimetre (a resting contact is still found after a substep's jitter), and as far as the
    // rod's held contact forces reach.
    const double reach = std::max(r, 5e-4) + rod.pressureReach;
    auto objectSpeed = [](const Obstacle& o) { return o.linear.norm() + o.angular.norm() * boundingRadius(*o.object); };
    // The rod's AABB, grown by what the fastest kinematic object covers in the substep and the reach.
    double fastest = 0;
    for (const auto& o : m_obstacles)
        if (o->object && o->kinematic) fastest = std::max(fastest, objectSpeed(*o));
    const double grow = 1.5 * dt * fastest + reach;
    const Eigen::Vector3d lo = eigen(rod.aabbMin).array() - grow, hi = eigen(rod.aabbMax).array() + grow;
    fcl::CollisionObjectd query(std::make_shared<fcl::Boxd>(hi - lo), fcl::Transform3d(Eigen::Translation3d(0.5 * (lo + hi))));
    query.computeAABB();
    std::vector<fcl::CollisionObjectd*> candidates;
    m_manager->collide(&query, &candidates, collectCandidate);
    if (candidates.empty()) return;

    std::vector<double> gaps;
    for (fcl::CollisionObjectd* object : candidates) {
        const Obstacle& o = *static_cast<const Obstacle*>(object->getUserData());
        if (!rod.awake && !o.kinematic) continue;  // a sleeping rod only minds what moves
        const double ahead = 1.5 * dt * (rod.maxNodeSpeed + objectSpeed(o)) + reach;
        const fcl::AABBd& box = object->getAABB();
        gaps.assign(static_cast<size_t>(rod.rod.nodeCount()), INFINITY);
        Pass pass{rod, *object, o, r, ahead, vec3(box.min_.array() - (r + ahead)), vec3(box.max_.array() + (r + ahead)),
                  object->getTransform(), object->getTransform().inverse(), gaps, out};
        nodeContacts(pass);
        const fcl::NODE_TYPE type = object->getNodeType();
        if (type != fcl::GEOM_PLANE && type != fcl::GEOM_HALFSPACE && object->getObjectType() != fcl::OT_BVH)
            triangleContacts(pass);
        cornerContacts(pass);
        if (object->getObjectType() == fcl::OT_BVH) meshFeatureContacts(pass);
    }
}

// Each candidate surface node's contact sphere.
void FclEnvironment::nodeContacts(Pass& pass) {
    const ObstacleQuery& rod = pass.rod;
    std::vector<int> nodes;
    rod.tree.nodesTouchingBox(pass.boxLo, pass.boxHi, pass.r, rod.rod.positions(), nodes);
    fcl::CollisionObjectd probe(std::make_shared<fcl::Sphered>(pass.r));
    fcl::CollisionObjectd inflated(std::make_shared<fcl::Sphered>(pass.r + pass.ahead));
    const bool mesh = pass.object.getObjectType() == fcl::OT_BVH;
    for (int i : nodes) {
        const Eigen::Vector3d x = eigen(rod.rod.position(i));
        NodeHits found;
        const bool near = mesh ? meshHits(inflated, pass.object, x, pass.r, pass.ahead, found)
                               : shapeHits(probe, pass.object, x, pass.r, pass.ahead, found);
        pass.gaps[static_cast<size_t>(i)] = found.gap;
        if (!near) continue;
        if (found.touching && !rod.awake && !found.hits.empty()) pass.out.wake = true;  // a moving object touched it
        for (size_t k = 0; k < found.hits.size(); ++k) {
            // The node's main plane, in the object's frame, kept while it moves only by round-off.
            cga::Vec3 localPoint = vec3(pass.toLocal * found.hits[k].first);
            cga::Vec3 localNormal = vec3(pass.toLocal.linear() * found.hits[k].second);
            if (k == 0) rod.keepPlane(&pass.o, i, localPoint, localNormal);
            ObstacleContact c = pass.contact(i, pass.pose * eigen(localPoint), pass.pose.linear() * eigen(localNormal));
            c.localPoint = localPoint;
            c.localNormal = localNormal;
            c.mainPlane = k == 0;
            pass.out.contacts.push_back(c);
        }
    }
}

// The surface triangles against the object, as against Bullet's shapes (RodSystem::collide): an
// edge or corner of it between the nodes (a sphere or cylinder bulging between them, a box's edge
// across the rod, a thin fin, a cone's apex) is nearer to a triangle than to any of its corners.
// A triangle's hit is kept only when its gap (distance less the skin) is below the least of its
// corners' by more than a quarter of the skin; its force is shared by the corners by the weights
// of its point on the triangle.
void FclEnvironment::triangleContacts(Pass& pass) {
    const ObstacleQuery& rod = pass.rod;
    const SphereTree& tree = rod.tree;
    const fcl::detail::GJKSolver_indep<double> solver;
    const double tolerance = 0.25 * pass.r;
    std::vector<TriangleHit> hits;
    tree.query([&](const cga::Vec3& c, double radius) { return sphereTouchesBox(c, radius, pass.boxLo, pass.boxHi); },
               [&](const SphereTree::Node& leaf) {
                   for (int t = leaf.first; t < leaf.first + leaf.count; ++t) {
                       const SurfaceTriangle& tri = tree.triangles()[static_cast<size_t>(t)];
                       double cornerGap = INFINITY;
                       for (int i : tri) cornerGap = std::min(cornerGap, pass.gaps[static_cast<size_t>(i)]);
                       Triangle q;  // in the object's frame
                       for (size_t k = 0; k < 3; ++k) q[k] = pass.toLocal * eigen(rod.rod.position(tri[k]));
                       hits.clear();
                       triangleHits(solver, pass.object, q, pass.ahead, hits);
                       for (const TriangleHit& h : hits) {
                           const double gap = h.distance - pass.r;
                           if (!(gap < cornerGap - tolerance)) continue;  // its corners touch first
                           const OnTriangle on = closestOnTriangle(h.onTriangle, q);
                           const double sum = on.weights[0] + on.weights[1] + on.weights[2];
                           if (!(sum > 0) || !std::isfinite(sum)) continue;  // a degenerate triangle
                           if (gap <= 0 && !rod.awake) pass.out.wake = true;  // a moving object touched it
                           ObstacleContact c = pass.contact(tri[0], pass.pose * h.onObject, pass.pose.linear() * h.normal);
                           c.triangle = t;
                           for (size_t w = 0; w < 3; ++w) c.weights[w] = std::clamp(on.weights[w], 0.0, 1.0) / sum;
                           pass.out.contacts.push_back(c);
                       }
                   }
               });
}

// A polyhedron's corners against the triangles, as RodSystem::collideCorners does for Bullet's
// boxes and hulls: a corner that pokes into the rod's surface presses the triangle it is under
// (GJK's least separation of a flat triangle and the body may slide the triangle sideways off the
// corner instead).
void FclEnvironment::cornerContacts(Pass& pass) {
    const ObstacleQuery& rod = pass.rod;
    const SphereTree& tree = rod.tree;
    const double deepest = 0.5 * rod.section;
    for (const Eigen::Vector3d& local : cornersOf(pass.object)) {
        const Eigen::Vector3d corner = pass.pose * local;
        const cga::Vec3 c = vec3(corner), span{deepest + pass.ahead, deepest + pass.ahead, deepest + pass.ahead};
        tree.query([&](const cga::Vec3& centre, double radius) { return sphereTouchesBox(centre, radius, c - span, c + span); },
                   [&](const SphereTree::Node& leaf) {
                       for (int t = leaf.first; t < leaf.first + leaf.count; ++t) {
                           const SurfaceTriangle& tri = tree.triangles()[static_cast<size_t>(t)];
                           const Triangle x = {eigen(rod.rod.position(tri[0])), eigen(rod.rod.position(tri[1])),
                                               eigen(rod.rod.position(tri[2]))};
                           Eigen::Vector3d face = (x[1] - x[0]).cross(x[2] - x[0]);  // outward
                           if (!(face.squaredNorm() > 0)) continue;
                           face.normalize();
                           const OnTriangle on = closestOnTriangle(corner, x);
                           // Only a corner under the triangle's interior, behind it (inside the
                           // rod) or within the look-ahead in front of it.
                           const double height = face.dot(corner - on.point);
                           bool interior = true;
                           for (double w : on.weights) interior = interior && w > 1e-6;
                           if (!interior || height > pass.ahead + pass.r || height < -deepest) continue;
                           // The contact normal from the body towards the rod: into the rod's face.
                           ObstacleContact contact = pass.contact(tri[0], corner, -face);
                           contact.triangle = t;
                           contact.sharp = true;
                           contact.weights = on.weights;
                           pass.out.contacts.push_back(contact);
                       }
                   });
    }
}

}  // namespace cgarods
