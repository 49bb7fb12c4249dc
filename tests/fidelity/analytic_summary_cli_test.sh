#!/bin/sh
# replay's analytic level and the FRAME_INFO summary (formats/FORMAT.md §5, replay/MODEL.md §8) through
# the CLIs: a trace tracegen records carries the summary and the report says "recorded"; the CI trace,
# written by format 1.0 without it, is still replayed, with the summary computed on the fly and the
# report saying so; so is a config whose segment_rows differ from the recorded summary's.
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
grep -q '"analytic_summary": "computed on the fly: the recorded summary is cut for segment_rows 0, the config has 16"' \
  "$work/seg.json" || fail "segments: $(grep analytic_summary "$work/seg.json")"

# the other levels do not use the summary: their analytic_summary is empty
"$bin/replay" run "$work/t.trace" --config "$cfg" --fidelity timing --json "$work/timing.json" --quiet || fail "replay timing"
grep -q '"analytic_summary": ""' "$work/timing.json" || fail "timing: $(grep analytic_summary "$work/timing.json")"
echo "PASS"
