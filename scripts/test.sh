#!/usr/bin/env bash
# The test command of the README (and of CI, through .ci/run):
#   1. configure (Release) if needed, build, and run the whole GoogleTest suite through CTest;
#   2. the sanitizer pass: a second build tree with AddressSanitizer + UndefinedBehaviorSanitizer
#      (BODYSHAPE_SANITIZE=ON) building and running a fast subset of the suites (only the
#      files that define them). On by default in CI (CI=true); elsewhere opt in with
#      BODYSHAPE_SANITIZE_TESTS=1 (or opt out with =0).
# Extra arguments go to the first ctest run (e.g. `bash scripts/test.sh -R Assets`).
# Exits non-zero when a build or any test fails (both passes run, so one report shows all).
#
# Environment: BODYSHAPE_BUILD_DIR (build), BODYSHAPE_JOBS (nproc), BODYSHAPE_SANITIZE_TESTS,
# BODYSHAPE_SANITIZE_BUILD_DIR (build-sanitize), BODYSHAPE_SANITIZE_SUITES (see below).
set -euo pipefail
cd "$(dirname "$0")/.."

BUILD_DIR=${BODYSHAPE_BUILD_DIR:-build}
JOBS=${BODYSHAPE_JOBS:-$(nproc)}
if [ "${CI:-}" = "true" ]; then sanitize_default=1; else sanitize_default=0; fi
SANITIZE=${BODYSHAPE_SANITIZE_TESTS:-$sanitize_default}
SANITIZE_DIR=${BODYSHAPE_SANITIZE_BUILD_DIR:-build-sanitize}
# GoogleTest suites run under the sanitizers: prefixes of suite names (the part of a test name
# before the '.'), space-separated. The parsers and file handling, where a memory error would
# hide. Extend the list here (or override it through the environment).
SANITIZE_SUITES=${BODYSHAPE_SANITIZE_SUITES:-"Obj Ply MeshIo Npz AtomicFile OutputFolder Assets Topology Bvh MakeHumanTarget ProxyReader ReportEval ReportInput ReportFit Plot BatchSlurm"}

status=0

# --- 1. The whole suite, Release. ---
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$BUILD_DIR" -j "$JOBS"
ctest --test-dir "$BUILD_DIR" --output-on-failure --no-tests=error -j "$JOBS" "$@" || status=1

# --- 2. The sanitizer pass. ---
if [ "$SANITIZE" = "1" ]; then
  read -r -a suites <<<"$SANITIZE_SUITES"
  alternatives="$(IFS='|'; echo "${suites[*]}")"
  regex="^($alternatives)[A-Za-z0-9_]*\\."
  # Only the test files that define these suites are built under the sanitizers.
  files=$(grep -rlE "^TEST(_F|_P)?\(($alternatives)[A-Za-z0-9_]*," tests | sort | sed 's#^tests/##' |
    paste -sd';')
  [ -n "$files" ] || { echo "test.sh: no test file defines the suites ${suites[*]}" >&2; exit 1; }
  echo "test.sh: sanitizer pass (ASan+UBSan, $SANITIZE_DIR) on suites: ${suites[*]}"
  cmake -S . -B "$SANITIZE_DIR" -G Ninja -DBODYSHAPE_SANITIZE=ON \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBODYSHAPE_BUILD_BENCH=OFF -DBODYSHAPE_PYTHON=OFF \
    -DBODYSHAPE_TEST_FILES="$files" >/dev/null
  cmake --build "$SANITIZE_DIR" -j "$JOBS" --target bodyshape_tests
  # Any report is fatal (UBSan is built with -fno-sanitize-recover); print stacks.
  ASAN_OPTIONS=${ASAN_OPTIONS:-"detect_leaks=1:halt_on_error=1:strict_string_checks=1"} \
    UBSAN_OPTIONS=${UBSAN_OPTIONS:-"print_stacktrace=1:halt_on_error=1"} \
    ctest --test-dir "$SANITIZE_DIR" --output-on-failure --no-tests=error -j "$JOBS" \
    -R "$regex" || status=1
fi

if [ "$status" -ne 0 ]; then
  echo "test.sh: FAILED (see the test output above)" >&2
else
  echo "test.sh: all tests passed"
fi
exit "$status"
