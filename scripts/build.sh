#!/usr/bin/env bash
# Configures and builds dsag into ./build (or $DSAG_BUILD_DIR). Extra
# arguments go to CMake's configure step, e.g. -DDSAG_SANITIZE=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${DSAG_BUILD_DIR:-build}
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=${DSAG_BUILD_TYPE:-RelWithDebInfo} "$@"
cmake --build "$build_dir" -j "$(nproc)"
