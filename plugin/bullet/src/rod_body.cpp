// The rod body: a btCollisionObject of type CO_USER_TYPE around a cgarods::Rod.
#include "cgarods/bullet/rod_body.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "convert.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

// --- RodShape --------------------------------------------------------------------------------

RodShape::RodShape(const RodBody& body) : m_body(body) { m_shapeType = CUSTOM_CONCAVE_SHAPE_TYPE; }

void RodShape::getAabb(const btTransform&, btVector3& aabbMin, btVector3& aabbMax) const {
    aabbMin = m_body.aabbMin();
    aabbMax = m_body.aabbMax();
}

void RodShape::processAllTriangles(btTriangleCallback* callback, const btVector3& aabbMin,
                                   const btVector3& aabbMax) const {
    const SphereTree& tree = m_body.sphereTree();
    const Rod& rod = m_body.rod();
    const cga::Vec3 lo = toVec3(aabbMin), hi = toVec3(aabbMax);
    tree.query([&](const cga::Vec3& c, double r) { return sphereTouchesBox(c, r, lo, hi); },
               [&](const SphereTree::Node& leaf) {
                   for (int t = leaf.first; t < leaf.first + leaf.count; ++t) {
                       const SurfaceTriangle& tri = tree.triangles()[static_cast<size_t>(t)];
                       btVector3 v[3];
                       for (int k = 0; k < 3; ++k) v[k] = toBt(rod.position(tri[static_cast<size_t>(k)]));
                       callback->processTriangle(v, 0, t);
                   }
               });
}

void RodShape::setLocalScaling(const btVector3& scaling) {
    if (scaling != btVector3(1, 1, 1))
        throw std::invalid_argument("RodShape::setLocalScaling: a rod is scaled through its mesh, not its shape");
}

void RodShape::calculateLocalInertia(btScalar, btVector3& inertia) const { inertia.setZero(); }

// --- RodBody ---------------------------------------------------------------------------------

namespace {

cga::Motor placementMotor(const btTransform& t) {
    const btQuaternion q = t.getRotation();
    const btVector3& o = t.getOrigin();
    if (!std::isfinite(double(q.x())) || !std::isfinite(double(q.y())) || !std::isfinite(double(q.z())) ||
        !std::isfinite(double(q.w())) || !std::isfinite(double(o.x())) || !std::isfinite(double(o.y())) ||
        !std::isfinite(double(o.z())))
        throw std::invalid_argument("RodBody: the placement transform is not finite");
    return cga::rigidMotion(toRotor(q), toVec3(o));
}

}  // namespace

RodBody::RodBody(std::shared_ptr<const RodSettings> settings, const btTransform& placement)
    : m_rod(settings ? std::make_unique<Rod>(std::move(settings), placementMotor(placement))
                     : throw std::invalid_argument("RodBody: settings are null")),
      m_shape(*this) {
    m_internalType = CO_USER_TYPE;
    m_collisionFlags = 0;  // a dynamic object, like a soft body: not static, not kinematic
    setCollisionShape(&m_shape);
    m_worldTransform.setIdentity();  // the rod's nodes are in world coordinates

    Rod& rod = *m_rod;
    m_tree = SphereTree(surfaceTriangles(rod.settings().mesh()), rod.positions());
    // Contact half as hard as the rod's own stiffest mode: k = m_min omega_max^2 / 2 on the
    // lightest node raises the highest frequency by sqrt(1.5), so the rod's stable step shrinks
    // by 18% at most while it touches something, whatever the step. (Half of that, with 11%,
    // left a cone's apex 2 mm deep in a rubber rod; the held force of rod_body.h takes a steady
    // load off the spring, the hardness is what an impact meets.)
    const auto& masses = rod.settings().masses();
    const double mMin = *std::min_element(masses.begin(), masses.end());
    ContactSettings contact = rod.contact();
    const double omega = rod.settings().maxAngularFrequency();
    if (omega > 0) contact.hardness = 0.5 * mMin * omega * omega;
    rod.setContact(contact);
    m_madeContact = contact;
    m_worldGravity = rod.gravity();
    // Default contact radius: 1% of the section (the smallest extent of the rest mesh), at most
    // 0.5 mm: the rod rests on its surface (issue: a tenth of the section left a visible gap).
    const auto& rest = rod.settings().mesh().nodes;
    cga::Vec3 lo = rest.front(), hi = lo;
    for (const cga::Vec3& x : rest) {
        lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
        hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
    }
    double ext[3] = {hi.x - lo.x, hi.y - lo.y, hi.z - lo.z};
    std::sort(ext, ext + 3);
    m_section = ext[0];
    m_contactRadius = std::min(0.01 * ext[0], 5e-4);
    // Self-contact exclusion: across the section and along a few edges the nodes are always
    // within touching distance of each other.
    double maxEdge = 0;
    for (const SurfaceTriangle& t : m_tree.triangles())
        for (int k = 0; k < 3; ++k)
            maxEdge = std::max(maxEdge, cga::norm(rest[static_cast<size_t>(t[static_cast<size_t>(k)])] -
                                                  rest[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])]));
    m_selfExclusion = std::max(2.0 * maxEdge, 1.1 * std::hypot(ext[0], ext[1]));
    refit();
}

RodBody::~RodBody() = default;

const RodBody* RodBody::upcast(const btCollisionObject* object) {
    return object && object->getInternalType() == CO_USER_TYPE ? dynamic_cast<const RodBody*>(object) : nullptr;
}

RodBody* RodBody::upcast(btCollisionObject* object) {
    return object && object->getInternalType() == CO_USER_TYPE ? dynamic_cast<RodBody*>(object) : nullptr;
}

namespace {

// Throws std::invalid_argument naming the setter and the value unless it is finite and > 0
// (positive) or >= 0.
void requireSetting(double value, bool positive, const char* what) {
    if (std::isfinite(value) && (positive ? value > 0 : value >= 0)) return;
    std::ostringstream msg;
    msg << "RodBody::" << what << " must be finite and " << (positive ? "> 0" : ">= 0") << ", got " << value;
    throw std::invalid_argument(msg.str());
}

}  // namespace

void RodBody::setContactRadius(double radius) {
    requireSetting(radius, true, "setContactRadius: radius");
    m_contactRadius = radius;
    refit();
}

void RodBody::setContactDampingRatio(double ratio) {
    requireSetting(ratio, false, "setContactDampingRatio: ratio");
    m_dampingRatio = ratio;
}

void RodBody::setPenetrationRecoverySpeed(double speed) {
    requireSetting(speed, true, "setPenetrationRecoverySpeed: speed");
    m_recoverySpeed = speed;
}

void RodBody::setSleepingThreshold(double speed) {
    requireSetting(speed, false, "setSleepingThreshold: speed");
    m_sleepingThreshold = speed;
}

void RodBody::setGravity(const btVector3& gravity) {
    m_rod->setGravity(toVec3(gravity));  // throws if not finite
    m_ownGravity = true;
}

void RodBody::setWorldTransform(const btTransform& transform) {
    if (!(transform == btTransform::getIdentity()))
        throw std::invalid_argument("RodBody::setWorldTransform: a rod's transform is always the identity (its nodes are in "
                                    "world coordinates); place it when it is made or move its nodes with rod().applyMotor");
    m_worldTransform = transform;
}

void RodBody::checkWorldSettings() const {
    const ContactSettings& c = m_rod->contact();
    auto refuse = [](const char* field, double value, double made, const char* instead) {
        std::ostringstream msg;
        msg << "RodBody: ContactSettings." << field << " is " << value << ", not " << made
            << " as the body made it: in a world it is " << instead;
        throw std::invalid_argument(msg.str());
    };
    if (c.damping != m_madeContact.damping) refuse("damping", c.damping, m_madeContact.damping, "RodBody::setContactDampingRatio");
    if (c.friction != m_madeContact.friction)
        refuse("friction", c.friction, m_madeContact.friction,
               "the rod's setFriction, combined by Bullet's gCalculateCombinedFrictionCallback");
    if (c.threshold != m_madeContact.threshold)
        refuse("threshold", c.threshold, m_madeContact.threshold, "RodBody::setContactRadius");
    if (!(m_worldTransform == btTransform::getIdentity()))
        throw std::invalid_argument("RodBody: its world transform was set (btCollisionObject::setWorldTransform), but a rod's "
                                    "transform is always the identity (its nodes are in world coordinates); place it when it "
                                    "is made or move its nodes with rod().applyMotor");
}

void RodBody::takeWorldGravity(const btVector3& gravity) {
    const cga::Vec3& now = m_rod->gravity();
    if (now.x != m_worldGravity.x || now.y != m_worldGravity.y || now.z != m_worldGravity.z) m_ownGravity = true;
    if (m_ownGravity) return;
    const cga::Vec3 g = toVec3(gravity);
    if (g.x != now.x || g.y != now.y || g.z != now.z) m_rod->setGravity(g);
    m_worldGravity = g;
}

int RodBody::attach(const std::vector<int>& nodes, btRigidBody* body, double stiffness, double damping,
                    bool disableCollision) {
    auto fail = [](const std::string& what) { throw std::invalid_argument("RodBody::attach: " + what); };
    if (nodes.empty()) fail("no nodes");
    for (int i : nodes)
        if (i < 0 || i >= m_rod->nodeCount())
            fail("node " + std::to_string(i) + " out of range [0, " + std::to_string(m_rod->nodeCount() - 1) + "]");
    if (!std::isfinite(stiffness) || stiffness < 0) fail("stiffness must be finite and >= 0 (0: the contact hardness)");
    if (!std::isfinite(damping)) fail("damping must be finite (< 0: critical for each node)");
    RodAttachment a;
    a.nodes = nodes;
    a.body = body;
    a.stiffness = stiffness > 0 ? stiffness : m_rod->contact().hardness;
    a.damping = damping;
    const btTransform toLocal = body ? body->getCenterOfMassTransform().inverse() : btTransform::getIdentity();
    for (int i : nodes) a.localPoints.push_back(toLocal * toBt(m_rod->position(i)));
    if (body && disableCollision) {
        setIgnoreCollisionCheck(body, true);
        body->setIgnoreCollisionCheck(this, true);
    }
    m_attachments.push_back(std::move(a));
    activate(true);
    return static_cast<int>(m_attachments.size()) - 1;
}

void RodBody::detach(int attachment) {
    if (attachment < 0 || attachment >= static_cast<int>(m_attachments.size()))
        throw std::invalid_argument("RodBody::detach: no attachment " + std::to_string(attachment));
    RodAttachment& a = m_attachments[static_cast<size_t>(attachment)];
    if (a.body) {
        setIgnoreCollisionCheck(a.body, false);
        a.body->setIgnoreCollisionCheck(this, false);
    }
    a.nodes.clear();
    a.localPoints.clear();
    a.body = nullptr;
    activate(true);
}

void RodBody::detachAll(const void* body) {
    for (size_t k = 0; k < m_attachments.size(); ++k)
        if (m_attachments[k].body && static_cast<const void*>(m_attachments[k].body) == body) detach(static_cast<int>(k));
}

void RodBody::refit(double dt, double otherSpeed) {
    double v2 = 0;
    for (int i = 0; i < m_rod->nodeCount(); ++i) {
        const cga::Vec3 v = m_rod->velocity(i);
        v2 = std::max(v2, cga::dot(v, v));
    }
    m_maxSpeed = std::sqrt(v2);
    const double pad = m_contactRadius + std::max(0.0, dt) * (m_maxSpeed + std::max(0.0, otherSpeed));
    m_tree.refit(m_rod->positions(), m_contactRadius);
    // The broadphase AABB: the box of the points the tree's leaves hold (the surface nodes; the
    // leaf spheres' own box is up to a leaf's radius looser), grown by the contact radius and
    // the look-ahead.
    cga::Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (int i : m_tree.surfaceNodes()) {
        const cga::Vec3& x = m_rod->position(i);
        lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
        hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
    }
    m_aabbMin = toBt(lo) - btVector3(btScalar(pad), btScalar(pad), btScalar(pad));
    m_aabbMax = toBt(hi) + btVector3(btScalar(pad), btScalar(pad), btScalar(pad));
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
