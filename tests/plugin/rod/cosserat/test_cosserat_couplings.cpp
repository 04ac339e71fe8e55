// Contacts and holds in the Cosserat rod's implicit step (cosserat_couplings.h), without Bullet:
// a floor and a point-mass body made by the test, as the Bullet body makes them from its
// collision detection.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "cga/elements.h"
#include "cosserat_test_rods.h"

namespace cgarods {
namespace {

constexpr double kDt = 1.0 / 60;
constexpr double kG = 9.81;

struct FloorRod {
    CosseratRod rod;
    double radius, nodeMass, weight;
    std::vector<double> held;  // each node's carried force (the augmented Lagrangian)
};

// A rod 1 m x 2 cm (E 1e7, rho 1000), 10 segments, its first node at height z, tilted down
// by `tilt` (rad) from +x.
FloorRod floorRod(double z, double tilt = 0) {
    CosseratSettings s = test::circularRod(1.0, 10, 0.02, 1e7, 1000);
    FloorRod f{CosseratRod(s, cga::rigidMotion(cga::rotor({0, 1, 0}, tilt), {0, 0, z})), 0.01, 0, 0, {}};
    f.nodeMass = 1000 * s.section.area() * s.length / s.segments;
    f.weight = kG * f.nodeMass * s.segments;
    f.held.assign(static_cast<size_t>(f.rod.nodeCount()), 0.0);
    f.rod.setGravity({0, 0, -kG});
    return f;
}

// The floor z = 0 at every node (the Bullet body's contact spheres, one per node here), with
// the carried force of the last step; `load` pushes every node along x.
CosseratCouplings floorContacts(const FloorRod& f, double damping, double friction) {
    CosseratCouplings c;
    const std::vector<cga::Vec3> x = f.rod.positions();
    const double k = 1e3 * f.nodeMass / (kDt * kDt);
    for (int i = 0; i < f.rod.nodeCount(); ++i) {
        CosseratContact contact;
        contact.segment = std::min(i, f.rod.segmentCount() - 1);
        contact.u = i == f.rod.segmentCount() ? 1.0 : 0.0;
        contact.normal = {0, 0, 1};
        contact.gap = x[static_cast<size_t>(i)].z - f.radius;
        contact.stiffness = k;
        contact.damping = damping * 2 * std::sqrt(k * f.nodeMass);
        contact.held = f.held[static_cast<size_t>(i)];
        contact.friction = friction;
        if (contact.gap < 0.1) c.contacts.push_back(contact);
    }
    return c;
}

void carry(FloorRod& f, const CosseratCouplings& c) {
    std::fill(f.held.begin(), f.held.end(), 0.0);
    for (const CosseratContact& contact : c.contacts) {
        const size_t i = static_cast<size_t>(contact.segment) + (contact.u > 0.5 ? 1 : 0);
        if (contact.force > 0) f.held[i] = std::max(0.0, contact.held - 0.5 * contact.stiffness * contact.endGap);
    }
}

double totalEnergy(const FloorRod& f) {
    double e = f.rod.kineticEnergy() + f.rod.elasticEnergy();
    const std::vector<cga::Vec3> x = f.rod.positions();
    for (size_t i = 0; i < x.size(); ++i) e += (i == 0 || i + 1 == x.size() ? 0.5 : 1.0) * f.nodeMass * kG * x[i].z;
    return e;
}

TEST(CosseratCouplings, ARodDroppedOnAFloorRestsOnItsSurface) {
    FloorRod f = floorRod(0.05);
    const double weight = f.weight;
    double lastForce = 0;
    for (int step = 0; step < 120; ++step) {
        CosseratCouplings c = floorContacts(f, 1.0, 0.0);
        f.rod.step(kDt, CosseratIntegrator::Implicit, c);
        carry(f, c);
        lastForce = 0;
        for (const CosseratContact& contact : c.contacts) lastForce += contact.force;
    }
    for (const cga::Vec3& x : f.rod.positions()) EXPECT_NEAR(x.z, f.radius, 1e-5);
    EXPECT_LT(f.rod.kineticEnergy(), 1e-9);
    EXPECT_NEAR(lastForce, weight, 1e-3 * weight);
    EXPECT_LE(f.rod.lastNewtonIterations(), 3);
}

TEST(CosseratCouplings, EnergyNeverRisesWithAnUndampedFrictionlessContact) {
    FloorRod f = floorRod(0.08, 0.06);  // it lands end first and rocks
    const double E0 = totalEnergy(f);
    double previous = E0, largestRise = 0;
    for (int step = 0; step < 90; ++step) {
        CosseratCouplings c = floorContacts(f, 0.0, 0.0);
        f.rod.step(kDt, CosseratIntegrator::Implicit, c);
        carry(f, c);
        // The contacts' springs hold energy too: what the step's potential counts.
        double springs = 0;
        for (const CosseratContact& contact : c.contacts)
            if (contact.force > 0) springs += contact.force * contact.force / (2 * contact.stiffness);
        const double e = totalEnergy(f) + springs;
        largestRise = std::max(largestRise, e - previous);
        previous = e;
    }
    EXPECT_LE(largestRise, 1e-9 * E0 + 1e-12);
}

// The rod resting on the floor (settled first: friction's bound is the normal force a contact
// starts its step with) pushed along x by a share of friction's bound mu W: it sticks below it
// (creeping at most at share times the stick speed, 1 mm/s, regularised Coulomb) and slides
// above it at (share - 1) mu g.
TEST(CosseratCouplings, FrictionHoldsBelowItsBoundAndSlidesAboveIt) {
    const double mu = 0.5;
    for (double share : {0.3, 0.8, 1.6}) {
        FloorRod f = floorRod(0.01);
        for (int step = 0; step < 30; ++step) {
            CosseratCouplings c = floorContacts(f, 1.0, mu);
            f.rod.step(kDt, CosseratIntegrator::Implicit, c);
            carry(f, c);
        }
        std::vector<int> all;
        for (int i = 0; i < f.rod.nodeCount(); ++i) all.push_back(i);
        f.rod.setLoad(all, {share * mu * f.weight, 0, 0}, {0, 0, 0});
        const double x0 = f.rod.positions()[5].x;
        for (int step = 0; step < 60; ++step) {
            CosseratCouplings c = floorContacts(f, 1.0, mu);
            f.rod.step(kDt, CosseratIntegrator::Implicit, c);
            carry(f, c);
        }
        const double moved = f.rod.positions()[5].x - x0, v = cga::linear(f.rod.twists()[5]).x;
        if (share < 1) {
            EXPECT_LT(std::abs(moved), 1e-3 * share + 1e-4) << share;
            EXPECT_LT(std::abs(v), 1e-3 * share + 1e-4) << share;
        } else {
            EXPECT_NEAR(v, (share - 1) * mu * kG, 0.02 * (share - 1) * mu * kG);
        }
    }
}

// A steel wire (E 2e11, 2 mm, 1 m) hanging from a clamp, a light point-mass body held at its
// lower end: the body moves as Bullet would move it (gravity into its velocity, then the hold's
// impulse), the rod at Bullet's 1/60 s with the body's compliance in its step.
TEST(CosseratCouplings, ALightBodyHeldByAStiffRodIsStableAndCarried) {
    CosseratSettings s = test::circularRod(1.0, 10, 0.002, 2e11, 7800);
    const cga::Rotor down = cga::rotor({0, 1, 0}, M_PI / 2);  // +x turned to -z
    CosseratRod rod(s, cga::rigidMotion(down, {0, 0, 1}));
    rod.clamp(0);
    rod.setGravity({0, 0, -kG});
    const double mb = 0.01;
    cga::Vec3 xb = rod.positions().back(), vb{0, 0, 0};
    double force = 0;
    for (int step = 0; step < 240; ++step) {
        vb = vb + cga::Vec3{0, 0, -kG * kDt};
        CosseratCouplings c;
        CosseratHold h;
        h.node = rod.nodeCount() - 1;
        h.target = xb + kDt * vb;
        h.compliance = {kDt * kDt / mb, 0, 0, 0, kDt * kDt / mb, 0, 0, 0, kDt * kDt / mb};
        c.holds.push_back(h);
        rod.step(kDt, CosseratIntegrator::Implicit, c);
        vb = vb - (1 / mb) * c.holds[0].impulse;
        xb = xb + kDt * vb;
        force = c.holds[0].impulse.z / kDt;
    }
    EXPECT_NEAR(force, -mb * kG, 1e-3 * mb * kG);  // the rod holds the body up (the body pulls it down)
    EXPECT_LT(cga::norm(xb - rod.positions().back()), 1e-5);
    EXPECT_LT(cga::norm(vb), 1e-4);
}

TEST(CosseratCouplings, RefusesBadCouplingsBeforeMoving) {
    FloorRod f = floorRod(0.05);
    const std::vector<cga::Motor> before = f.rod.motors();
    CosseratCouplings c = floorContacts(f, 1.0, 0.0);
    c.contacts.push_back(c.contacts.empty() ? CosseratContact{} : c.contacts[0]);
    c.contacts.back().segment = 10;
    try {
        f.rod.step(kDt, CosseratIntegrator::Implicit, c);
        FAIL() << "a contact on segment 10 of 10 was taken";
    } catch (const std::invalid_argument& e) {
        const std::string bad = "contacts[" + std::to_string(c.contacts.size() - 1) + "].segment";
        EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
    CosseratCouplings h;
    h.holds.push_back(CosseratHold{});  // infinite stiffness, no compliance
    EXPECT_THROW(f.rod.step(kDt, CosseratIntegrator::Implicit, h), std::invalid_argument);
    CosseratCouplings ok;
    ok.contacts.push_back(CosseratContact{});
    ok.contacts.back().stiffness = 1;
    EXPECT_THROW(f.rod.step(kDt, CosseratIntegrator::Verlet, ok), std::invalid_argument);
    for (size_t i = 0; i < before.size(); ++i) EXPECT_EQ(f.rod.motors()[i].s, before[i].s);
    EXPECT_EQ(f.rod.time(), 0.0);
}

}  // namespace
}  // namespace cgarods
