#!/usr/bin/env bash
# Regenerates the figures of README.md's "Fast and accurate" section: builds (Release, the same
# build dir as tools/test.sh), then runs
#   - the run-time-against-error sweep, cgarods_accuracy, into tools/accuracy/results/
#     (accuracy.csv, accuracy_<problem>.png, accuracy.md), about 40 minutes on 2 cores;
#   - the stress suite, cgarods_stress, into tools/stress/results.md and results.csv (its exit
#     code is 1 while a case fails: the run goes on, the table says which);
#   - bullet_bench's skipping and threads benchmarks, into tools/bench/results.md.
# Run it on a quiet machine: the figures are timings.
#
# Usage: tools/figures.sh [CMAKE_ARGS...]   (CGAROD_BUILD_DIR and CGAROD_CMAKE_ARGS as in test.sh)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

cgarods_setup
build_dir=${CGAROD_BUILD_DIR:-build}
cgarods_configure_build "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@"

echo "== run time against error"
"$build_dir/tools/accuracy/cgarods_accuracy" --out tools/accuracy/results

echo "== stress suite"
status=0
"$build_dir/tools/stress/cgarods_stress" --csv tools/stress/results.csv >tools/stress/results.md || status=$?
if ((status > 1)); then exit "$status"; fi
cat tools/stress/results.md

echo "== skipping and threads"
"$build_dir/tools/bullet_bench" --benchmark_filter='Skip|Parallel' --benchmark_repetitions=5 \
    | sed -n '/^| /p' >tools/bench/results.md
cat tools/bench/results.md
