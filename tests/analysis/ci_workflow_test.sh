#!/bin/sh
# The copyable CI workflow (docs/ci/github-actions.yml) cannot drift: its "replay and compare" step
# is taken from the YAML and run as written (sh -e, as a GitHub Actions container runs it), from a
# scratch project root whose build/bin is this build. It must pass on the committed baseline (exit
# 0, the Markdown table appended to $GITHUB_STEP_SUMMARY, JSON and JUnit outputs valid) and fail
# (exit 1, the regression in all three) against a baseline that was faster.
# Usage: ci_workflow_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
python3 -c '
import sys, yaml
wf = yaml.safe_load(open(sys.argv[1]))
steps = [s for s in wf["jobs"]["gate"]["steps"] if s.get("name") == "replay and compare"]
assert len(steps) == 1, "no single step named \"replay and compare\""
sys.stdout.write(steps[0]["run"])
' "$src/docs/ci/github-actions.yml" >"$work/step.sh" || fail "cannot read the step from docs/ci/github-actions.yml"
grep -q "analysis compare tests/data/ci/baseline.json new.json" "$work/step.sh" || fail "the step does not run the documented gate"

# a project root: the sources the step reads, this build as build/bin
setup_root() {
  root=$work/$1
  mkdir -p "$root/build" "$root/tests/data/ci"
  ln -s "$bin" "$root/build/bin"
  ln -s "$src/configs" "$root/configs"
  ln -s "$src/tests/data/ci/scene.trace" "$root/tests/data/ci/scene.trace"
  cp "$src/tests/data/ci/baseline.json" "$root/tests/data/ci/baseline.json"
  : >"$root/summary.md"
}
run_step() { (cd "$root" && GITHUB_STEP_SUMMARY=$root/summary.md sh -e "$work/step.sh") >"$root/out" 2>&1; }

setup_root pass
run_step; rc=$?
[ $rc = 0 ] || { cat "$root/out"; fail "the workflow step exited $rc on the committed baseline, want 0"; }
grep -q "^# Replay comparison" "$root/summary.md" || fail "the job summary has no comparison table"
grep -q "all metrics within tolerance" "$root/summary.md" || fail "the job summary does not say the gate passed"
jq -e '.passed == true and (.metrics | length) > 20' "$root/compare.json" >/dev/null || fail "compare.json: not passed"
xmllint --noout "$root/compare.junit.xml" || fail "compare.junit.xml is not well-formed XML"
grep -q '<testsuite [^>]*failures="0"' "$root/compare.junit.xml" || fail "compare.junit.xml reports failures"

# a baseline 10% faster than this design: the same step must fail and say why
setup_root fail
jq '.totals.cycles = ((.totals.cycles | tonumber) * 0.9 | floor)' "$src/tests/data/ci/baseline.json" \
  >"$root/tests/data/ci/baseline.json"
run_step; rc=$?
[ $rc = 1 ] || { cat "$root/out"; fail "the workflow step exited $rc against a faster baseline, want 1"; }
grep -q "regression.*cycles" "$root/summary.md" || fail "the job summary does not name the cycles regression"
jq -e '.passed == false and any(.metrics[]; .name == "cycles" and .verdict == "REGRESSED")' "$root/compare.json" \
  >/dev/null || fail "compare.json does not mark cycles REGRESSED"
grep -q '<testcase classname="volmem.compare" name="cycles">' "$root/compare.junit.xml" || fail "no cycles test case"
grep -q '<failure message="cycles (' "$root/compare.junit.xml" || fail "compare.junit.xml has no cycles failure"
echo "ok: docs/ci/github-actions.yml step: exit 0 on the baseline, exit 1 naming cycles on a faster one"
