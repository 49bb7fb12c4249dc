#!/bin/sh
# Output paths through the tools (DESIGN §5, formats/output_file.h): replay --report and tracegen export
# --out into "-" (piped into a JSON parser), /dev/stdout, a FIFO with a reader, a symlink, a device node
# (a private null/full device, and /dev/null itself only under a private bind mount); a second writer of
# a file or a sweep directory refused (exit 4, naming the holder); the volume identity check.
# Usage: output_paths_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
skip() { echo "SKIP: $*"; }
cd "$work" || exit 1
cfg=$src/configs/memory/paper.pbtxt
json_ok() { /usr/bin/python3 -c 'import json,sys; r=json.load(open(sys.argv[1]) if len(sys.argv)>1 else sys.stdin); assert int(r["totals"]["samples"]) > 0' "$@"; }

"$bin/tracegen" record --volume shepp-logan:size=24 --path orbit:frames=2 --image 24x24 --out t.trace --quiet ||
  fail "record"

# "-": the report on stdout, parsed; the table on stderr
"$bin/replay" run t.trace --config "$cfg" --report - 2>table.txt | json_ok || fail "--report - is not a JSON report"
grep -q "cycles" table.txt || fail "the table did not go to stderr"
# /dev/stdout into a pipe and into a redirected file: written through the descriptor, the link stays
"$bin/replay" run t.trace --config "$cfg" --report /dev/stdout --quiet | json_ok || fail "--report /dev/stdout | parser"
"$bin/replay" run t.trace --config "$cfg" --report /dev/stdout --quiet >redirected.json || fail "--report /dev/stdout > file"
json_ok redirected.json || fail "redirected /dev/stdout report"
[ -L /dev/stdout ] || fail "/dev/stdout is no longer a symlink"

# FIFO with a reader: streamed, the FIFO stays
mkfifo report.fifo
cat report.fifo >from-fifo.json &
reader=$!
"$bin/replay" run t.trace --config "$cfg" --report report.fifo --quiet || fail "--report FIFO"
wait $reader
[ -p report.fifo ] || fail "the FIFO was replaced"
json_ok from-fifo.json || fail "the FIFO's reader got no report"
mkfifo export.fifo
wc -c <export.fifo >export-bytes &
reader=$!
"$bin/tracegen" export t.trace --format din --out export.fifo --quiet || fail "export --out FIFO"
wait $reader
[ "$(cat export-bytes)" -gt 1000 ] || fail "the export FIFO's reader got $(cat export-bytes) bytes"
[ -p export.fifo ] || fail "the export FIFO was replaced"
"$bin/tracegen" export t.trace --format csv --out - --quiet | head -1 | grep -q "," || fail "export --out - | head"

# symlink: the target is written, the link stays
echo old >target.json
ln -s target.json link.json
"$bin/replay" run t.trace --config "$cfg" --report link.json --quiet || fail "--report symlink"
[ -L link.json ] || fail "the symlink was replaced"
json_ok target.json || fail "the symlink's target does not hold the report"
ls | grep -q '\.tmp\|\.lock' && fail "temporary or lock files left: $(ls)"

# device nodes: a private null and full device (mknod: root)
if mknod null c 1 3 2>/dev/null && mknod full c 1 7 2>/dev/null; then
  "$bin/replay" run t.trace --config "$cfg" --report null --quiet || fail "--report (null device)"
  [ -c null ] || fail "the null device node was replaced"
  "$bin/tracegen" export t.trace --format din --out full --quiet 2>full.err; rc=$?
  [ $rc = 4 ] || fail "export into a full device exited $rc, want 4 (I/O failure)"
  grep -q "^error: full: write failed: No space left on device$" full.err || fail "full device message: $(cat full.err)"
  [ -c full ] || fail "the full device node was replaced"
  # /dev/null itself, under a private bind mount (never the system's node)
  if unshare -m sh -c "mount --make-rprivate / && mount --bind '$work/null' /dev/null" 2>/dev/null; then
    unshare -m sh -c "mount --make-rprivate / && mount --bind '$work/null' /dev/null &&
      '$bin/replay' run t.trace --config '$cfg' --report /dev/null --quiet && [ -c /dev/null ]" ||
      fail "--report /dev/null under a private bind mount"
  else
    skip "no private mount namespace here: /dev/null itself not tried (the private null device was)"
  fi
else
  skip "cannot create device nodes (mknod needs root): device outputs not tried"
fi
[ -d report.fifo ] && fail "unreachable"
mkdir adir
"$bin/replay" run t.trace --config "$cfg" --report adir --quiet 2>dir.err; rc=$?
[ $rc = 2 ] || fail "--report DIR exited $rc, want 2"
grep -q "^error: adir: is a directory, not a file$" dir.err || fail "directory message: $(cat dir.err)"

# a second writer: refused at once, exit 4 (I/O failure: README "Exit status"), naming the holder
flock -o r.json.lock sh -c 'touch held; sleep 30' >/dev/null 2>&1 &
holder=$!
while [ ! -e held ]; do sleep 0.1; done
"$bin/replay" run t.trace --config "$cfg" --report r.json --quiet 2>lock.err; rc=$?
[ $rc = 4 ] || fail "second writer of r.json exited $rc, want 4 (I/O: the output is busy)"
grep -q "^error: r.json: another process (pid [0-9]*, flock) is writing this file; nothing was written" lock.err ||
  fail "file lock message: $(cat lock.err)"
[ -e r.json ] && fail "the refused writer wrote r.json"
kill $holder
wait $holder 2>/dev/null
rm -f held
mkdir sweep
flock -o sweep sh -c 'touch held; sleep 30' >/dev/null 2>&1 &
holder=$!
while [ ! -e held ]; do sleep 0.1; done
"$bin/analysis" sweep --trace t.trace --config "$cfg" --vary cache.banks=2,3 --out sweep --quiet 2>sweep.err; rc=$?
[ $rc = 4 ] || fail "second sweep into the directory exited $rc, want 4 (I/O: the directory is busy)"
grep -q "^error: sweep: another process (pid [0-9]*, flock) is writing into this directory" sweep.err ||
  fail "directory lock message: $(cat sweep.err)"
kill $holder
wait $holder 2>/dev/null
"$bin/analysis" sweep --trace t.trace --config "$cfg" --vary cache.banks=2,3 --out sweep --quiet >/dev/null ||
  fail "the sweep after the lock was released"
# two sweeps at once into one directory: one of them is refused, the other completes
rm -rf sweep2
"$bin/analysis" sweep --trace t.trace --config "$cfg" --vary cache.banks=2,3,4 --out sweep2 --quiet >/dev/null 2>s1.err &
a=$!
"$bin/analysis" sweep --trace t.trace --config "$cfg" --vary cache.banks=2,3,4 --out sweep2 --quiet >/dev/null 2>s2.err &
b=$!
wait $a; ra=$?
wait $b; rb=$?
if [ $ra != 0 ] || [ $rb != 0 ]; then
  grep -q "is writing into this directory" s1.err s2.err || fail "concurrent sweeps: $ra/$rb, $(cat s1.err s2.err)"
fi
[ -s sweep2/summary.csv ] || fail "concurrent sweeps: no summary"

# volume identity: a raw file changed after recording is refused in data mode
/usr/bin/python3 -c 'import sys; sys.stdout.buffer.write(bytes((i * 7) % 251 for i in range(24*24*24)))' >vol.raw
spec="file:$work/vol.raw,dims=24x24x24,type=uint8"
"$bin/tracegen" record --volume "$spec" --path orbit:frames=1 --image 24x24 --out v.trace --quiet || fail "record raw"
"$bin/replay" run v.trace --config "$cfg" --fidelity data --report same.json --quiet || fail "data replay, same volume"
grep -q '"volume_identity": "checked: content hash' same.json || fail "identity not checked: $(grep volume_identity same.json)"
/usr/bin/python3 -c 'import sys; sys.stdout.buffer.write(bytes((i * 5) % 251 for i in range(24*24*24)))' >vol.raw
"$bin/replay" run v.trace --config "$cfg" --fidelity data --quiet 2>mismatch.err; rc=$?
[ $rc = 2 ] || fail "data replay of a changed volume exited $rc, want 2"
[ "$(wc -l <mismatch.err)" = 1 ] || fail "more than one error line: $(cat mismatch.err)"
grep -q "^error: v.trace: header volume: the volume file:.* is not the one recorded (content hash [0-9a-f]*, recorded [0-9a-f]*)" mismatch.err ||
  fail "mismatch message: $(cat mismatch.err)"
"$bin/replay" run v.trace --config "$cfg" --fidelity data --allow-volume-mismatch --report allowed.json --quiet ||
  fail "--allow-volume-mismatch"
grep -q '"volume_identity": "MISMATCH allowed by --allow-volume-mismatch' allowed.json || fail "override not reported"
"$bin/replay" run v.trace --config "$cfg" --report timing.json --quiet || fail "timing replay of a changed volume"
grep -q '"volume_identity": "not checked: fidelity timing does not read the volume"' timing.json || fail "timing identity"
# a trace recorded before volume hashing (content_hash 0): accepted, the report says it was not checked
"$bin/replay" run "$src/tests/data/ci/scene.trace" --config "$cfg" --fidelity data --frames 0 --report old.json --quiet ||
  fail "data replay of a trace without a content hash"
grep -q '"volume_identity": "not checked: the trace records no volume content hash' old.json || fail "old trace identity"
echo "ok: output paths (-, /dev/stdout, FIFO, symlink, devices, directory), locks, volume identity"
