#!/bin/sh
# The install tree works on its own: `cmake --install BUILD --prefix P` puts the tools in P/bin, the
# configs in P/share/volmem/configs and the Python reader in P/PYDIR; from a directory that is neither
# the source nor the build tree, the installed tools record a trace, replay it with a memory preset
# given by name and an overrides file, compare the report, and the installed package reads the trace.
# Usage: install_test.sh BUILD_DIR PYDIR (PYDIR relative to the prefix, VOLMEM_PYTHON_INSTALL_DIR)
set -u
build=$1
pydir=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >"$work/install.log" 2>&1 || { cat "$work/install.log"; fail "cmake --install"; }
for f in bin/tracegen bin/replay bin/analysis share/volmem/configs/memory/paper.pbtxt \
    share/volmem/configs/paths/orbit.pbtxt share/volmem/configs/transfer/ct-bone.pbtxt "$pydir/volmem_trace/__init__.py" \
    "$pydir/volmem_trace/_pb/trace_pb2.py"; do
  [ -e "$prefix/$f" ] || fail "the install tree lacks $f"
done
mkdir "$work/run"
cd "$work/run" || exit 1
# PATH holds only the install tree's bin (and the system's): nothing from the build tree is found
export PATH="$prefix/bin:/usr/bin:/bin"
tracegen record --volume spheres:size=16 --path orbit --image 32x32 --out t.trace --quiet || fail "installed tracegen record"
printf 'cache { banks: 4 }\n' >o.pbtxt
replay run t.trace --config paper --set-file o.pbtxt --json r.json >table.txt || fail "installed replay run --config paper"
grep -q 'stall.demand_miss' table.txt || fail "replay table: $(cat table.txt)"
grep -q '"banks": 4' r.json || fail "the overrides file did not apply: $(grep banks r.json)"
replay run t.trace --config "$prefix/share/volmem/configs/memory/hbm2.pbtxt" --json h.json --quiet ||
  fail "installed replay with an installed config file"
analysis compare r.json r.json >/dev/null || fail "installed analysis compare"
PYTHONPATH="$prefix/$pydir" /usr/bin/python3 -c '
import sys, volmem_trace
assert volmem_trace.__file__.startswith(sys.argv[1]), volmem_trace.__file__
with volmem_trace.TraceFile("t.trace") as t:
    assert t.frame_count >= 1 and t.subcube_edge == 4, (t.frame_count, t.subcube_edge)
' "$prefix" || fail "installed Python package"
echo "PASS"
