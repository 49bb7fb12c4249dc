#!/bin/sh
# Data fidelity shades through tracegen's batch kernel (tracegen/render_kernel.h, run-time SIMD dispatch):
# every instruction-set path (VOLMEM_SIMD=baseline|avx2|avx512; those the CPU lacks are skipped) must
# give the same image bytes (the frame_NNNNN.exact files) on the CI trace, equal to the reference with
# the paper's memory and corrupted the same way with undersized banks, and the same report (the timing
# level's sample generator is compiled for the same paths); and one frame on 1 and 2 threads
# (data mode then adds a sample-generator thread) gives the same report and image.
# Usage: data_simd_paths_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
trace=$src/tests/data/ci/scene.trace
cfg=$src/configs/memory/paper.pbtxt

replay_data() {  # out_dir, extra arguments...
  out=$1
  shift
  "$bin/replay" run "$trace" --config "$cfg" --fidelity data --image-dir "$out" --json "$out.json" "$@" \
    >"$out.txt" 2>"$out.err"
}
differing() { sed -n 's/.*"differing_pixels": *\([0-9]*\).*/\1/p' "$1.json" | head -1; }

ran=0
for path in baseline avx2 avx512; do
  if ! VOLMEM_SIMD=$path replay_data "$work/$path"; then
    grep -q "does not support" "$work/$path.err" || fail "VOLMEM_SIMD=$path: $(cat "$work/$path.err")"
    echo "skipped: this CPU lacks $path"
    continue
  fi
  grep -q "image: identical to the reference" "$work/$path.txt" || fail "$path: image not exact: $(grep image: "$work/$path.txt")"
  VOLMEM_SIMD=$path replay_data "$work/$path-bad" --set cache.bank_size_voxels=128 ||
    fail "$path, undersized banks: $(cat "$work/$path-bad.err")"
  [ "$(differing "$work/$path-bad")" -gt 0 ] 2>/dev/null || fail "$path: undersized banks left the image exact"
  for d in "$work/$path" "$work/$path-bad"; do
    ls "$d"/*.exact >/dev/null 2>&1 || fail "no .exact images in $d"
    for f in "$d"/*.exact; do
      base=$(basename "$d" | sed "s/^$path/baseline/")
      cmp -s "$f" "$work/$base/$(basename "$f")" || fail "$(basename "$d")/$(basename "$f") differs from the baseline path's"
    done
  done
  [ "$(differing "$work/$path-bad")" = "$(differing "$work/baseline-bad")" ] || fail "$path: differing pixels differ from baseline's"
  # the sample generator takes the same path (replay/sample_generator.h): the same report
  for r in "$path" "$path-bad"; do
    b=$(echo "$r" | sed "s/^$path/baseline/")
    grep -v "replay speed" "$work/$r.txt" >"$work/$r.table"
    grep -v "replay speed" "$work/$b.txt" >"$work/$b.table"
    cmp -s "$work/$r.table" "$work/$b.table" || fail "$r: the report differs from the baseline path's"
  done
  ran=$((ran + 1))
done
[ $ran -ge 1 ] || fail "no SIMD path ran"

# one frame, 1 and 2 threads: the same table and image
replay_data "$work/t1" --frames 0 --threads 1 || fail "threads 1: $(cat "$work/t1.err")"
replay_data "$work/t2" --frames 0 --threads 2 || fail "threads 2: $(cat "$work/t2.err")"
grep -v "replay speed" "$work/t1.txt" >"$work/t1.table"
grep -v "replay speed" "$work/t2.txt" >"$work/t2.table"
cmp -s "$work/t1.table" "$work/t2.table" || fail "1 and 2 threads report differently: $(diff "$work/t1.table" "$work/t2.table")"
cmp -s "$work/t1/frame_00000.exact" "$work/t2/frame_00000.exact" || fail "1 and 2 threads render different images"
echo "PASS ($ran SIMD paths)"
