// Test helpers for the container: synthetic frames built by hand (a small perspective-like slice stack
// with fractional DDA parameters and holes in the rows), and RawTrace, an independent re-implementation
// of FORMAT.md's byte layout used to rewrite chunks with valid checksums (impossible-value tests,
// structured mutations).
#pragma once
#include <gtest/gtest.h>
#include <unistd.h>
#include <xxhash.h>
#include <zstd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "status.h"
#include "temp_dir.h"
#include "trace_io.h"
#include "trace_model.h"

namespace volmem::test {

inline constexpr uint32_t kDims[3] = {40, 36, 32};
inline constexpr uint32_t kEdge = 4;

inline pb::TraceHeader make_header(uint32_t frames) {
  pb::TraceHeader h;
  h.set_tool_version("test");
  h.mutable_volume()->set_spec("synthetic:test");
  h.mutable_volume()->set_dim_x(kDims[0]);
  h.mutable_volume()->set_dim_y(kDims[1]);
  h.mutable_volume()->set_dim_z(kDims[2]);
  h.mutable_volume()->set_voxel_type("uint16");
  h.mutable_renderer()->set_subcube_edge(kEdge);
  h.set_frame_count(frames);
  h.add_levels("subcube");
  h.add_levels("voxel");
  return h;
}

inline uint64_t subcube_of(int64_t x, int64_t y, int64_t z) {
  const uint64_t gx = (kDims[0] + kEdge - 1) / kEdge, gy = (kDims[1] + kEdge - 1) / kEdge;
  return uint64_t(x / kEdge) + gx * (uint64_t(y / kEdge) + gy * uint64_t(z / kEdge));
}

// A frame of `slices` slices x `height` rows x `width` columns. Positions: each slice is a plane at
// depth z, rows step along y, columns along x with a slice-dependent (perspective-like) step; some
// rows have holes (two runs) and some are dropped (no samples), as early termination would do.
inline FrameTrace make_frame(uint32_t frame, uint32_t seed, uint32_t slices = 3, uint32_t height = 5,
                             uint32_t width = 24) {
  std::mt19937 rng(seed * 7919u + frame);  // 32-bit results: uint32_t arithmetic below
  FrameTrace t;
  t.info.set_frame(frame);
  t.info.mutable_geometry()->set_grid_width(width);
  t.info.mutable_geometry()->set_grid_height(height);
  t.info.mutable_geometry()->set_slice_count(slices);
  t.subcube_edge = kEdge;
  t.has_subcubes = true;
  t.has_voxels = true;
  uint64_t samples = 0;
  for (uint32_t s = 0; s < slices; ++s) {
    const int64_t step_x = kFixedOne + int64_t(s) * 977 + int64_t(rng() % 300);  // ~1 voxel, grows per slice
    const int64_t step_y = int64_t(rng() % 2000) - 1000;
    for (uint32_t v = 0; v < height; ++v) {
      if (rng() % 7 == 0) continue;  // a row without samples is not recorded
      RowRecord r;
      r.slice = s;
      r.v = v;
      r.p0[0] = 2 * kFixedOne + int64_t(rng() % 5000);
      r.p0[1] = (4 + 4 * int64_t(v)) * kFixedOne + 12345 * int64_t(s);
      r.p0[2] = (3 + 5 * int64_t(s)) * kFixedOne + int64_t(v) * 321;
      r.step[0] = step_x;
      r.step[1] = step_y;
      r.step[2] = 0;
      r.run_begin = uint32_t(t.runs.size());
      const uint32_t a = uint32_t(rng() % 4), len1 = uint32_t(3 + rng() % 8);
      t.runs.push_back(ColumnRun{a, len1});
      if (rng() % 2) t.runs.push_back(ColumnRun{a + len1 + 1 + uint32_t(rng() % 3), uint32_t(2 + rng() % 6)});
      r.run_count = uint32_t(t.runs.size()) - r.run_begin;
      r.sample_begin = samples;
      r.touch_begin = uint32_t(t.touches.size());
      std::set<uint64_t> seen;
      uint32_t ordinal = 0;
      for_each_sample(t, r, [&](uint32_t, int64_t x, int64_t y, int64_t z) {
        const int64_t bx = x >> kFracBits, by = y >> kFracBits, bz = z >> kFracBits;
        for (int c = 0; c < 8; ++c) {
          const uint64_t id = subcube_of(bx + (c & 1), by + ((c >> 1) & 1), bz + ((c >> 2) & 1));
          if (seen.insert(id).second) t.touches.push_back(SubcubeTouch{uint32_t(id), ordinal});
        }
        ++ordinal;
      });
      r.sample_count = ordinal;
      r.touch_count = uint32_t(t.touches.size()) - r.touch_begin;
      samples += ordinal;
      t.rows.push_back(r);
    }
  }
  t.info.set_sample_count(samples);
  t.info.set_row_count(uint32_t(t.rows.size()));
  t.info.set_subcube_touch_count(t.touches.size());
  t.info.set_subcube_hash(hash_subcube_stream(t));
  t.info.set_voxel_hash(hash_voxel_stream(t));
  return t;
}

inline Image make_test_image(uint32_t frame, uint32_t w = 8, uint32_t h = 6) {
  Image img;
  img.width = w;
  img.height = h;
  img.rgba.resize(size_t(w) * h * 4);
  for (size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = float((i * 37 + frame * 11) % 101) / 100.0f;
  return img;
}

// A fresh temporary directory per test, removed afterwards; on tmpfs when there is one: the corruption
// tests rewrite small files thousands of times.
struct TempDir : volmem::testing::TempDir {
  TempDir() : volmem::testing::TempDir(kPreferRam) {}
};

inline std::string write_trace(const std::string& path, uint32_t frames, uint32_t seed = 1, bool images = true) {
  TraceWriter w(path, make_header(frames));
  for (uint32_t f = 0; f < frames; ++f) {
    const FrameTrace t = make_frame(f, seed);
    const Image img = make_test_image(f);
    w.add_frame(t, images ? &img : nullptr);
  }
  w.finish();
  return path;
}

inline std::string read_bytes(const std::string& path) { return volmem::testing::read_all(path); }
inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::filesystem::remove(path);  // a new file, not a truncated one (see TempDir)
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

inline uint64_t le(const std::string& b, size_t off, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(b[off + size_t(i)])) << (8 * i);
  return v;
}
inline void put_le(std::string& b, size_t off, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) b[off + size_t(i)] = char(uint8_t(v >> (8 * i)));
}

// The file as FORMAT.md describes it, parsed without the library: file header, chunks, footer.
struct RawTrace {
  struct Chunk {
    uint8_t kind;
    uint32_t ordinal, frame;
    std::string raw;  // decompressed payload
    // as read: serialize() writes an unchanged chunk's payload as it was stored (the writer may have
    // compressed it otherwise than one-shot ZSTD_compress, e.g. the streamed SUBCUBE chunks)
    std::string raw_as_read, stored_as_read;
  };
  std::string file_header;
  std::vector<Chunk> chunks;  // including the index chunk (last)

  explicit RawTrace(const std::string& bytes) {
    file_header = bytes.substr(0, kFileHeaderBytes);
    size_t pos = kFileHeaderBytes;
    while (pos + kChunkHeaderBytes <= bytes.size() - kFooterBytes) {
      EXPECT_EQ(bytes.compare(pos, 4, "VMCK"), 0);
      EXPECT_EQ(le(bytes, pos + 40, 8), XXH3_64bits(bytes.data() + pos, 40));
      Chunk c;
      c.kind = uint8_t(bytes[pos + 4]);
      c.ordinal = uint32_t(le(bytes, pos + 8, 4));
      c.frame = uint32_t(le(bytes, pos + 12, 4));
      const uint64_t stored = le(bytes, pos + 16, 8), raw = le(bytes, pos + 24, 8);
      EXPECT_EQ(le(bytes, pos + 32, 8), XXH3_64bits(bytes.data() + pos + kChunkHeaderBytes, stored));
      c.raw.resize(raw);
      EXPECT_EQ(ZSTD_decompress(c.raw.data(), raw, bytes.data() + pos + kChunkHeaderBytes, stored), raw);
      c.raw_as_read = c.raw;
      c.stored_as_read = bytes.substr(pos + kChunkHeaderBytes, stored);
      chunks.push_back(c);
      pos += kChunkHeaderBytes + stored;
    }
    EXPECT_EQ(pos, bytes.size() - kFooterBytes);
  }

  // Index of the chunk of `kind` for frame `frame` (kNoFrame for header/index).
  size_t find(ChunkKind kind, uint32_t frame) const {
    for (size_t i = 0; i < chunks.size(); ++i)
      if (chunks[i].kind == uint8_t(kind) && chunks[i].frame == frame) return i;
    ADD_FAILURE() << "no chunk " << chunk_kind_name(kind) << " frame " << frame;
    return 0;
  }

  template <class Msg>
  Msg get(size_t i) const {
    Msg m;
    EXPECT_TRUE(m.ParseFromString(chunks[i].raw));
    return m;
  }
  template <class Msg>
  void set(size_t i, const Msg& m) {
    chunks[i].raw = m.SerializeAsString();
  }

  // Re-encodes every changed chunk (one-shot zstd) with fresh checksums, an unchanged one as it was
  // stored (its trailer, e.g. a SUBCUBE chunk's Need lists, included); the index entries are rebuilt (offsets, lengths)
  // unless keep_index is set, in which case the index payload is written as stored in chunks.back().
  std::string serialize(bool keep_index = false) const {
    std::string out = file_header;
    pb::TraceIndex index;
    if (!chunks.empty()) index.ParseFromString(chunks.back().raw);
    for (size_t i = 0; i < chunks.size(); ++i) {
      const Chunk& c = chunks[i];
      const bool is_index = c.kind == uint8_t(ChunkKind::kIndex);
      std::string raw = c.raw;
      if (is_index && !keep_index) raw = index.SerializeAsString();
      std::string stored;
      if (raw == c.raw_as_read) {
        stored = c.stored_as_read;
      } else {
        stored.resize(ZSTD_compressBound(raw.size()));
        stored.resize(ZSTD_compress(stored.data(), stored.size(), raw.data(), raw.size(), 3));
      }
      if (!is_index && !keep_index && int(i) < index.chunks_size()) {
        index.mutable_chunks(int(i))->set_offset(out.size());
        index.mutable_chunks(int(i))->set_stored_bytes(stored.size());
        index.mutable_chunks(int(i))->set_raw_bytes(raw.size());
      }
      if (is_index) index_offset_ = out.size();
      std::string head(kChunkHeaderBytes, '\0');
      std::memcpy(head.data(), "VMCK", 4);
      head[4] = char(c.kind);
      head[5] = 1;
      put_le(head, 8, c.ordinal, 4);
      put_le(head, 12, c.frame, 4);
      put_le(head, 16, stored.size(), 8);
      put_le(head, 24, raw.size(), 8);
      put_le(head, 32, XXH3_64bits(stored.data(), stored.size()), 8);
      put_le(head, 40, XXH3_64bits(head.data(), 40), 8);
      out += head + stored;
    }
    std::string footer(kFooterBytes, '\0');
    put_le(footer, 0, index_offset_, 8);
    put_le(footer, 8, out.size() - index_offset_, 8);
    put_le(footer, 16, XXH3_64bits(footer.data(), 16), 8);
    const unsigned char magic[8] = {0x89, 'V', 'M', 'T', 'E', 'N', 'D', '\n'};
    std::memcpy(footer.data() + 24, magic, 8);
    return out + footer;
  }

 private:
  mutable uint64_t index_offset_ = 0;
};

// Opens and reads everything a replay would: every frame with both streams, every image.
inline void read_everything(const std::string& path) {
  TraceReader r(path);
  for (uint32_t f = 0; f < r.frame_count(); ++f) {
    (void)r.read_frame(f, StreamSelection{true, true});
    if (r.has_image(f)) (void)r.read_image(f);
  }
}

inline void expect_same_frame(const FrameTrace& a, const FrameTrace& b) {
  ASSERT_EQ(a.rows.size(), b.rows.size());
  ASSERT_EQ(a.touches.size(), b.touches.size());
  ASSERT_EQ(a.runs.size(), b.runs.size());
  for (size_t i = 0; i < a.rows.size(); ++i) {
    const RowRecord &x = a.rows[i], &y = b.rows[i];
    EXPECT_EQ(x.slice, y.slice);
    EXPECT_EQ(x.v, y.v);
    EXPECT_EQ(x.sample_count, y.sample_count);
    EXPECT_EQ(x.sample_begin, y.sample_begin);
    EXPECT_EQ(x.touch_begin, y.touch_begin);
    EXPECT_EQ(x.touch_count, y.touch_count);
    EXPECT_EQ(x.run_begin, y.run_begin);
    EXPECT_EQ(x.run_count, y.run_count);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(x.p0[k], y.p0[k]);
      EXPECT_EQ(x.step[k], y.step[k]);
    }
  }
  for (size_t i = 0; i < a.touches.size(); ++i) {
    EXPECT_EQ(a.touches[i].id, b.touches[i].id);
    EXPECT_EQ(a.touches[i].ordinal, b.touches[i].ordinal);
  }
  for (size_t i = 0; i < a.runs.size(); ++i) {
    EXPECT_EQ(a.runs[i].begin, b.runs[i].begin);
    EXPECT_EQ(a.runs[i].length, b.runs[i].length);
  }
}

}  // namespace volmem::test
