#!/usr/bin/env bash
# The test command of the README: configure and build (Release) if needed, then run the whole
# GoogleTest suite through CTest. Extra arguments go to ctest (e.g. -R Mesh).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BODYSHAPE_BUILD_DIR:-build}
JOBS=${BODYSHAPE_JOBS:-$(nproc)}
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$BUILD_DIR" -j "$JOBS"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" "$@"
