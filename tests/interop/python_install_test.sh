#!/bin/sh
# `pip install ./python` gives an importable volmem_trace (no sys.path edits, no build tree: the
# protobuf modules ship inside the package), and the reader's tests pass against the installed copy.
# In a venv with the system's site packages (Debian's numpy, protobuf, zstandard), offline:
# --no-build-isolation --no-index --no-deps. Usage: python_install_test.sh SOURCE_DIR
# (the suite's VOLMEM_TRACEGEN, VOLMEM_REPLAY, ... come from the environment).
set -eu
src=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# pip builds in the source directory (build/, *.egg-info): install from a copy, keep the tree clean
cp -r "$src/python" "$work/pkg"
rm -rf "$work/pkg/tests"
/usr/bin/python3 -m venv --system-site-packages "$work/venv"
"$work/venv/bin/python" -m pip install --disable-pip-version-check --no-build-isolation --no-index --no-deps -q "$work/pkg"
rm -rf "$work/pkg"
cp -r "$src/python/tests" "$work/tests"
cd "$work"
unset PYTHONPATH VOLMEM_PB_DIR
"$work/venv/bin/python" -c '
import volmem_trace
assert "site-packages" in volmem_trace.__file__, volmem_trace.__file__
pb = volmem_trace.load_protobuf_modules()
assert pb.__name__ == "volmem_trace._pb.trace_pb2", pb.__name__
h = pb.TraceHeader(); h.volume.dim_x = 3; assert pb.TraceHeader.FromString(h.SerializeToString()).volume.dim_x == 3
print("installed:", volmem_trace.__file__)'
"$work/venv/bin/python" -m unittest discover -s "$work/tests" -t "$work"
