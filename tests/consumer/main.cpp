// Uses both libraries of an installed cgarods through find_package(cgarods) only.
#include <cga/elements.h>
#include <cgarods/plugin.h>

#include <cmath>
#include <cstdio>
#include <cstring>

int main() {
    const cga::Motor m;
    std::printf("cgarods %s, Bullet %d (%s), identity motor s = %g\n", cgarods::version(),
                cgarods::bulletVersion(), cgarods::bulletUsesDoublePrecision() ? "double" : "float",
                m.s);

#ifdef BT_USE_DOUBLE_PRECISION
    const bool consumerDouble = true;
#else
    const bool consumerDouble = false;
#endif
    if (consumerDouble != cgarods::bulletUsesDoublePrecision()) {
        std::printf("FAIL: consumer and plugin disagree on BT_USE_DOUBLE_PRECISION\n");
        return 1;
    }
    // The algebra through the installed headers and library: a quarter turn about +z.
    const cga::Vec3 y = cga::apply(cga::rotor({0, 0, 1}, M_PI / 2), cga::Vec3{1, 0, 0});
    if (std::strlen(cgarods::version()) == 0 || m.s != 1.0 || std::fabs(y.y - 1.0) > 1e-12) {
        std::printf("FAIL: bad version or motor\n");
        return 1;
    }
    const double fallen = cgarods::bulletFallDistance();
    std::printf("sphere fell %.3f m in 1 s\n", fallen);
    if (std::fabs(fallen - 4.9) > 0.2) {
        std::printf("FAIL: expected about 4.9 m\n");
        return 1;
    }
    return 0;
}
