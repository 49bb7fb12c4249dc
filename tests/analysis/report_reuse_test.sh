#!/bin/sh
# analysis report --out DIR over an earlier report (issue: stale results presented as new): results
# made with the same inputs are reused (an interrupted report resumes), results made from another
# trace under the same name are refused with exit 2 naming what differs, and --force makes them
# again, so report.md never shows an older scene's numbers. The n sweep's re-recorded traces follow
# the same rule. Usage: report_reuse_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
record() {  # volume spec -> $work/scene.trace
  "$bin/tracegen" record --volume "$1" --path orbit:frames=1 --image 24x24 --out "$work/scene.trace" --quiet ||
    fail "record $1"
}
report() {
  "$bin/analysis" report --trace "$work/scene.trace" --out "$work/r" --banks 2 --latencies 60 --n 2 \
    --jobs 2 "$@" >"$work/out" 2>"$work/err"
}

record marschner-lobb:size=16
report || fail "first report: $(cat "$work/err")"
grep -q "marschner-lobb:size=16" "$work/r/report.md" || fail "report.md does not name the first volume"
# the generated plot scripts name their files relative to the report directory (it can be moved)
for gp in "$work"/r/*.gp; do
  grep -q "$work" "$gp" && fail "$gp names the absolute path of the run: $(grep "$work" "$gp")"
done
grep -q "set output 'breakdown.png'" "$work/r/breakdown.gp" || fail "breakdown.gp does not name breakdown.png"
[ -s "$work/r/fps_vs_banks.png" ] || fail "no fps_vs_banks.png"
full_first=$(jq -r '.totals.cycles | tonumber' "$work/r/reports/full.json")

# the same inputs again: every replay is reused, nothing is made anew
report || fail "second report with the same inputs: $(cat "$work/err")"
grep -q "reusing 1[0-9]* of" "$work/err" || fail "the same inputs were not reused: $(cat "$work/err")"
grep -q "(reused: same inputs)" "$work/err" || fail "no run says it was reused"

# another scene recorded under the same trace name: refused, exit 2, nothing changed
record shepp-logan:size=20
before=$(cat "$work/r/report.md")
report
rc=$?
[ $rc = 2 ] || fail "stale results not refused: exit $rc ($(cat "$work/err"))"
grep -q "made with other inputs" "$work/err" || fail "the refusal does not say why: $(cat "$work/err")"
grep -q "another trace" "$work/err" || fail "the refusal does not name the changed trace: $(cat "$work/err")"
grep -q -- "--force" "$work/err" || fail "the refusal does not name --force: $(cat "$work/err")"
[ "$(cat "$work/r/report.md")" = "$before" ] || fail "a refused report changed report.md"

# --force makes everything again from the new scene, the n=2 trace included
report --force || fail "report --force: $(cat "$work/err")"
grep -q "shepp-logan:size=20" "$work/r/report.md" || fail "report.md does not name the new volume after --force"
full_new=$(jq -r '.totals.cycles | tonumber' "$work/r/reports/full.json")
[ "$full_new" != "$full_first" ] || fail "the full design's cycles did not change with the scene ($full_new)"
grep -q "recording the scene with n=2" "$work/err" || fail "--force did not record the n=2 trace again"

# another config for the same run name (here: another fidelity) is refused too
report --fidelity analytic
[ $? = 2 ] || fail "a report at another fidelity over timing results was not refused"
grep -q "fidelity timing, now analytic" "$work/err" || fail "the refusal does not name the fidelity: $(cat "$work/err")"

# an edge trace whose source is unknown (e.g. made by an older volmem) is refused, not reused
rm "$work/r/traces/n2.trace.source"
report
[ $? = 2 ] || fail "an n trace of unknown origin was reused"
grep -q "n2.trace" "$work/err" || fail "the refusal does not name the n trace: $(cat "$work/err")"
echo "report reuse: ok"
