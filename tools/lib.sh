# Shared by tools/test.sh and tools/demo.sh; source it, do not run it.
#
# Environment:
#   CGAROD_CMAKE_ARGS   extra cmake configure arguments (word-split), before the command line's
#   CGAROD_GENERATOR    CMake generator (default Ninja)

CGAROD_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Build dirs and paths in arguments are relative to the repository root.
cd "$CGAROD_ROOT"

cgarods_setup() {
    "$CGAROD_ROOT/tools/setup.sh"
}

# cgarods_configure_build BUILD_DIR [CMAKE_ARGS...]
# Configures (the caller's defaults, then CGAROD_CMAKE_ARGS, then its own args: later wins) and
# builds with one job per core: everything, or the targets in the array CGAROD_TARGETS when the
# caller sets it (a pass that runs some tests builds what they run: tests/CMakeLists.txt,
# cgarods_tests_LABEL).
cgarods_configure_build() {
    local build_dir=$1
    shift
    local env_args=()
    if [[ -n "${CGAROD_CMAKE_ARGS:-}" ]]; then
        read -r -a env_args <<<"$CGAROD_CMAKE_ARGS"
    fi
    echo "== configure $build_dir: $* ${env_args[*]}"
    cmake -S "$CGAROD_ROOT" -B "$build_dir" -G "${CGAROD_GENERATOR:-Ninja}" "$@" "${env_args[@]}"
    echo "== build $build_dir"
    local targets=()
    if [[ -n "${CGAROD_TARGETS+set}" ]]; then
        targets=(--target "${CGAROD_TARGETS[@]}")
    fi
    cmake --build "$build_dir" -j"$(nproc)" "${targets[@]}"
}

# Can LeakSanitizer run here? It cannot under ptrace (debuggers, some containers/CI sandboxes),
# where every instrumented program would fail at exit.
cgarods_lsan_works() {
    local dir rc=0
    dir=$(mktemp -d)
    echo 'int main() { return 0; }' >"$dir/t.cpp"
    if "${CXX:-c++}" -fsanitize=address "$dir/t.cpp" -o "$dir/t" 2>/dev/null; then
        ASAN_OPTIONS=detect_leaks=1 "$dir/t" >/dev/null 2>&1 || rc=1
    else
        rc=1
    fi
    rm -rf "$dir"
    return $rc
}

# Runtime options for a CGAROD_SANITIZE build: stop at the first error. User-set options are
# appended, so they win. Exported before the build too: gtest_discover_tests runs the test
# binaries at build time.
cgarods_sanitizer_env() {
    local leaks=1
    if ! cgarods_lsan_works; then
        echo "note: LeakSanitizer does not work in this environment, running with detect_leaks=0"
        leaks=0
    fi
    export ASAN_OPTIONS="halt_on_error=1:detect_leaks=${leaks}:abort_on_error=0${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
    # Mesa's process-lifetime allocations (see the file).
    export LSAN_OPTIONS="suppressions=$CGAROD_ROOT/tools/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
    echo "ASAN_OPTIONS=$ASAN_OPTIONS"
    echo "LSAN_OPTIONS=$LSAN_OPTIONS"
    echo "UBSAN_OPTIONS=$UBSAN_OPTIONS"
}
