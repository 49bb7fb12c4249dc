#!/bin/sh
# The worked CI example (docs/ci-example.md) holds: the committed baseline passes, a slower memory
# design (no prefetch) fails with exit 1 naming fps, an undersized bank (hazards, corrupted image)
# fails with exit 1 naming hazards and differing pixels. Usage: ci_example_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
cd "$2" || exit 1
CI_OUT=$work sh tests/data/ci/check.sh "$bin" >"$work/same.out" 2>&1; rc=$?
[ $rc = 0 ] || { cat "$work/same.out"; fail "baseline check exited $rc, want 0"; }
CI_OUT=$work sh tests/data/ci/check.sh "$bin" --set prefetch.mode=NONE >"$work/slow.out" 2>&1; rc=$?
[ $rc = 1 ] || { cat "$work/slow.out"; fail "no-prefetch check exited $rc, want 1"; }
grep -q "regression.*fps" "$work/slow.out" || fail "no-prefetch output does not name fps"
CI_OUT=$work sh tests/data/ci/check.sh "$bin" --set cache.bank_size_voxels=4096 >"$work/broken.out" 2>&1; rc=$?
[ $rc = 1 ] || { cat "$work/broken.out"; fail "undersized-bank check exited $rc, want 1"; }
grep -q "hazards (" "$work/broken.out" || fail "undersized-bank output does not name hazards"
grep -q "image.differing_pixels (" "$work/broken.out" || fail "undersized-bank output does not name differing pixels"
echo "ok: CI example 0 / 1 (slower) / 1 (wrong image)"
