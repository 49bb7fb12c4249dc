"""Tests of the Python reader against the C++ tools, and the interop round trips.

Run by ctest (tests/interop/CMakeLists.txt) with Debian's /usr/bin/python3 and the environment:
VOLMEM_PB_DIR (generated trace_pb2.py), VOLMEM_TRACEGEN, VOLMEM_REPLAY, VOLMEM_WRITE_TRACE (binaries
of the build under test), VOLMEM_SOURCE_DIR (for configs/). Each class records its own small trace.
"""
import io
import json
import os
import shutil
import struct
import subprocess
import tempfile
import unittest

import numpy as np

from volmem_trace import TraceError, TraceFile, subcube_stream_hash, voxel_stream_hash
from volmem_trace.reader import (CHUNK_HEADER_BYTES, FOOTER_BYTES, KIND_IMAGE, KIND_SUBCUBE, KIND_VOXEL)

TRACEGEN = os.environ.get("VOLMEM_TRACEGEN", "tracegen")
REPLAY = os.environ.get("VOLMEM_REPLAY", "replay")
WRITE_TRACE = os.environ.get("VOLMEM_WRITE_TRACE", "write_trace")
SOURCE_DIR = os.environ.get("VOLMEM_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


def run(*args, check=True, **kw):
    p = subprocess.run([str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)
    if check and p.returncode != 0:
        raise AssertionError(f"{args[0]} failed ({p.returncode}): {p.stderr.decode(errors='replace')}")
    return p


def record(path, volume="marschner-lobb:size=32", camera="orbit:frames=2", image="40x40", extra=()):
    run(TRACEGEN, "record", "--volume", volume, "--path", camera, "--image", image, "--out", path, "--quiet", *extra)


def load_csv(text: bytes):
    """A CSV export as {column name: int64 array} (numpy's C parser: exports have ~10^5 lines)."""
    header, _, body = text.partition(b"\n")
    names = header.decode().split(",")
    data = np.loadtxt(io.BytesIO(body), delimiter=",", dtype=np.int64, ndmin=2).reshape(-1, len(names))
    return {name: data[:, i] for i, name in enumerate(names)}


class ReaderAgainstTools(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="volmem-py-")
        cls.trace = os.path.join(cls.tmp, "ml32.trace")
        record(cls.trace, extra=("--early-termination",))
        cls.info = json.loads(run(TRACEGEN, "info", cls.trace, "--json").stdout)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def test_frames_streams_and_counts_agree_with_tracegen_info(self):
        with TraceFile(self.trace) as t:
            self.assertEqual(t.frame_count, self.info["frame_count"])
            self.assertFalse(t.index_recovered)
            self.assertEqual(t.streams(0), ["subcube", "voxel", "image"])
            samples = sum(t.frame_info(f).sample_count for f in range(t.frame_count))
            touches = sum(len(t.subcube_stream(f).touch_id) for f in range(t.frame_count))
            rows = sum(len(t.voxel_stream(f).row_runs) for f in range(t.frame_count))
            self.assertEqual(samples, self.info["total_samples"])
            self.assertEqual(touches, self.info["total_touches"])
            self.assertEqual(rows, self.info["total_rows"])
            for kind in self.info["chunks"]:
                mine = [c for c in t.chunks if c.kind_name == kind["kind"]]
                if kind["kind"] == "index":  # the index is not an entry of itself
                    continue
                self.assertEqual(len(mine), kind["chunks"], kind["kind"])
                self.assertEqual(sum(c.stored_bytes for c in mine), kind["stored_bytes"], kind["kind"])
                self.assertEqual(sum(c.raw_bytes for c in mine), kind["raw_bytes"], kind["kind"])
            self.assertEqual(t.dims, (32, 32, 32))
            # format 1.2 (1.1: the FRAME_INFO summary, FORMAT.md §5, one entry per slice with samples; 1.2: Need lists)
            self.assertEqual(t.format_minor, 2)
            for f in range(t.frame_count):
                info = t.frame_info(f)
                s = info.summary
                self.assertEqual(sum(s.unit_samples), info.sample_count)
                self.assertEqual(sum(s.unit_touches), info.subcube_touch_count)
                self.assertEqual(len(s.need_age), s.age_bins * len(s.unit_samples))
                self.assertEqual(len(s.parity_changes), 6 * len(s.unit_samples))
                self.assertEqual(len(s.unit_slice), len(s.unit_samples))
                self.assertGreater(len(s.unit_slice), 0)
            img = t.image(0)
            self.assertEqual(img.shape, (40, 40, 4))
            self.assertGreater(float(img[..., 3].max()), 0.0)

    def test_recomputed_stream_hashes_equal_the_recorded_ones(self):
        with TraceFile(self.trace) as t:
            for f in range(t.frame_count):
                info = t.frame_info(f)
                self.assertEqual(voxel_stream_hash(t.voxel_stream(f, verify_hash=False)), info.voxel_hash)
                self.assertEqual(subcube_stream_hash(t.subcube_stream(f, verify_hash=False)), info.subcube_hash)

    def test_voxel_arrays_equal_the_csv_export(self):
        csv = load_csv(run(TRACEGEN, "export", self.trace, "--format", "csv", "--frames", "1:2", "--out", "-",
                           "--quiet").stdout)
        first = csv["neighbour"] == 0  # one line per neighbour; k = 0 once per sample
        with TraceFile(self.trace) as t:
            v = t.voxel_stream(1)
        self.assertEqual(int(first.sum()), len(v.x))
        for col, arr in (("x", v.x), ("y", v.y), ("z", v.z), ("slice", v.slice), ("row", v.v),
                         ("column", v.column)):
            np.testing.assert_array_equal(csv[col][first], arr, err_msg=col)
        np.testing.assert_array_equal(csv["sample"][first], np.arange(len(v.x)))
        self.assertTrue(np.all(csv["frame"] == 1))

    def test_subcube_arrays_equal_the_csv_export(self):
        csv = load_csv(run(TRACEGEN, "export", self.trace, "--format", "csv", "--level", "subcube",
                           "--out", "-", "--quiet").stdout)
        with TraceFile(self.trace) as t:
            for f in range(t.frame_count):
                s = t.subcube_stream(f)
                mine = csv["frame"] == f
                np.testing.assert_array_equal(csv["subcube"][mine], s.touch_id.astype(np.int64))
                np.testing.assert_array_equal(csv["ordinal"][mine], s.touch_ordinal)
                np.testing.assert_array_equal(csv["sample"][mine], s.touch_sample)
                np.testing.assert_array_equal(csv["slice"][mine], s.row_slice[s.touch_row])
                np.testing.assert_array_equal(csv["address"][mine], s.touch_id.astype(np.int64) * (4 ** 3 * 2))

    def test_dinero_binary_equals_addresses_computed_from_the_voxel_arrays(self):
        raw = run(TRACEGEN, "export", self.trace, "--format", "dinero-binary", "--frames", "0", "--out", "-",
                  "--quiet").stdout
        rec = np.frombuffer(raw, dtype=[("addr", "<u4"), ("size", "<u2"), ("type", "u1"), ("pad", "u1")])
        with TraceFile(self.trace) as t:
            base = t.voxel_stream(0).base()
            dx, dy, _ = t.dims
        offs = np.array([[k & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)])
        vox = (base[:, None, :] + offs[None, :, :]).reshape(-1, 3)
        want = ((vox[:, 2] * dy + vox[:, 1]) * dx + vox[:, 0]) * 2
        self.assertEqual(len(rec), 8 * len(base))
        np.testing.assert_array_equal(rec["addr"].astype(np.int64), want)
        self.assertTrue(np.all(rec["size"] == 2) and np.all(rec["type"] == 0) and np.all(rec["pad"] == 0))
        din = run(TRACEGEN, "export", self.trace, "--format", "din", "--frames", "0", "--out", "-", "--quiet").stdout
        lines = din.decode().splitlines()
        self.assertEqual(lines[0], f"0 {want[0]:x}")
        self.assertEqual(lines[-1], f"0 {want[-1]:x}")
        self.assertEqual(len(lines), len(want))


class Corruption(unittest.TestCase):
    """Each damage gives TraceError naming file, chunk and frame; the C++ tools refuse the same file."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="volmem-py-bad-")
        cls.trace = os.path.join(cls.tmp, "good.trace")
        record(cls.trace, volume="spheres:size=24", image="24x24")
        with TraceFile(cls.trace) as t:
            cls.chunks = t.chunks
        with open(cls.trace, "rb") as f:
            cls.data = f.read()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def damaged(self, name, data):
        path = os.path.join(self.tmp, name)
        with open(path, "wb") as f:
            f.write(data)
        return path

    def chunk(self, kind, frame=0):
        return next(c for c in self.chunks if c.kind == kind and c.frame == frame)

    def flip(self, offset):
        b = bytearray(self.data)
        b[offset] ^= 0x40
        return bytes(b)

    def test_bad_magic(self):
        path = self.damaged("magic.trace", b"NOTATRACE" + self.data[9:])
        with self.assertRaises(TraceError) as e:
            TraceFile(path)
        self.assertIn("bad magic", str(e.exception))
        self.assertEqual(e.exception.place, "chunk 0 (frame -)")
        self.assertEqual(run(TRACEGEN, "info", path, check=False).returncode, 2)

    def test_unknown_major_version(self):
        b = bytearray(self.data)
        b[8:10] = struct.pack("<H", 7)
        with self.assertRaises(TraceError) as e:
            TraceFile(self.damaged("major.trace", bytes(b)))
        self.assertIn("major version 7", str(e.exception))

    def test_flipped_payload_byte_in_the_voxel_chunk(self):
        c = self.chunk(KIND_VOXEL, 1)
        path = self.damaged("voxel.trace", self.flip(c.offset + CHUNK_HEADER_BYTES + c.stored_bytes // 2))
        with TraceFile(path) as t:
            t.subcube_stream(1)  # a sub-cube reader never touches the damaged voxel chunk
            with self.assertRaises(TraceError) as e:
                t.voxel_stream(1)
        self.assertEqual(e.exception.file, path)
        self.assertEqual(e.exception.place, f"chunk {c.ordinal} (frame 1)")
        self.assertIn("payload checksum mismatch", e.exception.problem)
        self.assertEqual(run(TRACEGEN, "export", path, "--format", "din", "--frames", "1", "--out", "-",
                             check=False).returncode, 2)

    def test_flipped_chunk_header_byte(self):
        c = self.chunk(KIND_SUBCUBE, 0)
        with TraceFile(self.damaged("head.trace", self.flip(c.offset + 20))) as t:
            with self.assertRaises(TraceError) as e:
                t.subcube_stream(0)
        self.assertIn("chunk header checksum mismatch", str(e.exception))
        self.assertIn(f"chunk {c.ordinal} (frame 0)", str(e.exception))

    def test_damaged_footer_recovers_by_forward_scan(self):
        path = self.damaged("footer.trace", self.flip(len(self.data) - FOOTER_BYTES + 3))
        with TraceFile(path) as t:
            self.assertTrue(t.index_recovered)
            self.assertIn("recovered", t.recovery_note)
            self.assertEqual(t.frame_count, 2)
            t.voxel_stream(1)

    def test_truncation_inside_the_last_image_keeps_the_complete_frames(self):
        c = self.chunk(KIND_IMAGE, 1)
        with TraceFile(self.damaged("cut.trace", self.data[:c.offset + 10])) as t:
            self.assertTrue(t.index_recovered)
            self.assertEqual(t.frame_count, 1)
            self.assertIn("damage", t.recovery_note)

    def test_truncated_file_header(self):
        with self.assertRaises(TraceError) as e:
            TraceFile(self.damaged("short.trace", self.data[:12]))
        self.assertIn("truncated", str(e.exception))

    def test_missing_file(self):
        with self.assertRaises(TraceError):
            TraceFile(os.path.join(self.tmp, "absent.trace"))


class RoundTrip(unittest.TestCase):
    """tracegen -> export csv -> write_trace -> replay: the same cycles as replaying the original."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="volmem-py-rt-")
        cls.trace = os.path.join(cls.tmp, "orig.trace")
        record(cls.trace, volume="marschner-lobb:size=32", camera="orbit:frames=2", image="48x48")
        cls.csv = os.path.join(cls.tmp, "orig.csv")
        run(TRACEGEN, "export", cls.trace, "--format", "csv", "--out", cls.csv, "--quiet")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def replay(self, trace, name, *sets):
        report = os.path.join(self.tmp, name + ".json")
        args = [REPLAY, "run", trace, "--config", os.path.join(SOURCE_DIR, "configs", "memory", "paper.pbtxt"),
                "--report", report, "--quiet"]
        for s in sets:
            args += ["--set", s]
        run(*args)
        with open(report) as f:
            return json.load(f)

    def assert_same_totals(self, a, b):
        ta, tb = a["totals"], b["totals"]
        for key in ("samples", "cycles", "stall_cycles", "main_cache_reads", "post_cache_hits", "rdram_bytes",
                    "subcube_fills", "hazards"):
            self.assertEqual(ta.get(key), tb.get(key), key)
        self.assertGreater(int(ta["cycles"]), 0)
        self.assertEqual([f.get("cycles") for f in a["frames"]], [f.get("cycles") for f in b["frames"]])

    def test_export_then_write_trace_like_the_original_replays_to_the_same_cycles(self):
        copy = os.path.join(self.tmp, "copy.trace")
        run(WRITE_TRACE, "--input", self.csv, "--like", self.trace, "--out", copy, "--quiet")
        with TraceFile(self.trace) as a, TraceFile(copy) as b:
            for f in range(a.frame_count):  # the rebuilt streams are the very streams tracegen recorded
                self.assertEqual(a.frame_info(f).voxel_hash, b.frame_info(f).voxel_hash)
                self.assertEqual(a.frame_info(f).subcube_hash, b.frame_info(f).subcube_hash)
        self.assert_same_totals(self.replay(self.trace, "orig"), self.replay(copy, "copy"))

    def test_a_foreign_sample_list_without_columns_or_geometry_replays_to_the_same_cycles(self):
        # what another renderer would print: slice,row,x,y,z only, one line per sample
        with open(self.csv, "rb") as f:
            csv = load_csv(f.read())
        first = csv["neighbour"] == 0
        plain = os.path.join(self.tmp, "plain.csv")
        with open(plain, "w") as f:
            f.write("frame,slice,row,x,y,z\n")
            cols = [csv[c][first] for c in ("frame", "slice", "row", "x", "y", "z")]
            np.savetxt(f, np.stack(cols, axis=1), fmt="%d", delimiter=",")
        foreign = os.path.join(self.tmp, "foreign.trace")
        with TraceFile(self.trace) as t:
            spec = t.header.volume.spec
        run(WRITE_TRACE, "--input", plain, "--volume", spec, "--subcube-edge", "4", "--out", foreign, "--quiet")
        with TraceFile(foreign) as t, TraceFile(self.trace) as orig:
            self.assertEqual(t.frame_count, 2)
            for f in range(2):  # no columns given: the sub-cube stream is still the one tracegen recorded
                self.assertEqual(t.frame_info(f).subcube_hash, orig.frame_info(f).subcube_hash)
        # oracle prefetch needs only the sub-cube stream, not the slice geometry a foreign renderer lacks
        self.assert_same_totals(self.replay(self.trace, "orig-oracle", "prefetch.mode=ORACLE"),
                                self.replay(foreign, "foreign-oracle", "prefetch.mode=ORACLE"))

    def test_write_trace_rejects_a_bad_line_with_its_number(self):
        bad = os.path.join(self.tmp, "bad.csv")
        with open(bad, "w") as f:
            f.write("slice,row,x,y,z\n0,0,65536,65536,65536\n0,0,abc,0,0\n")
        p = run(WRITE_TRACE, "--input", bad, "--dims", "8x8x8", "--out", os.path.join(self.tmp, "bad.trace"),
                check=False)
        self.assertEqual(p.returncode, 2)
        self.assertIn("line 3", p.stderr.decode())
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "bad.trace")))


if __name__ == "__main__":
    unittest.main()
