#!/bin/sh
# --frames beyond the trace through the tools: replay run and tracegen export refuse 0:5 of the
# 3-frame CI trace with exit 2 (bad input) and name the range, instead of clipping it to 0:3.
# Usage: frame_range_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
trace=$src/tests/data/ci/scene.trace
cfg=$src/configs/memory/paper.pbtxt

expect_refusal() {  # name, command...
  name=$1
  shift
  "$@" >"$work/out" 2>"$work/err"
  rc=$?
  [ $rc = 2 ] || fail "$name: exit $rc, expected 2 ($(cat "$work/err"))"
  grep -q -- "--frames" "$work/err" || fail "$name: the error does not name --frames: $(cat "$work/err")"
  grep -q "0:5" "$work/err" || fail "$name: the error does not name the range: $(cat "$work/err")"
}
for fidelity in timing analytic; do
  expect_refusal "replay --fidelity $fidelity" \
    "$bin/replay" run "$trace" --config "$cfg" --fidelity $fidelity --frames 0:5 --quiet
done
expect_refusal "tracegen export" "$bin/tracegen" export "$trace" --frames 0:5 --out "$work/x.din" --quiet
[ -e "$work/x.din" ] && fail "tracegen export left an output behind"

# the whole trace is still accepted
"$bin/replay" run "$trace" --config "$cfg" --fidelity analytic --frames 0:3 --quiet || fail "replay --frames 0:3"
"$bin/tracegen" export "$trace" --frames 2 --out "$work/last.din" --quiet || fail "export --frames 2"
echo "PASS"
