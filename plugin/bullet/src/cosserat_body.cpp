// The Cosserat body: a btCollisionObject of type CO_USER_TYPE around a cgarods::CosseratRod, its
// shape a compound of one capsule (or box) per segment that follows the rod (cosserat_body.h).
#include "cgarods/bullet/cosserat_body.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "convert.h"
#include "cosserat_spheres.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

void finiteRod(const CosseratRod& rod) {
    for (int i = 0; i < rod.nodeCount(); ++i)
        if (!cga::isFinite(rod.motors()[static_cast<size_t>(i)]) ||
            !cga::isFinite(cga::angular(rod.twists()[static_cast<size_t>(i)])) ||
            !cga::isFinite(cga::linear(rod.twists()[static_cast<size_t>(i)])))
            throw std::invalid_argument("CosseratBody: node " + std::to_string(i) + "'s state is not finite");
}

}  // namespace

CosseratBody::CosseratBody(CosseratRod rod) : m_rod((finiteRod(rod), std::move(rod))), m_made(m_rod) {
    m_internalType = CO_USER_TYPE;
    m_collisionFlags = 0;      // a dynamic object, like a soft body: not static, not kinematic
    m_checkCollideWith = 1;    // Bullet's narrow phase asks checkCollideWithOverride: never
    m_worldTransform.setIdentity();  // the children carry the segments' poses
    setActivationState(DISABLE_DEACTIVATION);
    const CosseratSection& section = m_rod.settings().section;
    m_radius = section.isCircle() ? 0.5 * section.width() : 0.5 * std::min(section.width(), section.height());
    const double l = m_rod.segmentLength();
    for (int s = 0; s < m_rod.segmentCount(); ++s) {
        std::unique_ptr<btConvexShape> child;
        if (section.isCircle())
            child = std::make_unique<btCapsuleShapeX>(btScalar(m_radius), btScalar(l));
        else
            child = std::make_unique<btBoxShape>(btVector3(btScalar(0.5 * l), btScalar(0.5 * section.width()), btScalar(0.5 * section.height())));
        m_shape.addChildShape(btTransform::getIdentity(), child.get());
        m_children.push_back(std::move(child));
    }
    setCollisionShape(&m_shape);
    refit();
}

CosseratBody::~CosseratBody() = default;

const CosseratBody* CosseratBody::upcast(const btCollisionObject* object) {
    return object && object->getInternalType() == CO_USER_TYPE ? dynamic_cast<const CosseratBody*>(object) : nullptr;
}

CosseratBody* CosseratBody::upcast(btCollisionObject* object) {
    return object && object->getInternalType() == CO_USER_TYPE ? dynamic_cast<CosseratBody*>(object) : nullptr;
}

bool CosseratBody::checkCollideWithOverride(const btCollisionObject*) const { return false; }

void CosseratBody::setContactStiffness(double k) {
    if (!(k >= 0) || !std::isfinite(k)) throw std::invalid_argument("CosseratBody::setContactStiffness: must be finite and >= 0");
    m_stiffness = k;
}

void CosseratBody::setContactDampingRatio(double ratio) {
    if (!(ratio >= 0) || !std::isfinite(ratio))
        throw std::invalid_argument("CosseratBody::setContactDampingRatio: must be finite and >= 0");
    m_dampingRatio = ratio;
}

int CosseratBody::attach(int node, btRigidBody* body, bool orientation) {
    if (node < 0 || node >= m_rod.nodeCount())
        throw std::invalid_argument("CosseratBody::attach: node " + std::to_string(node) + " is not a node of the rod");
    if (!body) throw std::invalid_argument("CosseratBody::attach: the body is null (use rod().clamp or pin for a fixed point)");
    CosseratAttachment a;
    a.node = node;
    a.body = body;
    a.orientation = orientation;
    a.local = body->getWorldTransform().inverse() * toBt(m_rod.motors()[static_cast<size_t>(node)]);
    m_attachments.push_back(a);
    return static_cast<int>(m_attachments.size()) - 1;
}

void CosseratBody::detach(int attachment) {
    if (attachment < 0 || attachment >= static_cast<int>(m_attachments.size()))
        throw std::invalid_argument("CosseratBody::detach: no attachment " + std::to_string(attachment));
    m_attachments[static_cast<size_t>(attachment)].body = nullptr;
}

void CosseratBody::detachAll(const btCollisionObject* body) {
    for (CosseratAttachment& a : m_attachments)
        if (a.body == body) a.body = nullptr;
    m_carried.erase(std::remove_if(m_carried.begin(), m_carried.end(), [&](const Carried& c) { return c.object == body; }),
                    m_carried.end());
}

void CosseratBody::setSleepingThreshold(double speed) {
    if (!(speed >= 0) || !std::isfinite(speed)) throw std::invalid_argument("CosseratBody::setSleepingThreshold: must be finite and >= 0");
    m_sleepingThreshold = speed;
}

void CosseratBody::setGravity(const btVector3& gravity) {
    const cga::Vec3 g = toVec3(gravity);
    if (!cga::isFinite(g)) throw std::invalid_argument("CosseratBody::setGravity: the gravity is not finite");
    m_rod.setGravity(g);
    m_ownGravity = true;
}

void CosseratBody::refit(double margin) {
    const std::vector<cga::Motor>& M = m_rod.motors();
    for (int s = 0; s < m_rod.segmentCount(); ++s) {
        const size_t a = static_cast<size_t>(s);
        // The segment's child at the chord's middle, turned half way from one node's frame to
        // the other's.
        const btQuaternion qa = toBt(cga::rotorPart(M[a])), qb = toBt(cga::rotorPart(M[a + 1]));
        const btVector3 mid = btScalar(0.5) * (toBt(cga::location(M[a])) + toBt(cga::location(M[a + 1])));
        m_shape.updateChildTransform(s, btTransform(qa.slerp(qb, btScalar(0.5)), mid), false);
    }
    m_shape.recalculateLocalAabb();
    m_shape.setMargin(btScalar(margin));
    boxNodes();
}

void CosseratBody::boxNodes() {
    m_nodesMin = {INFINITY, INFINITY, INFINITY};
    m_nodesMax = {-INFINITY, -INFINITY, -INFINITY};
    for (const cga::Motor& M : m_rod.motors()) {
        const cga::Vec3 x = cga::location(M);
        m_nodesMin = {std::min(m_nodesMin.x, x.x), std::min(m_nodesMin.y, x.y), std::min(m_nodesMin.z, x.z)};
        m_nodesMax = {std::max(m_nodesMax.x, x.x), std::max(m_nodesMax.y, x.y), std::max(m_nodesMax.z, x.z)};
    }
    m_fastest = detail::fastestNode(m_rod);
}

void CosseratBody::reset() {
    m_rod = m_made;
    m_error.clear();
    wake();
    m_carried.clear();
    m_pending.clear();
    m_contacts.clear();
    refit();
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
