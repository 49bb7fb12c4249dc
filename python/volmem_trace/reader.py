"""Reading volmem traces (formats/FORMAT.md) into numpy arrays.

The container is parsed byte for byte as FORMAT.md specifies: the 16-byte file header (magic,
major/minor version, flags), 48-byte chunk headers with their own XXH3-64 checksum, the XXH3-64
checksum of every stored (compressed) payload, zstd decompression to exactly the recorded size, and
the trailing index located by the 32-byte footer. A missing or damaged index is rebuilt by a forward
scan over the chunk headers (``TraceFile.index_recovered`` / ``recovery_note`` say so), as the C++
reader does. Every problem raises :class:`TraceError`, whose message reads
``<file>: chunk <k> (frame <f>): <problem>`` like the C++ tools.
"""
import importlib
import os
import struct
import sys
from dataclasses import dataclass
from typing import Dict, List, Optional

import numpy as np
import zstandard

from ._xxh3 import xxh3_64

FILE_MAGIC = b"\x89VMT\r\n\x1a\n"
CHUNK_MAGIC = b"VMCK"
FOOTER_MAGIC = b"\x89VMTEND\n"
FILE_HEADER_BYTES = 16
CHUNK_HEADER_BYTES = 48
FOOTER_BYTES = 32
FORMAT_MAJOR = 1
NO_FRAME = 0xFFFFFFFF
CODEC_ZSTD = 1
INCOMPATIBLE_FLAGS = 0xFFFF0000
MAX_RAW_BYTES = (1 << 31) - 1
FRAC_BITS = 16

KIND_HEADER, KIND_FRAME_INFO, KIND_SUBCUBE, KIND_VOXEL, KIND_IMAGE, KIND_INDEX = 1, 2, 3, 4, 5, 6
KIND_NAMES = {1: "header", 2: "frame_info", 3: "subcube", 4: "voxel", 5: "image", 6: "index"}


class TraceError(Exception):
    """A damaged, truncated or unsupported trace. ``file``, ``place`` and ``problem`` are kept apart."""

    def __init__(self, file: str, place: str, problem: str):
        self.file, self.place, self.problem = file, place, problem
        super().__init__(": ".join(p for p in (file, place, problem) if p))


def _place(ordinal, frame) -> str:
    o = "-" if ordinal is None else str(ordinal)
    f = "-" if frame is None or frame == NO_FRAME else str(frame)
    return f"chunk {o} (frame {f})"


def load_protobuf_modules(pb_dir: Optional[str] = None):
    """Imports trace_pb2 (and scene_pb2, which it imports).

    By default the copies shipped in the package (``volmem_trace._pb``, generated from formats/*.proto
    by python/generate_pb.py and checked against them by ctest), so an installed package
    (``pip install ./python``) needs no build tree. ``pb_dir`` or ``$VOLMEM_PB_DIR`` point at other
    generated modules instead (e.g. ``<build>/formats/python``); only one set can be loaded per process.
    """
    d = pb_dir or os.environ.get("VOLMEM_PB_DIR")
    if d:
        if not os.path.isfile(os.path.join(d, "trace_pb2.py")):
            raise ImportError(f"{d}: no trace_pb2.py here (pb_dir= / VOLMEM_PB_DIR names the directory the build "
                              "generates it into, <build>/formats/python); leave both unset to use the packaged copy")
        d = os.path.abspath(d)
        if d not in sys.path:
            sys.path.insert(0, d)  # that trace_pb2 does "import scene_pb2"
        return importlib.import_module("trace_pb2")
    return importlib.import_module("volmem_trace._pb.trace_pb2")


@dataclass(frozen=True)
class ChunkInfo:
    ordinal: int
    kind: int
    frame: int            # NO_FRAME for header and index
    offset: int           # of the chunk header
    stored_bytes: int
    raw_bytes: int

    @property
    def kind_name(self) -> str:
        return KIND_NAMES.get(self.kind, "unknown")


@dataclass
class SubcubeArrays:
    """The sub-cube stream of one frame. Row arrays have one entry per row (render order); touch
    arrays one per (row, sub-cube) first touch. ``touch_sample`` is the frame ordinal of the first
    touching sample (row's first sample + ordinal)."""
    frame: int
    subcube_edge: int
    row_slice: np.ndarray     # uint32
    row_v: np.ndarray         # uint32
    row_samples: np.ndarray   # uint32
    row_touches: np.ndarray   # uint32
    touch_row: np.ndarray     # int64, row index of each touch
    touch_id: np.ndarray      # uint64
    touch_ordinal: np.ndarray  # uint32
    touch_sample: np.ndarray  # int64


@dataclass
class VoxelArrays:
    """The voxel stream of one frame: the predictive rows and every sample expanded.

    Per row: ``row_slice``, ``row_v``, ``p0`` and ``step`` (int64, shape (rows, 3), fixed point with
    16 fraction bits), ``row_runs``. Per run: ``run_begin``, ``run_length``. Per sample (render order):
    ``slice``, ``v``, ``column``, ``row`` (row index) and the fixed-point position ``x``, ``y``, ``z``
    (int64). ``base()`` gives floor(p), the 2x2x2 neighbourhood's lowest corner."""
    frame: int
    row_slice: np.ndarray
    row_v: np.ndarray
    p0: np.ndarray
    step: np.ndarray
    row_runs: np.ndarray
    run_begin: np.ndarray
    run_length: np.ndarray
    slice: np.ndarray
    v: np.ndarray
    column: np.ndarray
    row: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray

    def base(self) -> np.ndarray:
        """floor(p) per sample, shape (samples, 3), int64."""
        return np.stack([self.x, self.y, self.z], axis=1) >> FRAC_BITS


def _segment_starts(counts: np.ndarray) -> np.ndarray:
    """Index of the first element of each segment, for segments of the given lengths."""
    return np.concatenate(([0], np.cumsum(counts, dtype=np.int64)[:-1])).astype(np.int64)


def _segmented_cumsum(x: np.ndarray, seg_start_of_elem: np.ndarray) -> np.ndarray:
    """Running sum of x restarting at each segment (seg_start_of_elem[i] = first index of i's segment)."""
    with np.errstate(over="ignore"):
        cs = np.cumsum(x, dtype=x.dtype)
        return cs - cs[seg_start_of_elem] + x[seg_start_of_elem]


def _decode_row_order(slice_col, v_col):
    """Row slice/v columns (FORMAT.md): slice deltas, zigzag v deltas restarting at a new slice."""
    d_slice = np.asarray(slice_col, dtype=np.uint64)
    zz = np.asarray(v_col, dtype=np.int64)
    dv = (zz >> 1) ^ -(zz & 1)
    n = len(d_slice)
    slc = np.cumsum(d_slice, dtype=np.uint64)
    if n == 0:
        return slc.astype(np.uint32), np.zeros(0, dtype=np.uint32)
    new_slice = np.ones(n, dtype=bool)
    new_slice[1:] = slc[1:] != slc[:-1]
    start = np.maximum.accumulate(np.where(new_slice, np.arange(n), 0))
    v = _segmented_cumsum(dv, start)
    return slc, v


class TraceFile:
    """An open trace. ``header`` (TraceHeader), ``frame_count``, ``chunks`` (list of ChunkInfo),
    ``streams(k)``, ``frame_info(k)``, ``subcube_stream(k)``, ``voxel_stream(k)``, ``image(k)``."""

    def __init__(self, path: str, pb_dir: Optional[str] = None):
        self.path = path
        self._pb = load_protobuf_modules(pb_dir)
        self._dctx = zstandard.ZstdDecompressor()
        self.index_recovered = False
        self.recovery_note = ""
        try:
            self._f = open(path, "rb")
        except OSError as e:
            raise TraceError(path, "", f"cannot open: {e.strerror}") from None
        try:
            self._size = os.fstat(self._f.fileno()).st_size
            self._read_file_header()
            self.header = self._read_header_chunk()
            why = self._load_index()
            if why is not None:
                self._recover(why)
        except BaseException:
            self._f.close()
            raise

    # -- context manager -------------------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._f.close()

    # -- low level ---------------------------------------------------------------------------------
    def _fail(self, ordinal, frame, problem):
        raise TraceError(self.path, _place(ordinal, frame), problem)

    def _read_at(self, offset: int, n: int) -> bytes:
        self._f.seek(offset)
        return self._f.read(n)

    def _read_file_header(self):
        fh = self._read_at(0, FILE_HEADER_BYTES)
        if not fh:
            self._fail(0, None, "empty file, not a volmem trace")
        if fh[:8] != FILE_MAGIC[:len(fh[:8])]:
            self._fail(0, None, "not a volmem trace (bad magic)")
        if len(fh) < FILE_HEADER_BYTES:
            self._fail(0, None, "truncated: file header cut off")
        major, minor, flags = struct.unpack_from("<HHI", fh, 8)
        if major != FORMAT_MAJOR:
            self._fail(0, None, f"unsupported format major version {major} (this reader reads {FORMAT_MAJOR}.x)")
        if flags & INCOMPATIBLE_FLAGS:
            self._fail(0, None, f"unsupported format flags 0x{flags:016x}")
        self.format_major, self.format_minor = major, minor

    def _chunk_at(self, offset: int):
        """(header tuple, stored payload) or (None, reason)."""
        if offset + CHUNK_HEADER_BYTES > self._size:
            return None, "truncated: chunk header cut off"
        head = self._read_at(offset, CHUNK_HEADER_BYTES)
        if len(head) < CHUNK_HEADER_BYTES:
            return None, "truncated: chunk header cut off"
        if head[:4] != CHUNK_MAGIC:
            return None, "no chunk magic (not at a chunk boundary)"
        kind, codec, _reserved, ordinal, frame, stored, raw, payload_hash, head_hash = \
            struct.unpack_from("<BBHIIQQQQ", head, 4)
        if head_hash != xxh3_64(head[:40]):
            return None, "chunk header checksum mismatch"
        if kind < KIND_HEADER or kind > KIND_INDEX:
            return None, "unknown chunk kind"
        if codec != CODEC_ZSTD:
            return None, "unknown compression codec"
        if raw > MAX_RAW_BYTES:
            return None, "chunk raw length too large"
        if stored > self._size - offset - CHUNK_HEADER_BYTES:
            return None, "truncated: chunk payload runs past the end of the file"
        payload = self._read_at(offset + CHUNK_HEADER_BYTES, stored)
        if len(payload) != stored:
            return None, "truncated: chunk payload runs past the end of the file"
        if xxh3_64(payload) != payload_hash:
            return None, "payload checksum mismatch"
        return ChunkInfo(ordinal, kind, frame, offset, stored, raw), payload

    def _decompress(self, c: ChunkInfo, stored: bytes) -> bytes:
        try:
            # One zstd frame is the payload; a SUBCUBE payload may be followed by the Need lists'
            # skippable frame (format 1.2, FORMAT.md §5), which this reader does not read: the extra
            # data is allowed explicitly, since python-zstandard plans to change that default.
            raw = self._dctx.decompress(stored, max_output_size=c.raw_bytes, read_across_frames=False,
                                        allow_extra_data=True)
        except zstandard.ZstdError as e:
            self._fail(c.ordinal, c.frame, f"zstd: {e}")
        if len(raw) != c.raw_bytes:
            self._fail(c.ordinal, c.frame, "decompressed size differs from the chunk header")
        return raw

    def _parse(self, c: ChunkInfo, raw: bytes, message):
        try:
            message.ParseFromString(raw)
        except Exception:  # google.protobuf.message.DecodeError and friends
            self._fail(c.ordinal, c.frame, f"payload is not a valid {c.kind_name} message")
        return message

    def _read_header_chunk(self):
        c, payload = self._chunk_at(FILE_HEADER_BYTES)
        if c is None:
            self._fail(0, None, payload)
        if c.kind != KIND_HEADER or c.ordinal != 0 or c.frame != NO_FRAME:
            self._fail(0, None, "first chunk is not the header chunk")
        header = self._parse(c, self._decompress(c, payload), self._pb.TraceHeader())
        if header.HasField("format_major") and header.format_major != FORMAT_MAJOR:
            self._fail(0, None, f"header chunk says format major {header.format_major}, "
                                f"file header says {FORMAT_MAJOR}")
        self.chunks: List[ChunkInfo] = [c]
        return header

    def _load_index(self) -> Optional[str]:
        """Reads the footer and the index; returns why it is unusable (then a forward scan runs)."""
        h0 = self.chunks[0]
        after_header = h0.offset + CHUNK_HEADER_BYTES + h0.stored_bytes
        if self._size < after_header + CHUNK_HEADER_BYTES + FOOTER_BYTES:
            return "file too short for index and footer"
        footer = self._read_at(self._size - FOOTER_BYTES, FOOTER_BYTES)
        if footer[24:32] != FOOTER_MAGIC:
            return "no footer magic at the end of the file"
        index_offset, index_length, footer_hash = struct.unpack_from("<QQQ", footer, 0)
        if footer_hash != xxh3_64(footer[:16]):
            return "footer checksum mismatch"
        if (index_offset < after_header or index_length < CHUNK_HEADER_BYTES
                or index_offset > self._size - FOOTER_BYTES
                or index_length != self._size - FOOTER_BYTES - index_offset):
            return "footer points outside the file"
        c, payload = self._chunk_at(index_offset)
        if c is None:
            return "index chunk: " + payload
        if c.kind != KIND_INDEX or c.frame != NO_FRAME or CHUNK_HEADER_BYTES + c.stored_bytes != index_length:
            return "footer does not point at an index chunk"
        index = self._parse(c, self._decompress(c, payload), self._pb.TraceIndex())
        # The index passed its checksum: inconsistencies in it are a writer bug, reported, not guessed.
        if len(index.chunks) != c.ordinal:
            self._fail(c.ordinal, None, f"index lists {len(index.chunks)} chunks but is chunk {c.ordinal}")
        expect = FILE_HEADER_BYTES
        for i, e in enumerate(index.chunks):
            entry = f"index entry {i}: "
            if e.kind < KIND_HEADER or e.kind >= KIND_INDEX:
                self._fail(c.ordinal, None, entry + "bad chunk kind")
            if e.offset != expect:
                self._fail(c.ordinal, None, entry + "chunks are not contiguous")
            if (e.offset + CHUNK_HEADER_BYTES > index_offset
                    or e.stored_bytes > index_offset - e.offset - CHUNK_HEADER_BYTES or e.raw_bytes > MAX_RAW_BYTES):
                self._fail(c.ordinal, None, entry + "chunk length out of range")
            if i == 0:
                if e.kind != KIND_HEADER or e.stored_bytes != h0.stored_bytes or e.raw_bytes != h0.raw_bytes:
                    self._fail(c.ordinal, None, entry + "does not describe the header chunk")
            else:
                self.chunks.append(ChunkInfo(i, e.kind, e.frame, e.offset, e.stored_bytes, e.raw_bytes))
            expect = e.offset + CHUNK_HEADER_BYTES + e.stored_bytes
        if expect != index_offset:
            self._fail(c.ordinal, None, "index does not reach the index chunk")
        self._group_frames(strict=True, index_ordinal=c.ordinal)
        if index.frame_count != len(self._frames):
            self._fail(c.ordinal, None, f"frame count mismatch: index says {index.frame_count}, "
                                        f"lists {len(self._frames)}")
        if self.header.HasField("frame_count") and self.header.frame_count != len(self._frames):
            self._fail(c.ordinal, None, f"frame count mismatch: header announces {self.header.frame_count} "
                                        f"frames, index lists {len(self._frames)}")
        return None

    def _group_frames(self, strict: bool, index_ordinal=None):
        """Groups chunks[1:] into frames: FRAME_INFO first, then at most one chunk per stream kind."""
        self._frames: List[Dict[int, ChunkInfo]] = []
        for c in self.chunks[1:]:
            if c.kind == KIND_HEADER:
                self._fail(c.ordinal, c.frame, "second header chunk")
            if c.kind == KIND_FRAME_INFO:
                if c.frame != len(self._frames):
                    self._fail(c.ordinal, c.frame, f"frame info out of order (expected frame {len(self._frames)})")
                self._frames.append({KIND_FRAME_INFO: c})
                continue
            if not self._frames or c.frame != len(self._frames) - 1:
                self._fail(c.ordinal, c.frame, "stream chunk outside its frame")
            if c.kind in self._frames[-1]:
                self._fail(c.ordinal, c.frame, f"second {c.kind_name} chunk in the frame")
            self._frames[-1][c.kind] = c
        if strict:
            levels = set(self.header.levels)
            for fr in self._frames:
                info = fr[KIND_FRAME_INFO]
                if "subcube" in levels and KIND_SUBCUBE not in fr:
                    self._fail(info.ordinal, info.frame, "frame lacks the sub-cube stream the header lists")
                if "voxel" in levels and KIND_VOXEL not in fr:
                    self._fail(info.ordinal, info.frame, "frame lacks the voxel stream the header lists")

    def _recover(self, why: str):
        """Forward scan (FORMAT.md §Recovery): keeps the longest prefix of complete frames."""
        h0 = self.chunks[0]
        pos = h0.offset + CHUNK_HEADER_BYTES + h0.stored_bytes
        expect = 1
        found, damage, clean = [], None, False
        while True:
            if pos == self._size:
                clean = True
                break
            c, payload = self._chunk_at(pos)
            if c is not None and c.ordinal != expect:
                c, payload = None, "chunk missing (ordinal gap)"
            if c is None:
                damage = f"damage at byte {pos} ({payload})"
                break
            if c.kind == KIND_INDEX:
                clean = True
                break
            found.append(c)
            pos += CHUNK_HEADER_BYTES + c.stored_bytes
            expect += 1
        levels = set(self.header.levels)
        keep, frame, i = 0, 0, 0
        while i < len(found):
            if found[i].kind != KIND_FRAME_INFO or found[i].frame != frame:
                break
            j, kinds, ok = i + 1, set(), True
            while j < len(found) and found[j].kind != KIND_FRAME_INFO:
                if found[j].frame != frame or found[j].kind in kinds:
                    ok = False
                kinds.add(found[j].kind)
                j += 1
            # complete: the next frame begins after it, the scan ended cleanly, or it holds its IMAGE
            # chunk, which the writer always writes last in a frame
            ended = j < len(found) or clean or KIND_IMAGE in kinds
            if (not ok or not ended or ("subcube" in levels and KIND_SUBCUBE not in kinds)
                    or ("voxel" in levels and KIND_VOXEL not in kinds)):
                break
            keep, frame, i = j, frame + 1, j
        if frame == 0:
            self._fail(expect, None, f"index missing/damaged ({why}) and no complete frame found by forward scan"
                       + (f" ({damage})" if damage else ""))
        self.chunks += found[:keep]
        self._group_frames(strict=False)
        self.index_recovered = True
        self.recovery_note = (f"index missing/damaged ({why}): recovered {frame} frames by forward scan"
                              + (f"; {damage}" if damage else ""))

    def _load(self, c: ChunkInfo, message):
        got, payload = self._chunk_at(c.offset)
        if got is None:
            self._fail(c.ordinal, c.frame, payload)
        if (got.kind, got.ordinal, got.frame, got.stored_bytes, got.raw_bytes) != \
                (c.kind, c.ordinal, c.frame, c.stored_bytes, c.raw_bytes):
            self._fail(c.ordinal, c.frame, "chunk header disagrees with the index")
        return self._parse(c, self._decompress(c, payload), message)

    def _frame_chunk(self, frame: int, kind: int) -> ChunkInfo:
        if not 0 <= frame < len(self._frames):
            self._fail(None, frame, f"no such frame (trace has {len(self._frames)})")
        c = self._frames[frame].get(kind)
        if c is None:
            self._fail(None, frame, f"frame has no {KIND_NAMES[kind]} chunk")
        return c

    # -- public API -------------------------------------------------------------------------------
    @property
    def frame_count(self) -> int:
        return len(self._frames)

    @property
    def dims(self):
        v = self.header.volume
        return (v.dim_x, v.dim_y, v.dim_z)

    @property
    def subcube_edge(self) -> int:
        return self.header.renderer.subcube_edge

    def streams(self, frame: int) -> List[str]:
        """Names of the chunks frame k carries besides its frame info: 'subcube', 'voxel', 'image'."""
        self._frame_chunk(frame, KIND_FRAME_INFO)
        return [KIND_NAMES[k] for k in (KIND_SUBCUBE, KIND_VOXEL, KIND_IMAGE) if k in self._frames[frame]]

    def frame_info(self, frame: int):
        c = self._frame_chunk(frame, KIND_FRAME_INFO)
        info = self._load(c, self._pb.FrameInfo())
        if info.frame != frame:
            self._fail(c.ordinal, c.frame, f"frame info names frame {info.frame}")
        return info

    def subcube_stream(self, frame: int, verify_hash: bool = True) -> SubcubeArrays:
        """The sub-cube stream as arrays; checks it against the frame info and, by default, its hash."""
        c = self._frame_chunk(frame, KIND_SUBCUBE)
        s = self._load(c, self._pb.SubcubeStream())
        if s.frame != frame:
            self._fail(c.ordinal, c.frame, f"stream names frame {s.frame}")
        rows = len(s.row_slice)
        if not (len(s.row_v) == len(s.row_samples) == len(s.row_touches) == rows):
            self._fail(c.ordinal, c.frame, "row columns have different lengths")
        if len(s.touch_id) != len(s.touch_ordinal):
            self._fail(c.ordinal, c.frame, "touch columns have different lengths")
        row_touches = np.asarray(s.row_touches, dtype=np.int64)
        if int(row_touches.sum()) != len(s.touch_id):
            self._fail(c.ordinal, c.frame, f"row touch counts sum to {int(row_touches.sum())} but "
                                           f"{len(s.touch_id)} touches are stored")
        row_slice, row_v = _decode_row_order(s.row_slice, s.row_v)
        row_samples = np.asarray(s.row_samples, dtype=np.uint32)
        touch_row = np.repeat(np.arange(rows, dtype=np.int64), row_touches)
        with np.errstate(over="ignore"):
            touch_id = np.cumsum(np.asarray(s.touch_id, dtype=np.int64).view(np.uint64), dtype=np.uint64)
        first_touch = _segment_starts(row_touches)
        ordinal = _segmented_cumsum(np.asarray(s.touch_ordinal, dtype=np.int64), first_touch[touch_row]) \
            if len(touch_row) else np.zeros(0, dtype=np.int64)
        row_first_sample = _segment_starts(row_samples.astype(np.int64))
        out = SubcubeArrays(frame, s.subcube_edge, row_slice.astype(np.uint32), row_v.astype(np.uint32),
                            row_samples, row_touches.astype(np.uint32), touch_row, touch_id,
                            ordinal.astype(np.uint32), row_first_sample[touch_row] + ordinal)
        info = self.frame_info(frame)
        self._check_subcubes(c, out, info)
        if verify_hash and info.HasField("subcube_hash"):
            h = subcube_stream_hash(out)
            if h != info.subcube_hash:
                self._fail(c.ordinal, c.frame, f"sub-cube stream hash mismatch (recorded 0x{info.subcube_hash:016x}, "
                                               f"decoded 0x{h:016x})")
        return out

    def voxel_stream(self, frame: int, verify_hash: bool = True) -> VoxelArrays:
        """The voxel stream with every sample expanded (vectorised); checks positions lie inside the
        volume, counts agree with the frame info and, by default, the stream hash."""
        c = self._frame_chunk(frame, KIND_VOXEL)
        s = self._load(c, self._pb.VoxelStream())
        if s.frame != frame:
            self._fail(c.ordinal, c.frame, f"stream names frame {s.frame}")
        if s.frac_bits != FRAC_BITS:
            self._fail(c.ordinal, c.frame, f"unsupported fixed-point fraction bits {s.frac_bits} "
                                           f"(reader supports {FRAC_BITS})")
        rows = len(s.row_runs)
        cols = [s.p0_x, s.p0_y, s.p0_z, s.step_x, s.step_y, s.step_z, s.row_slice, s.row_v]
        if any(len(col) != rows for col in cols):
            self._fail(c.ordinal, c.frame, "row columns have different lengths")
        if len(s.run_skip) != len(s.run_length):
            self._fail(c.ordinal, c.frame, "run columns have different lengths")
        row_runs = np.asarray(s.row_runs, dtype=np.int64)
        if int(row_runs.sum()) != len(s.run_skip):
            self._fail(c.ordinal, c.frame, f"row run counts sum to {int(row_runs.sum())} but "
                                           f"{len(s.run_skip)} runs are stored")
        row_slice, row_v = _decode_row_order(s.row_slice, s.row_v)
        p0 = np.zeros((rows, 3), dtype=np.int64)
        step = np.zeros((rows, 3), dtype=np.int64)
        if rows:
            idx = np.arange(rows)
            new_slice = np.ones(rows, dtype=bool)
            new_slice[1:] = row_slice[1:] != row_slice[:-1]
            start = np.maximum.accumulate(np.where(new_slice, idx, 0))
            k_in_slice = idx - start
            with np.errstate(over="ignore"):
                for a, (res_p, res_s) in enumerate(((s.p0_x, s.step_x), (s.p0_y, s.step_y), (s.p0_z, s.step_z))):
                    r = np.asarray(res_p, dtype=np.int64)
                    # p[i] = r[i] + 2p[i-1] - p[i-2] inside a slice (second differences), r[i] + p[i-1] for
                    # the slice's second row, r[i] + (last row of the previous slice, or 0) at a new slice
                    d = _segmented_cumsum(np.where(k_in_slice >= 1, r, 0), start)   # p[i] - p[i-1] in slice
                    e = _segmented_cumsum(d, start)                                 # p[i] - p[slice start]
                    starts = np.flatnonzero(new_slice)
                    # slice j starts from the previous slice's last row: p_start[j-1] + e[starts[j] - 1]
                    carry = np.concatenate(([0], e[starts[1:] - 1])).astype(np.int64)
                    p_start = np.cumsum(r[starts] + carry, dtype=np.int64)
                    slice_no = np.cumsum(new_slice) - 1
                    p0[:, a] = p_start[slice_no] + e
                    step[:, a] = np.cumsum(np.asarray(res_s, dtype=np.int64), dtype=np.int64)
        run_length = np.asarray(s.run_length, dtype=np.int64)
        run_skip = np.asarray(s.run_skip, dtype=np.int64)
        if np.any(run_length == 0):
            self._fail(c.ordinal, c.frame, "empty run")
        run_row = np.repeat(np.arange(rows, dtype=np.int64), row_runs)
        first_run = _segment_starts(row_runs)
        run_end = _segmented_cumsum(run_skip + run_length, first_run[run_row]) if len(run_row) else run_skip
        run_begin = run_end - run_length
        total = int(run_length.sum())
        sample_run = np.repeat(np.arange(len(run_length), dtype=np.int64), run_length)
        run_first_sample = _segment_starts(run_length)
        column = run_begin[sample_run] + (np.arange(total, dtype=np.int64) - run_first_sample[sample_run])
        sample_row = run_row[sample_run]
        with np.errstate(over="ignore"):
            pos = [p0[sample_row, a] + column * step[sample_row, a] for a in range(3)]
        out = VoxelArrays(frame, row_slice.astype(np.uint32), row_v.astype(np.uint32), p0, step,
                          row_runs.astype(np.uint32), run_begin.astype(np.uint32), run_length.astype(np.uint32),
                          row_slice[sample_row].astype(np.uint32), row_v[sample_row].astype(np.uint32),
                          column, sample_row, pos[0], pos[1], pos[2])
        info = self.frame_info(frame)
        if total != info.sample_count:
            self._fail(c.ordinal, c.frame, f"runs hold {total} samples, frame info says {info.sample_count}")
        if info.HasField("row_count") and rows != info.row_count:
            self._fail(c.ordinal, c.frame, f"{rows} rows, frame info says {info.row_count}")
        for a, name in enumerate("xyz"):
            limit = (self.dims[a] - 1) << FRAC_BITS
            if total and (pos[a].min() < 0 or pos[a].max() >= limit):
                bad = int(np.flatnonzero((pos[a] < 0) | (pos[a] >= limit))[0])
                self._fail(c.ordinal, c.frame, f"row {int(sample_row[bad])}: sample outside the volume (axis {name})")
        if verify_hash and info.HasField("voxel_hash"):
            h = voxel_stream_hash(out)
            if h != info.voxel_hash:
                self._fail(c.ordinal, c.frame, f"voxel stream hash mismatch (recorded 0x{info.voxel_hash:016x}, "
                                               f"decoded 0x{h:016x})")
        return out

    def _check_subcubes(self, c: ChunkInfo, s: SubcubeArrays, info):
        n = s.subcube_edge
        if n < 2 or n % 2:
            self._fail(c.ordinal, c.frame, f"sub-cube edge {n} is not even and >= 2")
        grid = 1
        for d in self.dims:
            grid *= (d + n - 1) // n
        if len(s.touch_id) and int(s.touch_id.max()) >= grid:
            bad = int(np.flatnonzero(s.touch_id >= grid)[0])
            self._fail(c.ordinal, c.frame, f"row {int(s.touch_row[bad])}: sub-cube id {int(s.touch_id[bad])} out of "
                                           f"range (grid has {grid})")
        if len(s.touch_id) and np.any(s.touch_ordinal >= s.row_samples[s.touch_row]):
            bad = int(np.flatnonzero(s.touch_ordinal >= s.row_samples[s.touch_row])[0])
            self._fail(c.ordinal, c.frame, f"row {int(s.touch_row[bad])}: touch ordinal beyond the row's samples")
        samples = int(s.row_samples.astype(np.int64).sum())
        if samples != info.sample_count:
            self._fail(c.ordinal, c.frame, f"rows hold {samples} samples, frame info says {info.sample_count}")
        if info.HasField("subcube_touch_count") and info.subcube_touch_count != len(s.touch_id):
            self._fail(c.ordinal, c.frame, f"{len(s.touch_id)} touches, frame info says {info.subcube_touch_count}")

    def image(self, frame: int) -> np.ndarray:
        """The reference image, float32 array (height, width, 4), top row first."""
        c = self._frame_chunk(frame, KIND_IMAGE)
        img = self._load(c, self._pb.ImageData())
        if img.channels != 4:
            self._fail(c.ordinal, c.frame, f"image has {img.channels} channels, expected 4")
        if len(img.rgba_f32) != img.width * img.height * 16:
            self._fail(c.ordinal, c.frame, "image byte count does not match its size")
        return np.frombuffer(img.rgba_f32, dtype="<f4").reshape(img.height, img.width, 4)


def _pack_records(row_bytes: np.ndarray, item_bytes: np.ndarray, items_per_row: np.ndarray) -> np.ndarray:
    """The byte string: u64 row count, then per row its fixed record followed by its items' records."""
    rows, rlen = row_bytes.shape
    ilen = item_bytes.shape[1] if item_bytes.ndim == 2 else 0
    items_before = _segment_starts(items_per_row.astype(np.int64))
    row_off = 8 + np.arange(rows, dtype=np.int64) * rlen + items_before * ilen
    total = 8 + rows * rlen + int(items_per_row.astype(np.int64).sum()) * ilen
    buf = np.zeros(total, dtype=np.uint8)
    buf[:8] = np.frombuffer(struct.pack("<Q", rows), dtype=np.uint8)
    if rows:
        buf[row_off[:, None] + np.arange(rlen)] = row_bytes
    if len(item_bytes):
        item_row = np.repeat(np.arange(rows, dtype=np.int64), items_per_row.astype(np.int64))
        k = np.arange(len(item_row), dtype=np.int64) - items_before[item_row]
        off = row_off[item_row] + rlen + k * ilen
        buf[off[:, None] + np.arange(ilen)] = item_bytes
    return buf


def subcube_stream_hash(s: SubcubeArrays) -> int:
    """hash_subcube_stream of FORMAT.md §Stream hashes, recomputed from the arrays."""
    rows = np.stack([s.row_slice, s.row_v, s.row_samples, s.row_touches], axis=1).astype("<u4")
    rb = rows.view(np.uint8).reshape(len(rows), 16)
    items = np.zeros(len(s.touch_id), dtype=[("id", "<u8"), ("ordinal", "<u4")])
    items["id"], items["ordinal"] = s.touch_id, s.touch_ordinal
    ib = items.view(np.uint8).reshape(len(items), 12)
    return xxh3_64(_pack_records(rb, ib, s.row_touches))


def voxel_stream_hash(v: VoxelArrays) -> int:
    """hash_voxel_stream of FORMAT.md §Stream hashes, recomputed from the arrays."""
    n = len(v.row_runs)
    rec = np.zeros(n, dtype=[("p0", "<i8", 3), ("step", "<i8", 3), ("slice", "<u4"), ("v", "<u4"), ("runs", "<u4")])
    rec["p0"], rec["step"], rec["slice"], rec["v"], rec["runs"] = v.p0, v.step, v.row_slice, v.row_v, v.row_runs
    rb = rec.view(np.uint8).reshape(n, 60)
    items = np.zeros(len(v.run_begin), dtype=[("begin", "<u4"), ("length", "<u4")])
    items["begin"], items["length"] = v.run_begin, v.run_length
    ib = items.view(np.uint8).reshape(len(items), 8)
    return xxh3_64(_pack_records(rb, ib, v.row_runs))
