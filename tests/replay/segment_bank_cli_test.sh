#!/bin/sh
# Segments at least as tall as the slice are the slice (replay/MODEL.md §1, §4): on a paper-framed trace
# (N x N grid, N = 32) segment_rows 32 and 100000 replay as segment_rows 0 at every level: the same bank
# (the slice rule N^2 * 4n, not 3n * N * S_z, which grew without bound with S_z) and the same totals and
# frames; one row less (31) is two segments per slice and the segment rule.
# Usage: segment_bank_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
cfg=$src/configs/memory/paper-1-pipeline.pbtxt

"$bin/tracegen" record --volume shepp-logan:size=32 --path paper:frames=2 --framing paper --out "$work/t.trace" \
  --quiet || fail "tracegen record"

# prints the fields a segment_rows value may change: the bank, the totals and every frame's figures
figures() {
  python3 -c 'import json, sys
r = json.load(open(sys.argv[1]))
print(r["sram"]["bank_voxels_total"], json.dumps(r["totals"], sort_keys=True), json.dumps(r["frames"], sort_keys=True))' "$1"
}
for level in timing subcube analytic; do
  for s in 0 31 32 100000; do
    "$bin/replay" run "$work/t.trace" --config "$cfg" --set segment_rows=$s --fidelity $level --json "$work/$level.$s.json" \
      --quiet || fail "replay $level segment_rows=$s"
    figures "$work/$level.$s.json" > "$work/$level.$s.txt" || fail "reading $level.$s.json"
  done
  read -r bank rest < "$work/$level.0.txt"
  [ "$bank" = 16384 ] || fail "$level: slice bank $bank, expected 32^2 * 4 * 4 = 16384"
  for s in 32 100000; do
    cmp -s "$work/$level.0.txt" "$work/$level.$s.txt" ||
      fail "$level: segment_rows=$s differs from segment_rows=0: $(head -c 300 "$work/$level.$s.txt")"
    grep -q '"segment_rows": '$s "$work/$level.$s.json" || fail "$level: the report does not echo segment_rows $s"
  done
  read -r bank rest < "$work/$level.31.txt"
  [ "$bank" = 11904 ] || fail "$level: segment_rows=31 bank $bank, expected 3 * 4 * 32 * 31 = 11904"
done
echo "PASS"
