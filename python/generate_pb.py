#!/usr/bin/env python3
"""Generates volmem_trace/_pb/{trace,scene}_pb2.py from formats/trace.proto and formats/scene.proto.

The package ships these generated modules so that ``pip install ./python`` needs neither protoc nor a
build tree. protoc writes ``import scene_pb2`` (a top-level import); inside the package it must be
``from . import scene_pb2``, so that line is rewritten. ``--check`` regenerates into a temporary
directory and fails if the shipped copies differ (ctest interop_python_pb_fresh), so they cannot drift
from the .proto files: after changing a .proto, run ``python3 python/generate_pb.py``.

    python3 python/generate_pb.py [--protoc PROTOC] [--proto-dir formats] [--check]
"""
import argparse
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "volmem_trace", "_pb")
PROTOS = ("scene.proto", "trace.proto")


def generate(protoc, proto_dir, out_dir):
    subprocess.run([protoc, f"--python_out={out_dir}", "-I", proto_dir] +
                   [os.path.join(proto_dir, p) for p in PROTOS], check=True)
    for p in PROTOS:
        path = os.path.join(out_dir, p.replace(".proto", "_pb2.py"))
        with open(path) as f:
            text = f.read()
        text = text.replace("\nimport scene_pb2 as scene__pb2\n", "\nfrom . import scene_pb2 as scene__pb2\n")
        with open(path, "w") as f:
            f.write(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--protoc", default="protoc")
    ap.add_argument("--proto-dir", default=os.path.join(HERE, "..", "formats"))
    ap.add_argument("--check", action="store_true", help="compare with the shipped copies instead of writing")
    a = ap.parse_args()
    if not a.check:
        generate(a.protoc, a.proto_dir, OUT)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        generate(a.protoc, a.proto_dir, tmp)
        stale = []
        for p in PROTOS:
            name = p.replace(".proto", "_pb2.py")
            with open(os.path.join(tmp, name)) as f:
                fresh = f.read()
            try:
                with open(os.path.join(OUT, name)) as f:
                    shipped = f.read()
            except FileNotFoundError:
                shipped = None
            if fresh != shipped:
                stale.append(name)
        if stale:
            print(f"error: python/volmem_trace/_pb: {', '.join(stale)} differ from formats/*.proto: "
                  "run python3 python/generate_pb.py and commit the result", file=sys.stderr)
            return 1
    print("ok: python/volmem_trace/_pb matches formats/scene.proto and trace.proto")
    return 0


if __name__ == "__main__":
    sys.exit(main())
