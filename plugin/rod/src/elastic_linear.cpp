// The paper's linear model (Warping::None): K assembled once in the rest frame of the mesh,
// f = -K (x - x0) with the displacements turned into that frame by the placement's rotation.
// Without warping, a rod turned far from its rest orientation feels spurious forces.
#include <Eigen/Core>

#include "cgarods/rod/rod.h"
#include "elastic_model.h"
#include "rod_internal.h"

namespace cgarods {
namespace {

using detail::inverse;
using detail::isIdentity;

class LinearModel final : public ElasticModel {
public:
    LinearModel(const RodSettings& settings, const std::vector<cga::Vec3>& restPositions, const cga::Rotor& placement)
        : m_K(settings.stiffnessBlocks()), m_rest(restPositions), m_placement(placement), m_turns(!isIdentity(placement)) {
        m_u.resize(static_cast<Eigen::Index>(3 * restPositions.size()));
        m_Ku.resize(m_u.size());
    }

    // f = -K u - beta K v, u = x - x0 in the rest frame; K u and K v in one pass over K (the
    // product is bound by K's memory traffic).
    double forces(const NodeState& s, double beta, std::vector<cga::Vec3>& force, std::vector<cga::Vec3>*, bool) override {
        const size_t n = s.x.size();
        const cga::Rotor toRest = inverse(m_placement);
        for (size_t i = 0; i < n; ++i) {
            cga::Vec3 d = s.x[i] - m_rest[i];
            if (m_turns) d = cga::apply(toRest, d);
            m_u.segment<3>(static_cast<Eigen::Index>(3 * i)) << d.x, d.y, d.z;
        }
        if (beta > 0) {
            m_v.resize(m_u.size());
            m_Kv.resize(m_u.size());
            for (size_t i = 0; i < n; ++i) {
                const cga::Vec3 w = m_turns ? cga::apply(toRest, s.v[i]) : s.v[i];
                m_v.segment<3>(static_cast<Eigen::Index>(3 * i)) << w.x, w.y, w.z;
            }
            m_K.multiply2(m_u.data(), m_v.data(), m_Ku.data(), m_Kv.data());
        } else {
            m_K.multiply(m_u.data(), m_Ku.data());
        }
        const double energy = 0.5 * m_u.dot(m_Ku);
        for (size_t i = 0; i < n; ++i) {
            const Eigen::Index r = static_cast<Eigen::Index>(3 * i);
            cga::Vec3 f{-m_Ku[r], -m_Ku[r + 1], -m_Ku[r + 2]};
            if (beta > 0) f = f - beta * cga::Vec3{m_Kv[r], m_Kv[r + 1], m_Kv[r + 2]};
            force[i] = m_turns ? cga::apply(m_placement, f) : f;
        }
        return energy;
    }

    const BlockMatrix3& pattern() const override { return m_K; }
    const double* tangent(const NodeState&, bool) override { return nullptr; }  // K itself, in the rest frame
    const std::vector<cga::Rotor>& rotations() const override { return m_none; }

private:
    const BlockMatrix3& m_K;  // owned by the settings, which the rod keeps alive
    const std::vector<cga::Vec3>& m_rest;  // the rod's rest positions (world)
    cga::Rotor m_placement;
    bool m_turns;
    Eigen::VectorXd m_u, m_Ku, m_v, m_Kv;  // work buffers: no allocation after the first call
    std::vector<cga::Rotor> m_none;
};

}  // namespace

std::unique_ptr<ElasticModel> makeLinearModel(const RodSettings& settings, const std::vector<cga::Vec3>& restPositions,
                                              const cga::Rotor& placement) {
    return std::make_unique<LinearModel>(settings, restPositions, placement);
}

std::unique_ptr<ElasticModel> makeElasticModel(const RodSettings& settings, const std::vector<cga::Vec3>& restPositions,
                                               const cga::Rotor& placement) {
    switch (settings.warping()) {
        case Warping::PerElement: return makePerElementModel(settings, placement);
        case Warping::PerVertex: return makePerVertexModel(settings, placement);
        case Warping::None: break;
    }
    return makeLinearModel(settings, restPositions, placement);
}

}  // namespace cgarods
