#!/usr/bin/env bash
# The set-up command of the README, for a fresh Debian 12 machine: install the Debian packages,
# build (Release), locate (or download, checksum-verified) the MakeHuman assets, and run the
# embedded default main job (`bodyshape demo`), which writes its results under out/demo.
# Environment: BODYSHAPE_BUILD_DIR (build), BODYSHAPE_JOBS (nproc); BODYSHAPE_ASSETS to use an
# asset folder of your own (docs/ASSETS.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${BODYSHAPE_BUILD_DIR:-build}
JOBS=${BODYSHAPE_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j "$JOBS"
"$BUILD_DIR/bodyshape" assets
"$BUILD_DIR/bodyshape" demo --out out/demo
