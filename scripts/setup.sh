#!/usr/bin/env bash
# The set-up command of the README: install the Debian packages, build, locate (or download) the
# MakeHuman assets, and run the embedded default main job (`bodyshape demo`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${BODYSHAPE_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j "$(nproc)"
"$BUILD_DIR/bodyshape" assets
"$BUILD_DIR/bodyshape" demo --out out/demo
