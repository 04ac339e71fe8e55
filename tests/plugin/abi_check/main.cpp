// Links only if this file and the plugin agree on BT_USE_DOUBLE_PRECISION.
#include <cgarods/bullet/plugin.h>

#include <cstdio>

int main() {
    std::printf("cgarods %s\n", cgarods::version());
    return 0;
}
