#!/bin/sh
# A trace's volume path from another directory (issue 18 item 3), through the real tools: tracegen
# record stores the spec as typed and the path resolved at record time (VolumeRef.resolved_spec), so a
# data-mode replay from another directory opens the right file; once the file has moved the error says
# the path came from the trace header and how to point at the new place (replay run --volume), and
# --volume is still held to the recorded content hash.
# Usage: volume_path_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
cfg=$src/configs/memory/paper.pbtxt

# A 16^3 uint8 ramp, recorded with a relative path from inside its directory.
mkdir -p "$work/rec" "$work/elsewhere"
python3 -c "import sys; sys.stdout.buffer.write(bytes((x * 16 + y + z) % 256 for z in range(16) for y in range(16) for x in range(16)))" \
  >"$work/rec/vol.raw" || fail "cannot write the test volume"
spec='file:vol.raw,dims=16x16x16,type=uint8'
(cd "$work/rec" && "$bin/tracegen" record --volume "$spec" --path orbit:frames=1 --image 16x16 --out t.trace --quiet) ||
  fail "record"

"$bin/tracegen" info "$work/rec/t.trace" >"$work/info" 2>&1 || fail "info: $(cat "$work/info")"
grep -q "^volume:     $spec " "$work/info" || fail "info does not show the spec as typed: $(cat "$work/info")"
grep -q "recorded at file:$work/rec/vol.raw,dims=16x16x16,type=uint8 (replay opens this one)" "$work/info" ||
  fail "info does not show the resolved spec: $(cat "$work/info")"

# From another directory: the resolved path is opened, and the content hash checks out.
(cd "$work/elsewhere" && "$bin/replay" run ../rec/t.trace --config "$cfg" --fidelity data --report r.json --quiet) \
  >"$work/err" 2>&1 || fail "replay from another directory: $(cat "$work/err")"
grep -q '"volume_identity": "checked: ' "$work/elsewhere/r.json" ||
  fail "the volume was not checked: $(grep -i identity "$work/elsewhere/r.json")"

# The trace and its volume moved together: the spec as typed, relative to the current directory.
mv "$work/rec" "$work/moved"
(cd "$work/moved" && "$bin/replay" run t.trace --config "$cfg" --fidelity data --quiet) >"$work/err" 2>&1 ||
  fail "replay of a moved trace beside its volume: $(cat "$work/err")"

# Found neither way: exit 2, and the error says where the path came from and what to do.
(cd "$work/elsewhere" && "$bin/replay" run ../moved/t.trace --config "$cfg" --fidelity data --quiet) >"$work/err" 2>&1
rc=$?
[ $rc = 2 ] || fail "missing volume: exit $rc, expected 2: $(cat "$work/err")"
want="error: ../moved/t.trace: header volume: volume $spec (resolved at record time to file:$work/rec/vol.raw,dims=16x16x16,type=uint8) from the trace header: $work/rec/vol.raw: cannot open: No such file or directory; pass --volume SPEC to point at a moved file"
[ "$(cat "$work/err")" = "$want" ] || fail "missing volume message:
got:  $(cat "$work/err")
want: $want"

# --volume points at the moved file (and is checked against the recorded hash).
(cd "$work/elsewhere" && "$bin/replay" run ../moved/t.trace --config "$cfg" --fidelity data \
  --volume "file:../moved/vol.raw,dims=16x16x16,type=uint8" --report r2.json --quiet) >"$work/err" 2>&1 ||
  fail "replay --volume: $(cat "$work/err")"
grep -q 'checked: ' "$work/elsewhere/r2.json" || fail "--volume was not checked against the content hash"

# A different file through --volume: refused, naming --volume as the origin.
python3 -c "import sys; sys.stdout.buffer.write(bytes((x + 3 * y + z) % 256 for z in range(16) for y in range(16) for x in range(16)))" \
  >"$work/other.raw"
"$bin/replay" run "$work/moved/t.trace" --config "$cfg" --fidelity data \
  --volume "file:$work/other.raw,dims=16x16x16,type=uint8" --quiet >"$work/err" 2>&1
rc=$?
[ $rc = 2 ] || fail "other volume: exit $rc, expected 2"
grep -q "header volume: the volume file:$work/other.raw,dims=16x16x16,type=uint8 (from --volume) is not the one recorded" "$work/err" ||
  fail "other volume message: $(cat "$work/err")"

# A --volume that cannot be opened names the flag; below data fidelity --volume is refused.
"$bin/replay" run "$work/moved/t.trace" --config "$cfg" --fidelity data --volume "file:$work/nope.raw,dims=16x16x16,type=uint8" \
  --quiet >"$work/err" 2>&1
[ $? = 2 ] || fail "unopenable --volume: not exit 2"
grep -q "^error: --volume file:$work/nope.raw,dims=16x16x16,type=uint8: $work/nope.raw: cannot open: No such file or directory$" "$work/err" ||
  fail "unopenable --volume message: $(cat "$work/err")"
"$bin/replay" run "$work/moved/t.trace" --config "$cfg" --volume "file:$work/moved/vol.raw,dims=16x16x16,type=uint8" \
  --quiet >"$work/err" 2>&1
[ $? = 2 ] || fail "--volume at timing fidelity: not refused"
grep -q "^error: --volume .*: only data fidelity reads the volume" "$work/err" || fail "--volume at timing: $(cat "$work/err")"

# A procedural volume and an absolute path store no resolved spec (nothing to resolve).
"$bin/tracegen" record --volume marschner-lobb:size=8 --path orbit:frames=1 --image 8x8 --out "$work/p.trace" --quiet || fail "record procedural"
"$bin/tracegen" info "$work/p.trace" | grep -q "recorded at" && fail "a procedural volume got a resolved spec"
echo "volume path cli: ok"
