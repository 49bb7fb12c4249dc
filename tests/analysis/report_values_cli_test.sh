#!/bin/sh
# Issue 18 items 4 and 7 through the real CLIs, on the committed CI trace:
# - every count in a replay report, tracegen info --json and analysis compare --json is a JSON number
#   (jq type == "number"), and reports with quoted counts (the committed baseline) still read;
# - identical images: image.identical true, psnr_db absent; compare prints inf, not -96 %;
# - an undersized bank: finite psnr_db, reference and difference PNGs next to the replayed frame,
#   named in the report; hazards beyond the log counted (hazards_not_logged) and printed;
# - analysis bank-bound --banks 2 runs (one readable bank, one writable).
# Usage: report_values_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
cd "$2" || exit 1
trace=tests/data/ci/scene.trace

"$bin/replay" run $trace --config configs/memory/paper.pbtxt --fidelity data --report "$work/good.json" \
  --quiet || fail "replay (good) failed"
# every 64-bit count in totals and in every frame is a number, and 20000000-style comparisons work
jq -e '[.totals, .frames[]] | all(.[]; (.samples, .cycles, .hazards, .rdram_bytes, .subcube_fills,
        .stall_cycles.bank_wait) | type == "number")' "$work/good.json" >/dev/null ||
  fail "a count in totals/frames is not a JSON number"
jq -e '.sram.total_bits | type == "number"' "$work/good.json" >/dev/null || fail "sram.total_bits not a number"
jq -e '(.totals.cycles > 1000) and (.totals.cycles * 2 == .totals.cycles + .totals.cycles)' "$work/good.json" \
  >/dev/null || fail "cycles does not compare as a number"
jq -e '.config.cache.bank_size_voxels | type == "number"' "$work/good.json" >/dev/null ||
  fail "config.cache.bank_size_voxels (uint64) not a number"
# no quoted integer anywhere in the report
if jq -r '.. | strings' "$work/good.json" | grep -Eq '^-?[0-9]+$'; then fail "a quoted integer remains"; fi
jq -e '.image.identical == true and (.image | has("psnr_db") | not) and .image.differing_pixels == 0 and
       (.image.frames | all(.comparison.identical))' "$work/good.json" >/dev/null ||
  fail "identical images: want identical true and no psnr_db"
jq -e '.hazards_not_logged == 0' "$work/good.json" >/dev/null || fail "good run: hazards_not_logged != 0"

"$bin/tracegen" info $trace --json >"$work/info.json" || fail "tracegen info --json failed"
jq -e '(.total_samples | type == "number") and (.chunks | all(.[]; .stored_bytes | type == "number"))' \
  "$work/info.json" >/dev/null || fail "tracegen info --json: a count is not a number"
if jq -r '.. | strings' "$work/info.json" | grep -Eq '^-?[0-9]+$'; then fail "info: a quoted integer remains"; fi

# the committed baseline has quoted counts and psnr_db 999 (written before numbers); it still reads
jq -e '.totals.cycles | type == "string"' tests/data/ci/baseline.json >/dev/null ||
  fail "the fixture no longer has quoted counts: this test would not check the old form"
"$bin/analysis" compare tests/data/ci/baseline.json "$work/good.json" --json "$work/cmp.json" >"$work/cmp.txt" ||
  { cat "$work/cmp.txt"; fail "compare old baseline vs new report failed"; }
grep -E '^image.psnr_db +dB +inf +inf +0 +0% .*same' "$work/cmp.txt" >/dev/null ||
  { cat "$work/cmp.txt"; fail "compare does not print identical PSNR as inf, same"; }
grep -q -- '-9[0-9]\.[0-9]*%' "$work/cmp.txt" && fail "compare prints a -9x% change"
jq -e '.passed and (.metrics[] | select(.name == "image.psnr_db") | .base == "inf" and .new == "inf") and
       (.metrics[] | select(.name == "cycles") | (.base | type == "number") and .verdict == "same")' \
  "$work/cmp.json" >/dev/null || fail "compare --json: psnr inf / cycles number"

# undersized banks: hazards corrupt the image
"$bin/replay" run $trace --config configs/memory/paper.pbtxt --fidelity data --report "$work/bad.json" \
  --image-dir "$work/img" --set cache.bank_size_voxels=4096 >"$work/bad.txt" || fail "replay (bad) failed"
jq -e '.image.identical == false and (.image.psnr_db | type == "number") and .image.psnr_db < 200 and
       .image.max_abs_error > 0 and .image.max_abs_error <= 1' "$work/bad.json" >/dev/null ||
  fail "differing images: want identical false and a finite psnr_db"
jq -e '.hazards_not_logged == .totals.hazards - (.hazard_log | length) and .hazards_not_logged > 0' \
  "$work/bad.json" >/dev/null || fail "hazards_not_logged does not count the hazards beyond the log"
n=$(jq .hazards_not_logged "$work/bad.json")
grep -q "hazard: ... and $n more" "$work/bad.txt" || fail "the table does not say how many hazards are not logged"
for f in $(jq -r '.image.frames[] | select(.comparison.differing_pixels > 0) | .reference_png, .difference_png' \
             "$work/bad.json"); do
  [ -s "$f" ] || fail "report names $f, which was not written"
  case $f in "$work/img/"frame_*.reference.png | "$work/img/"frame_*.difference.png) ;; *) fail "unexpected name $f";; esac
done
[ "$(jq '[.image.frames[] | select(.comparison.differing_pixels > 0)] | length' "$work/bad.json")" -gt 0 ] ||
  fail "no frame differs"
[ "$(jq -r '[.image.frames[] | select(.comparison.differing_pixels == 0) | .reference_png] | map(select(. != "")) | length' \
     "$work/bad.json")" = 0 ] || fail "an identical frame names a reference image"
ls "$work"/img/*.reference.png >/dev/null 2>&1 || fail "no reference PNG written"
"$bin/analysis" compare "$work/good.json" "$work/bad.json" >"$work/cmp2.txt"; rc=$?
[ $rc = 1 ] || fail "compare good vs bad exited $rc, want 1"
grep -q "image.psnr_db (inf -> " "$work/cmp2.txt" || { cat "$work/cmp2.txt"; fail "psnr regression not shown as inf -> value"; }
grep -E '^image.max_abs_error +of full scale ' "$work/cmp2.txt" >/dev/null || fail "max_abs_error unit is not 'of full scale'"

# two banks per unit: bank-bound runs (replay accepts cache.banks 2 too)
"$bin/analysis" bank-bound --volume-edge 32 --n 4 --banks 2 --json "$work/bb2.json" >"$work/bb2.txt" ||
  { cat "$work/bb2.txt"; fail "bank-bound --banks 2 refused"; }
"$bin/analysis" bank-bound --volume-edge 32 --n 4 --banks 3 --json "$work/bb3.json" >/dev/null || fail "bank-bound --banks 3"
jq -e --slurpfile b3 "$work/bb3.json" '.[0].banks == 2 and .[0].bound_voxels >= $b3[0][0].bound_voxels' \
  "$work/bb2.json" >/dev/null || fail "two banks need at least the bound of three"
"$bin/analysis" bank-bound --volume-edge 32 --n 4 --banks 1 >/dev/null 2>"$work/bb1.err"; rc=$?
[ $rc = 2 ] && grep -q "error: --banks" "$work/bb1.err" || fail "bank-bound --banks 1: want exit 2 naming --banks"
echo "ok: counts are numbers; identical/inf PSNR; reference+difference PNGs; hazards_not_logged; --banks 2"
