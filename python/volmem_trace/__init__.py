"""volmem_trace: read volmem trace files (formats/FORMAT.md) into numpy arrays.

    from volmem_trace import TraceFile
    with TraceFile("scene.trace") as t:
        print(t.frame_count, t.dims, t.subcube_edge, t.streams(0))
        vox = t.voxel_stream(0)        # per-sample fixed-point x, y, z (int64), slice, v, column
        sub = t.subcube_stream(0)      # per-touch sub-cube id, ordinal, row
        base = vox.base()              # floor(p): the 2x2x2 neighbourhood's lowest corner

Install with ``pip install --no-build-isolation ./python`` (or put python/ on sys.path). The protobuf
modules trace_pb2/scene_pb2 ship inside the package (volmem_trace._pb, generated from formats/*.proto;
pb_dir= or VOLMEM_PB_DIR may name other generated ones). Needs Debian's python3-protobuf,
python3-zstandard and python3-numpy (run with /usr/bin/python3) and libxxhash0 for XXH3.
Bad files raise TraceError("<file>: chunk <k> (frame <f>): <problem>").
"""
from .reader import (ChunkInfo, SubcubeArrays, TraceError, TraceFile, VoxelArrays, load_protobuf_modules,
                     subcube_stream_hash, voxel_stream_hash)

__all__ = ["TraceFile", "TraceError", "ChunkInfo", "SubcubeArrays", "VoxelArrays", "load_protobuf_modules",
           "subcube_stream_hash", "voxel_stream_hash"]
