#!/bin/sh
# replay's analytic level and the FRAME_INFO summary (formats/FORMAT.md §5, replay/MODEL.md §8) through
# the CLIs: a trace tracegen records carries the summary and the report says "recorded"; the CI trace,
# written by format 1.0 without it, is still replayed, with the summary computed on the fly and the
# report saying so; so is a config whose segment_rows no recorded summary is cut for, and a trace
# recorded with --segment-summaries serves that config from FRAME_INFO.
# Usage: analytic_summary_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
cfg=$src/configs/memory/paper.pbtxt

"$bin/tracegen" record --volume marschner-lobb:size=40 --path orbit:frames=2 --image 48x48 --out "$work/t.trace" \
  --quiet || fail "tracegen record"
"$bin/tracegen" info "$work/t.trace" >"$work/info.txt" || fail "tracegen info"
grep -q "1\.2" "$work/info.txt" || fail "tracegen info does not show format 1.2: $(head -3 "$work/info.txt")"

"$bin/replay" run "$work/t.trace" --config "$cfg" --fidelity analytic --json "$work/rec.json" --quiet || fail "replay (recorded)"
grep -q '"analytic_summary": "recorded"' "$work/rec.json" || fail "recorded summary not used: $(grep analytic_summary "$work/rec.json")"

old=$src/tests/data/ci/scene.trace
"$bin/replay" run "$old" --config "$cfg" --fidelity analytic --json "$work/old.json" --quiet || fail "replay (format 1.0 trace)"
grep -q '"analytic_summary": "computed on the fly: the trace has no FRAME_INFO summary' "$work/old.json" ||
  fail "1.0 trace: $(grep analytic_summary "$work/old.json")"

"$bin/replay" run "$work/t.trace" --config "$cfg" --set segment_rows=16 --fidelity analytic --json "$work/seg.json" \
  --quiet || fail "replay (segment_rows 16)"
grep -q '"analytic_summary": "computed on the fly: no recorded summary is cut for segment_rows 16 (recorded: 0)"' \
  "$work/seg.json" || fail "segments: $(grep analytic_summary "$work/seg.json")"

# --segment-summaries records that cut too, and the analytic level then uses it, with the same figures
"$bin/tracegen" record --volume marschner-lobb:size=40 --path orbit:frames=2 --image 48x48 --segment-summaries 16,24 \
  --out "$work/s.trace" --quiet || fail "tracegen record --segment-summaries"
"$bin/replay" run "$work/s.trace" --config "$cfg" --set segment_rows=16 --fidelity analytic --json "$work/seg2.json" \
  --quiet || fail "replay (segment_rows 16, recorded)"
grep -q '"analytic_summary": "recorded"' "$work/seg2.json" || fail "recorded segments: $(grep analytic_summary "$work/seg2.json")"
[ "$(grep '"cycles"' "$work/seg.json" | head -1)" = "$(grep '"cycles"' "$work/seg2.json" | head -1)" ] ||
  fail "recorded and computed segment summaries give different cycles"
"$bin/tracegen" record --volume marschner-lobb:size=40 --path orbit:frames=1 --image 48x48 --segment-summaries 16,16 \
  --out "$work/bad.trace" --quiet 2>"$work/err.txt" && fail "a repeated --segment-summaries value was accepted"
grep -q 'segment-summaries.*twice' "$work/err.txt" || fail "repeated value: $(cat "$work/err.txt")"

# the other levels do not use the summary: their analytic_summary is empty
"$bin/replay" run "$work/t.trace" --config "$cfg" --fidelity timing --json "$work/timing.json" --quiet || fail "replay timing"
grep -q '"analytic_summary": ""' "$work/timing.json" || fail "timing: $(grep analytic_summary "$work/timing.json")"
echo "PASS"
