#!/bin/sh
# replay's subcube level and the recorded Need lists (formats/FORMAT.md §5 "Need lists", replay/MODEL.md
# §8 S1) through the CLIs: a trace tracegen records carries them and the report says "recorded"; the CI
# trace (format 1.0) is replayed from its sub-cube stream and the report says why; so are demand fetch
# and segment_rows > 0.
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

# the oracle prefetcher takes its Need(w) from the recorded lists too (tests/fidelity/subcube_need_test.cpp
# holds both prefetchers' reports on the lists to the stream path's: equal with one pipeline)
"$bin/replay" run "$work/t.trace" --config "$cfg" --set prefetch.mode=ORACLE --fidelity subcube --json "$work/oracle.json" \
  --quiet || fail "replay (oracle)"
grep -q '"subcube_need": "recorded"' "$work/oracle.json" || fail "oracle: $(field subcube_need "$work/oracle.json")"

# the other levels do not read the lists: subcube_need is empty
"$bin/replay" run "$work/t.trace" --config "$cfg" --fidelity analytic --json "$work/an.json" --quiet || fail "replay analytic"
grep -q '"subcube_need": ""' "$work/an.json" || fail "analytic: $(field subcube_need "$work/an.json")"
echo "PASS"
