#!/bin/bash
# README command 2: set up (packages, configure, build) and run the whole test suite with ctest.
# Tests labelled "large" (big volumes, long paths) are opt-in: configure with -DVOLMEM_LARGE_TESTS=ON, then ctest --test-dir build -L large
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
build=${VOLMEM_BUILD_DIR:-build}
ctest --test-dir "$build" -j"$(nproc)" --output-on-failure -LE large ${VOLMEM_CTEST_ARGS:-}
