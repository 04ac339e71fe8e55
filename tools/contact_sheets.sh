#!/usr/bin/env bash
# A contact sheet of every bundled demo (demos/scenes/*.json): `cgarods run NAME --seconds S
# --sheet OUT/NAME.png`, 8 frames over the run from the scene's camera (top row) and from the
# side (bottom row). Builds nothing: the cgarods command must be built in BUILD_DIR.
#
# Usage: tools/contact_sheets.sh [BUILD_DIR [OUT_DIR]] [--seconds S] [-- CGAROD_ARGS...]
#   BUILD_DIR default build, OUT_DIR default BUILD_DIR/sheets (relative to the repository root);
#   S simulated seconds a demo, default $CGAROD_SHEET_SECONDS or 4; CGAROD_ARGS go to every run
#   (e.g. -- --sheet-frames 6 --width 240 --height 180).
# Prints a line per demo (its sheet and its run's summary line); exits 1 if any run failed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

seconds=${CGAROD_SHEET_SECONDS:-4}
positional=()
extra=()
while (($#)); do
    case "$1" in
        --seconds)
            [[ $# -ge 2 ]] || { echo "contact_sheets.sh: --seconds needs a value" >&2; exit 2; }
            seconds=$2
            shift 2
            ;;
        --seconds=*)
            seconds=${1#--seconds=}
            shift
            ;;
        --)
            shift
            extra=("$@")
            break
            ;;
        -h | --help)
            sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
            exit 0
            ;;
        -*)
            echo "contact_sheets.sh: unknown option $1 (see --help)" >&2
            exit 2
            ;;
        *)
            positional+=("$1")
            shift
            ;;
    esac
done
if ((${#positional[@]} > 2)); then
    echo "contact_sheets.sh: at most BUILD_DIR and OUT_DIR (see --help)" >&2
    exit 2
fi
build_dir=${positional[0]:-build}
out_dir=${positional[1]:-$build_dir/sheets}

cli="$build_dir/tools/cgarods"
if [[ ! -x "$cli" ]]; then
    echo "contact_sheets.sh: $cli is not built (cmake --build $build_dir --target cgarods)" >&2
    exit 2
fi
mkdir -p "$out_dir"

failed=0
for scene in "$CGAROD_ROOT"/demos/scenes/*.json; do
    name=$(basename "$scene" .json)
    sheet="$out_dir/$name.png"
    log="$out_dir/$name.log"
    rc=0
    "$cli" run "$name" --seconds "$seconds" --sheet "$sheet" "${extra[@]}" >"$log" 2>&1 || rc=$?
    summary=$(grep -m1 '^summary:' "$log" || true)
    if ((rc == 0)); then
        echo "$sheet  ${summary:-(no summary line)}"
    else
        failed=1
        echo "$sheet  FAILED (exit $rc) ${summary}"
        tail -n 3 "$log" | sed 's/^/    /'
    fi
done
if ((failed)); then
    echo "contact_sheets.sh: some runs failed (their logs: $out_dir/*.log)" >&2
fi
exit $failed
