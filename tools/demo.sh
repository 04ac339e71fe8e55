#!/usr/bin/env bash
# Installs dependencies, configures and builds (same build dir as tools/test.sh), then runs the
# main job: `cgarods run rod_on_boxes` (a rod draped over rigid boxes, knocked by a ball), 6 s
# recorded off-screen to build/rod_on_boxes.mp4 with a PNG still every 3 s and the figures in
# build/rod_on_boxes.csv; or the cgarods command line given after --.
#
# Usage: tools/demo.sh [CMAKE_ARGS...] [-- CGAROD_ARGS...]
#   build dir $CGAROD_BUILD_DIR (default build), Release; CGAROD_CMAKE_ARGS as in test.sh.
#   e.g. tools/demo.sh -- run hanging_box --seconds 3; tools/demo.sh -- list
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

# The main job: the default mixed rigid/elastic demo, its video, stills and figures.
cli="$build_dir/tools/cgarods"
if [[ ! -x "$cli" ]]; then
    echo "demo.sh: $cli was not built (CGAROD_BUILD_TOOLS=OFF?)" >&2
    exit 1
fi
if (($# == 0)); then
    set -- run rod_on_boxes --seconds 6 --stats "$build_dir/rod_on_boxes.csv" \
        --record "$build_dir/rod_on_boxes.mp4" --png-every 90
fi
echo "== $cli $*"
"$cli" "$@"
