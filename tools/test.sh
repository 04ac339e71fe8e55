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
# The default pass builds everything (benchmarks and tools too); --sanitize and --float build
# what their tests run (the targets cgarods_tests, cgarods_tests_LABEL).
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
    CGAROD_TARGETS=(cgarods_tests_plugin cgarods_tests_bullet cgarods_tests_fcl cgarods_tests_render cgarods_tests_contact)
elif ((sanitize)); then
    build_dir=${CGAROD_ASAN_BUILD_DIR:-build-asan}
    defaults=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DCGAROD_SANITIZE=ON)
    CGAROD_TARGETS=(cgarods_tests)
    cgarods_sanitizer_env
    # The longest scene runs (over 35 s each under the sanitizers: 13 of the pass's 30 CPU
    # minutes) are left to the release and float passes: each is a longer run of code that
    # shorter tests run here too (in the comment after it).
    skip=(
        'BulletCoupling\.RodRestsOnAnotherRod$'              # ContactHold.RodAcrossARod*, demo_many_rods
        'Warping\.EveryIntegratorAndSolverRunsWarped$'       # each warped integrator's own tests
        'DemoContact\.TruePenetrationWithinItsBound/"rod_field"$'  # Parallel.RodField*, demo_rod_field
        'Golden\.RodField$'                                  # Parallel.RodField* (the same scene)
        'BulletCoupling\.BallRestsOnPinnedRodWithTheStaticSag$'  # demo_ball_hits_rod, DemoContact
        'ContactHold\.PileOfRodsOnADynamicBox$'              # DemoContact many_rods, rod_on_boxes
        'ContactHold\.ImplicitPileConverges.*$'              # ImplicitNewton.*, ContactHold.ImplicitDemo*
        'DemoContact\.TruePenetrationWithinItsBound/"cables"$'  # ImplicitCoupling.*, demo_cables
        'Fcl\.SameScenesAsBulletShapesAgree$'                # Fcl.EveryGeometryStopsAFallingRod
    )
    labels=(-E "$(IFS='|'; echo "${skip[*]}")")
else
    build_dir=${CGAROD_BUILD_DIR:-build}
    defaults=(-DCMAKE_BUILD_TYPE=Release)
fi

cgarods_configure_build "$build_dir" "${defaults[@]}" "${user_args[@]}"

echo "== test $build_dir"
ctest --test-dir "$build_dir" --output-on-failure -j2 "${labels[@]}"
