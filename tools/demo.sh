#!/usr/bin/env bash
# Installs dependencies, configures and builds (same build dir as tools/test.sh), then runs the
# demo.
#
# Usage: tools/demo.sh [CMAKE_ARGS...] [-- DEMO_ARGS...]
#   build dir $CGAROD_BUILD_DIR (default build), Release; CGAROD_CMAKE_ARGS as in test.sh.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

cmake_args=()
while (($#)); do
    if [[ "$1" == "--" ]]; then
        shift
        break
    fi
    cmake_args+=("$1")
    shift
done

cgarods_setup

build_dir=${CGAROD_BUILD_DIR:-build}
cgarods_configure_build "$build_dir" -DCMAKE_BUILD_TYPE=Release "${cmake_args[@]}"

demo="$build_dir/demos/cga_sanity"
if [[ ! -x "$demo" ]]; then
    echo "demo.sh: $demo was not built (demos/cga_sanity.cpp missing or CGAROD_BUILD_DEMOS=OFF)" >&2
    exit 1
fi
echo "== run $demo $*"
"$demo" "$@"
