#!/bin/sh
# replay's subcube level and the recorded Need lists (formats/FORMAT.md §5 "Need lists", replay/MODEL.md
# §8 S1) through the CLIs: a trace tracegen records carries them and the report says "recorded"; the CI
# trace (format 1.0) is replayed from its sub-cube stream and the report says why; so are demand fetch
# and segment_rows > 0. With one pipeline both sources give the same cycles.
# Usage: subcube_need_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
cfg=$src/configs/memory/paper.pbtxt
field() { grep "\"$1\":" "$2" | head -n 1; }

"$bin/tracegen" record --volume marschner-lobb:size=40 --path orbit:frames=2 --image 48x48 --out "$work/t.trace" \
  --quiet || fail "tracegen record"
"$bin/replay" run "$work/t.trace" --config "$cfg" --fidelity subcube --json "$work/rec.json" --quiet || fail "replay (recorded)"
grep -q '"subcube_need": "recorded"' "$work/rec.json" || fail "Need lists not used: $(field subcube_need "$work/rec.json")"

old=$src/tests/data/ci/scene.trace
"$bin/replay" run "$old" --config "$cfg" --fidelity subcube --json "$work/old.json" --quiet || fail "replay (format 1.0 trace)"
grep -q '"subcube_need": "computed from the sub-cube stream: the trace has no Need lists (recorded before format 1.2)"' \
  "$work/old.json" || fail "1.0 trace: $(field subcube_need "$work/old.json")"

"$bin/replay" run "$work/t.trace" --config "$src/configs/memory/paper-no-prefetch.pbtxt" --fidelity subcube \
  --json "$work/none.json" --quiet || fail "replay (no prefetch)"
grep -q '"subcube_need": "computed from the sub-cube stream: demand fetch (prefetch NONE) replays every row touch"' \
  "$work/none.json" || fail "no prefetch: $(field subcube_need "$work/none.json")"
"$bin/replay" run "$work/t.trace" --config "$cfg" --set segment_rows=16 --fidelity subcube --json "$work/seg.json" \
  --quiet || fail "replay (segment_rows 16)"
grep -q '"subcube_need": "computed from the sub-cube stream: segment_rows is 16' "$work/seg.json" ||
  fail "segments: $(field subcube_need "$work/seg.json")"

# one pipeline: the recorded lists and the stream (oracle prefetch reads the stream's Need lists both
# ways, geometric prefetch the geometry) give the very same cycles, fills and rotations
one=$src/configs/memory/paper-1-pipeline.pbtxt
for mode in GEOMETRIC ORACLE; do
  "$bin/replay" run "$work/t.trace" --config "$one" --set prefetch.mode=$mode --fidelity subcube --json "$work/one-rec.json" \
    --quiet || fail "replay one pipeline ($mode)"
  grep -q '"subcube_need": "recorded"' "$work/one-rec.json" || fail "$mode: $(field subcube_need "$work/one-rec.json")"
  "$bin/replay" run "$work/t.trace" --config "$one" --set prefetch.mode=$mode --set segment_rows=100000 --fidelity subcube \
    --json "$work/one-stream.json" --quiet || fail "replay one pipeline, stream ($mode)"
  for f in cycles subcube_fills bank_rotations; do
    [ "$(field $f "$work/one-rec.json")" = "$(field $f "$work/one-stream.json")" ] ||
      fail "$mode $f: recorded $(field $f "$work/one-rec.json"), stream $(field $f "$work/one-stream.json")"
  done
done

# the other levels do not read the lists: subcube_need is empty
"$bin/replay" run "$work/t.trace" --config "$cfg" --fidelity analytic --json "$work/an.json" --quiet || fail "replay analytic"
grep -q '"subcube_need": ""' "$work/an.json" || fail "analytic: $(field subcube_need "$work/an.json")"
echo "PASS"
