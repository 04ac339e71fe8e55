#!/usr/bin/env bash
# Installs dependencies, configures, builds and runs every test.
#
# Usage: tools/test.sh [--sanitize | --float] [CMAKE_ARGS...]
#   default      build dir $CGAROD_BUILD_DIR (default build), Release
#   --sanitize   build dir $CGAROD_ASAN_BUILD_DIR (default build-asan), RelWithDebInfo,
#                CGAROD_SANITIZE=ON (ASan + UBSan, halt on first error)
#   --float      build dir $CGAROD_FLOAT_BUILD_DIR (default build-float), Release, against
#                Bullet's float libraries (CGAROD_BULLET_DOUBLE=OFF), without the FCL back-end
#                and without video (CGAROD_WITH_FCL=OFF, CGAROD_WITH_VIDEO=OFF); runs the tests
#                that touch Bullet (labels plugin, bullet, render, contact) and shows fcl and the
#                rendering tests skipped
# Extra configure arguments: CGAROD_CMAKE_ARGS, then the command line (later wins), e.g.
#   tools/test.sh -DCGAROD_BULLET_DOUBLE=OFF
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

sanitize=0
float=0
user_args=()
for arg in "$@"; do
    case "$arg" in
    --sanitize) sanitize=1 ;;
    --float) float=1 ;;
    *) user_args+=("$arg") ;;
    esac
done

cgarods_setup

labels=()
if ((sanitize && float)); then
    echo "tools/test.sh: --sanitize and --float are separate passes" >&2
    exit 2
elif ((float)); then
    build_dir=${CGAROD_FLOAT_BUILD_DIR:-build-float}
    defaults=(-DCMAKE_BUILD_TYPE=Release -DCGAROD_BULLET_DOUBLE=OFF -DCGAROD_WITH_FCL=OFF -DCGAROD_WITH_VIDEO=OFF)
    labels=(-L "plugin|bullet|fcl|render|contact")
elif ((sanitize)); then
    build_dir=${CGAROD_ASAN_BUILD_DIR:-build-asan}
    defaults=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DCGAROD_SANITIZE=ON)
    cgarods_sanitizer_env
else
    build_dir=${CGAROD_BUILD_DIR:-build}
    defaults=(-DCMAKE_BUILD_TYPE=Release)
fi

cgarods_configure_build "$build_dir" "${defaults[@]}" "${user_args[@]}"

echo "== test $build_dir"
ctest --test-dir "$build_dir" --output-on-failure -j2 "${labels[@]}"
