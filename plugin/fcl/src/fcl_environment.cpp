// The FCL environment of the rods: FCL's dynamic AABB tree, the rods' sphere trees descended
// against its candidates, FCL's distance and collide queries at the leaves.
#include "cgarods/fcl_environment.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

btVector3 bt(const Eigen::Vector3d& v) { return btVector3(btScalar(v.x()), btScalar(v.y()), btScalar(v.z())); }
Eigen::Vector3d eigen(const cga::Vec3& v) { return {v.x, v.y, v.z}; }
Eigen::Vector3d eigenOf(const btVector3& v) { return {double(v.x()), double(v.y()), double(v.z())}; }
cga::Vec3 vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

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

}  // namespace

FclEnvironment::FclEnvironment(RodSystem& rods)
    : m_rods(rods), m_manager(std::make_unique<fcl::DynamicAABBTreeCollisionManagerd>()) {
    m_rods.addObstacles(this);
}

FclEnvironment::~FclEnvironment() {
    m_rods.removeObstacles(this);
    for (const auto& o : m_obstacles) m_rods.objectRemoved(o.get());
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
    m_rods.objectRemoved(&o);
}

void FclEnvironment::beginSubstep(double dt) {
    for (const auto& o : m_obstacles) {
        if (!o->object || !o->kinematic) continue;
        o->sinceLastPose += dt;
        // Not moved since its last step: at rest.
        if (o->sinceLastPose > o->interval * (1 + 1e-9)) o->linear.setZero(), o->angular.setZero();
    }
}

void FclEnvironment::collide(RodBody& rod, double dt) {
    if (m_live == 0) return;  // no FCL objects, no FCL work
    if (!m_setUp) {
        m_manager->setup();
        m_setUp = true;
    }
    const bool awake = rod.isActive();
    // The rod's AABB, grown by what the fastest kinematic object covers in the substep.
    double fastest = 0;
    for (const auto& o : m_obstacles)
        if (o->object && o->kinematic)
            fastest = std::max(fastest, o->linear.norm() + o->angular.norm() * boundingRadius(*o->object));
    const double grow = 1.5 * dt * fastest;
    const Eigen::Vector3d lo = Eigen::Vector3d(double(rod.aabbMin().x()), double(rod.aabbMin().y()), double(rod.aabbMin().z())).array() - grow;
    const Eigen::Vector3d hi = Eigen::Vector3d(double(rod.aabbMax().x()), double(rod.aabbMax().y()), double(rod.aabbMax().z())).array() + grow;
    fcl::CollisionObjectd query(std::make_shared<fcl::Boxd>(hi - lo), fcl::Transform3d(Eigen::Translation3d(0.5 * (lo + hi))));
    query.computeAABB();
    std::vector<fcl::CollisionObjectd*> candidates;
    m_manager->collide(&query, &candidates, collectCandidate);
    if (candidates.empty()) return;

    const Rod& state = rod.rod();
    const SphereTree& tree = rod.sphereTree();
    const double r = rod.contactRadius();
    fcl::CollisionObjectd probe(std::make_shared<fcl::Sphered>(r));
    for (fcl::CollisionObjectd* object : candidates) {
        const Obstacle& o = *static_cast<const Obstacle*>(object->getUserData());
        if (!awake && !o.kinematic) continue;  // a sleeping rod only minds what moves
        const double ahead = 1.5 * dt * (rod.maxNodeSpeed() + o.linear.norm() + o.angular.norm() * boundingRadius(*object)) + 0.1 * r;
        fcl::CollisionObjectd inflated(std::make_shared<fcl::Sphered>(r + ahead));
        const fcl::AABBd& box = object->getAABB();
        const cga::Vec3 boxLo = vec3(box.min_.array() - (r + ahead)), boxHi = vec3(box.max_.array() + (r + ahead));
        // The rod's sphere tree against the candidate's box: the surface nodes that may touch.
        std::vector<int> nodes;
        tree.nodesTouchingBox(boxLo, boxHi, r, state.positions(), nodes);
        const Eigen::Vector3d origin = object->getTranslation();
        const fcl::Transform3d& pose = object->getTransform();
        const fcl::Transform3d toLocal = pose.inverse();
        const bool mesh = object->getObjectType() == fcl::OT_BVH;
        const fcl::NODE_TYPE type = object->getNodeType();
        const bool closedForm = type == fcl::GEOM_SPHERE || type == fcl::GEOM_BOX || type == fcl::GEOM_CAPSULE ||
                                type == fcl::GEOM_CYLINDER;
        for (int i : nodes) {
            const Eigen::Vector3d x = eigen(state.position(i));
            std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> hits;  // point on the object, normal to the node
            auto addHit = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
                for (const auto& h : hits)
                    if (h.second.dot(n) > 0.95) return;  // the same face again (neighbouring triangles)
                if (hits.size() < 4) hits.emplace_back(p, n);
            };
            bool touching = false;
            if (mesh) {
                // FCL 0.7 gives a mesh's nearest points in its local frame, but its contacts in the
                // world: the contacts of a sphere grown by the look-ahead, each one's point on a
                // triangle, the normal from it to the node.
                inflated.setTranslation(x);
                inflated.computeAABB();
                fcl::CollisionResultd contacts;
                if (!contactsOf(inflated, *object, 8, contacts)) continue;
                std::vector<fcl::Contactd> found;
                contacts.getContacts(found);
                std::sort(found.begin(), found.end(), [&](const fcl::Contactd& a, const fcl::Contactd& b) {
                    return (x - a.pos).squaredNorm() < (x - b.pos).squaredNorm();
                });
                for (const fcl::Contactd& c : found) {
                    const Eigen::Vector3d d = x - c.pos;
                    const double len = d.norm();
                    if (len - r > ahead) continue;
                    touching = touching || len <= r;
                    addHit(c.pos, len > 1e-9 ? Eigen::Vector3d(d / len) : Eigen::Vector3d(c.normal.normalized()));
                }
            } else {
                probe.setTranslation(x);
                probe.computeAABB();
                // Apart: FCL's distance and nearest points; touching: its contacts (depth, normal).
                // Against a sphere, box, capsule or cylinder FCL's own solver (GST_INDEP) has
                // closed forms; libccd's GJK was 40 um off against a sphere. libccd for the rest.
                // Unsigned: a touching node's depth comes from the collide query (FCL's signed
                // distance asserts on contacts without depth, and libccd's EPA can throw).
                const fcl::GJKSolverType solver = closedForm ? fcl::GST_INDEP : fcl::GST_LIBCCD;
                fcl::DistanceRequestd request(true, false, 0.0, 0.0, 1e-9, solver);
                fcl::DistanceResultd distance;
                try {
                    fcl::distance(&probe, object, request, distance);
                } catch (const std::exception&) {
                    distance.min_distance = 0;
                }
                if (distance.min_distance > ahead) continue;
                if (distance.min_distance > 1e-9) {
                    const Eigen::Vector3d p = distance.nearest_points[1], d = x - p;
                    if (d.norm() > 1e-12) addHit(p, d.normalized());
                } else {
                    touching = true;
                    fcl::CollisionResultd contacts;
                    if (!contactsOf(probe, *object, 4, contacts)) continue;
                    for (size_t k = 0; k < contacts.numContacts(); ++k) {
                        const fcl::Contactd& c = contacts.getContact(k);
                        const Eigen::Vector3d n = -c.normal;  // FCL's points from the probe into the object
                        if (!(n.norm() > 0.5) || !std::isfinite(c.penetration_depth)) continue;
                        const Eigen::Vector3d u = n.normalized();
                        addHit(x - u * (r - c.penetration_depth), u);
                    }
                }
            }
            if (touching && !awake && !hits.empty()) rod.activate();  // a moving object touched it
            for (size_t k = 0; k < hits.size(); ++k) {
                // The node's main plane, in the object's frame, kept while it moves only by round-off.
                btVector3 localPoint = bt(toLocal * hits[k].first), localNormal = bt(toLocal.linear() * hits[k].second);
                if (k == 0) rod.keepContactPlane(&o, i, localPoint, localNormal);
                const Eigen::Vector3d p = pose * eigenOf(localPoint), n = pose.linear() * eigenOf(localNormal);
                RodBody::PendingContact pc{nullptr, i, bt(p), bt(n), nullptr, -1, -1};
                pc.obstacle = &o;
                pc.velocity = bt(o.linear + o.angular.cross(p - origin));
                pc.friction = o.friction;
                pc.obstaclePlane = {localPoint, localNormal};
                pc.mainPlane = k == 0;
                rod.pendingContacts().push_back(pc);
            }
        }
    }
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
