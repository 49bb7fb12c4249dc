// Container: round trip, seeking and selective decoding (proved by counters), temp-file + rename,
// writer-side validation, version rules, thread-safe reads, `info`.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include <random>
#include <thread>
#include <utility>

#include <zstd.h>

#include "synthetic.h"
#include "trace_builder.h"
#include "trace_codec.h"
#include "trace_info.h"
#include "trace_wire.h"

namespace volmem::test {
namespace {

TEST(Container, RoundTripReproducesEveryFrameExactly) {
  TempDir dir;
  const std::string path = write_trace(dir.file("rt.trace"), 4, 3);
  TraceReader r(path);
  EXPECT_FALSE(r.index_recovered());
  EXPECT_TRUE(r.recovery_note().empty());
  ASSERT_EQ(r.frame_count(), 4u);
  EXPECT_EQ(r.header().format_major(), kFormatMajor);
  EXPECT_EQ(r.header().volume().dim_x(), kDims[0]);
  EXPECT_EQ(r.header().tool_version(), "test");
  for (uint32_t f = 0; f < 4; ++f) {
    const FrameTrace want = make_frame(f, 3);
    const FrameTrace got = r.read_frame(f, StreamSelection{true, true});
    EXPECT_TRUE(got.has_subcubes && got.has_voxels);
    EXPECT_EQ(got.subcube_edge, kEdge);
    EXPECT_EQ(got.info.sample_count(), want.info.sample_count());
    EXPECT_EQ(got.info.voxel_hash(), want.info.voxel_hash());
    EXPECT_EQ(got.info.subcube_hash(), want.info.subcube_hash());
    expect_same_frame(want, got);
    // the sample sequence itself, not only the representation
    std::vector<int64_t> a, b;
    for (const RowRecord& row : want.rows)
      for_each_sample(want, row, [&](uint32_t c, int64_t x, int64_t y, int64_t z) { a.insert(a.end(), {c, x, y, z}); });
    for (const RowRecord& row : got.rows)
      for_each_sample(got, row, [&](uint32_t c, int64_t x, int64_t y, int64_t z) { b.insert(b.end(), {c, x, y, z}); });
    EXPECT_EQ(a, b);
    ASSERT_TRUE(r.has_image(f));
    const Image img = r.read_image(f);
    const Image ref = make_test_image(f);
    EXPECT_EQ(img.width, ref.width);
    EXPECT_EQ(img.height, ref.height);
    EXPECT_EQ(img.rgba, ref.rgba);
  }
}

TEST(Container, WriterFillsMissingCountsAndHashes) {
  TempDir dir;
  const std::string path = dir.file("fill.trace");
  FrameTrace t = make_frame(0, 5);
  const pb::FrameInfo full = t.info;
  t.info.clear_sample_count();
  t.info.clear_row_count();
  t.info.clear_subcube_touch_count();
  t.info.clear_subcube_hash();
  t.info.clear_voxel_hash();
  {
    TraceWriter w(path, make_header(1));
    w.add_frame(t, nullptr);
    w.finish();
  }
  TraceReader r(path);
  const pb::FrameInfo info = r.read_frame_info(0);
  EXPECT_EQ(info.sample_count(), full.sample_count());
  EXPECT_EQ(info.row_count(), full.row_count());
  EXPECT_EQ(info.subcube_touch_count(), full.subcube_touch_count());
  EXPECT_EQ(info.subcube_hash(), full.subcube_hash());
  EXPECT_EQ(info.voxel_hash(), full.voxel_hash());
  EXPECT_FALSE(r.has_image(0));
}

TEST(Container, LargeDeltasAndExtremePositionsRoundTrip) {
  // Large p0 jumps and negative steps exercise the zig-zag / wrapping deltas.
  TempDir dir;
  const std::string path = dir.file("extreme.trace");
  pb::TraceHeader h = make_header(1);
  h.mutable_volume()->set_dim_x(30000);
  h.mutable_volume()->set_dim_y(30000);
  h.mutable_volume()->set_dim_z(3);
  FrameTrace t;
  t.info.set_frame(0);
  t.subcube_edge = kEdge;
  t.has_subcubes = true;
  t.has_voxels = true;
  const int64_t top = int64_t(29999) * kFixedOne - 1;
  for (uint32_t i = 0; i < 6; ++i) {
    RowRecord r;
    r.slice = i / 2;
    r.v = (i % 2) ? 7 : 1000;  // v decreases within a slice: zig-zag handles it
    r.p0[0] = (i % 2) ? top : 0;
    r.p0[1] = (i % 2) ? 0 : top - 3;
    r.p0[2] = int64_t(i) * 3000;
    r.step[0] = (i % 2) ? -kFixedOne * 1000 : kFixedOne * 999;
    r.step[1] = (i % 2) ? 0 : -1;
    r.step[2] = 0;
    r.run_begin = uint32_t(t.runs.size());
    t.runs.push_back(ColumnRun{0, 3});
    r.run_count = 1;
    r.sample_count = 3;
    r.touch_begin = uint32_t(t.touches.size());
    t.touches.push_back(SubcubeTouch{i % 2 ? 0u : 7499u * 7500u - 1, 0});
    t.touches.push_back(SubcubeTouch{3, 2});
    r.touch_count = 2;
    t.rows.push_back(r);
  }
  {
    TraceWriter w(path, h);
    w.add_frame(t, nullptr);
    w.finish();
  }
  TraceReader r(path);
  const FrameTrace got = r.read_frame(0, {});
  uint64_t begin = 0;
  for (RowRecord& row : t.rows) row.sample_begin = std::exchange(begin, begin + row.sample_count);
  expect_same_frame(t, got);
}

TEST(Container, ReadFrameIntoReusesAndResetsTheFrame) {
  TempDir dir;
  const std::string path = write_trace(dir.file("into.trace"), 3, 14);
  TraceReader r(path);
  FrameTrace t;
  r.read_frame_into(0, StreamSelection{true, true}, t);
  expect_same_frame(make_frame(0, 14), t);
  r.read_frame_into(2, StreamSelection{true, true}, t);  // into the arrays of frame 0
  expect_same_frame(make_frame(2, 14), t);
  EXPECT_EQ(t.info.frame(), 2u);
  r.read_frame_into(1, StreamSelection{true, false}, t);  // nothing of the voxel stream survives
  EXPECT_FALSE(t.has_voxels);
  EXPECT_TRUE(t.runs.empty());
  EXPECT_EQ(t.touches.size(), make_frame(1, 14).touches.size());
}

// The stream chunks are decoded straight from protobuf wire format; any protobuf encoder's output
// must read the same: unpacked repeated fields, fields out of order, unknown fields of every wire type.
TEST(Container, StreamDecoderAcceptsAnyValidProtobufEncoding) {
  TempDir dir;
  const std::string path = write_trace(dir.file("wire.trace"), 2, 15);
  RawTrace raw(read_bytes(path));
  auto varint = [](std::string& out, uint64_t v) {
    while (v >= 0x80) {
      out += char(uint8_t(v) | 0x80);
      v >>= 7;
    }
    out += char(uint8_t(v));
  };
  auto unpacked = [&](const google::protobuf::Message& m) {
    // every field unpacked, in reverse field order, with unknown fields interleaved
    std::string out;
    const auto* d = m.GetDescriptor();
    const auto* refl = m.GetReflection();
    for (int i = d->field_count() - 1; i >= 0; --i) {
      const auto* f = d->field(i);
      varint(out, uint64_t(90 + i) << 3 | 0);  // unknown varint
      varint(out, 12345);
      varint(out, uint64_t(91 + i) << 3 | 2);  // unknown bytes
      varint(out, 3);
      out += "abc";
      varint(out, uint64_t(92 + i) << 3 | 5);  // unknown fixed32
      out += std::string(4, '\x7f');
      varint(out, uint64_t(93 + i) << 3 | 1);  // unknown fixed64
      out += std::string(8, '\x01');
      auto put = [&](uint64_t v) {
        varint(out, uint64_t(f->number()) << 3 | 0);
        varint(out, v);
      };
      auto value = [&](int k) -> uint64_t {
        using FD = google::protobuf::FieldDescriptor;
        switch (f->cpp_type()) {
          case FD::CPPTYPE_UINT32: return k < 0 ? refl->GetUInt32(m, f) : refl->GetRepeatedUInt32(m, f, k);
          case FD::CPPTYPE_INT64: {
            const int64_t v = k < 0 ? refl->GetInt64(m, f) : refl->GetRepeatedInt64(m, f, k);
            return (uint64_t(v) << 1) ^ uint64_t(v >> 63);  // sint64
          }
          default: ADD_FAILURE() << "unexpected field type"; return 0;
        }
      };
      if (f->is_repeated()) {
        for (int k = 0; k < refl->FieldSize(m, f); ++k) put(value(k));
      } else if (refl->HasField(m, f)) {
        put(value(-1));
      }
    }
    return out;
  };
  for (uint32_t f = 0; f < 2; ++f) {
    const size_t sc = raw.find(ChunkKind::kSubcube, f), vc = raw.find(ChunkKind::kVoxel, f);
    raw.chunks[sc].raw = unpacked(raw.get<pb::SubcubeStream>(sc));
    raw.chunks[vc].raw = unpacked(raw.get<pb::VoxelStream>(vc));
  }
  const std::string rewritten = dir.file("unpacked.trace");
  write_bytes(rewritten, raw.serialize());
  TraceReader r(rewritten);
  for (uint32_t f = 0; f < 2; ++f) expect_same_frame(make_frame(f, 15), r.read_frame(f, StreamSelection{true, true}));
}

// A frame of slices x rows x columns samples at random positions in the kDims volume: a row and
// up to 8 first touches per sample, so its messages are large for a test (~1 MB at 16 x 40 x 64).
FrameTrace scattered_frame(uint32_t frame, uint32_t slices, uint32_t rows, uint32_t columns) {
  std::mt19937 rng(frame * 31u + 7u);
  FrameBuilder b(frame, kDims, kEdge);
  auto coordinate = [&](uint32_t dim) { return int64_t(rng() % uint32_t((dim - 1) * kFixedOne)); };
  for (uint32_t s = 0; s < slices; ++s)
    for (uint32_t v = 0; v < rows; ++v)
      for (uint32_t c = 0; c < columns; ++c) b.add_sample(s, v, c, coordinate(kDims[0]), coordinate(kDims[1]), coordinate(kDims[2]));
  return b.finish();
}

// The writer compresses each SUBCUBE message while it encodes it, so no buffer holds a frame's message
// (trace_writer.cpp, encode_subcubes_streamed): what it stores must still decompress to the message
// encode_subcubes builds, byte for byte, in one zstd frame that carries its content size (FORMAT.md §1),
// also for frames whose message spans many of the encoder's 64 KiB buffers.
TEST(Container, StreamedSubcubeChunkIsTheEncodedMessage) {
  TempDir dir;
  const std::string path = dir.file("streamed.trace");
  std::vector<FrameTrace> frames = {make_frame(0, 4), scattered_frame(1, 16, 40, 64)};
  {
    TraceWriter w(path, make_header(2));
    for (const FrameTrace& t : frames) w.add_frame(t, nullptr);
    w.finish();
  }
  const std::string bytes = read_bytes(path);
  RawTrace raw(bytes);
  size_t largest = 0;
  for (uint32_t f = 0; f < 2; ++f) {
    const size_t sc = raw.find(ChunkKind::kSubcube, f);
    std::string expected;
    trace_detail::encode_subcubes(frames[f], expected);
    EXPECT_EQ(raw.chunks[sc].raw, expected) << "frame " << f;
    largest = std::max(largest, expected.size());
    const std::string& stored = raw.chunks[sc].stored_as_read;
    EXPECT_EQ(ZSTD_getFrameContentSize(stored.data(), stored.size()), expected.size());
    EXPECT_EQ(ZSTD_findFrameCompressedSize(stored.data(), stored.size()), stored.size());  // one frame, no trailer
  }
  EXPECT_GT(largest, 4u * trace_detail::wire::StreamEncoder::kBufferBytes);
  TraceReader r(path);
  for (uint32_t f = 0; f < 2; ++f) expect_same_frame(frames[f], r.read_frame(f, StreamSelection{true, true}));
}

// encode_subcubes_streamed hands out encode_subcubes's bytes (in pieces) after the exact length.
TEST(Container, StreamedEncodingIsTheEncoding) {
  for (const FrameTrace& t : {make_frame(0, 9), scattered_frame(3, 8, 20, 64), FrameTrace{}}) {
    std::string expected, got;
    trace_detail::encode_subcubes(t, expected);
    uint64_t announced = ~uint64_t{0};
    size_t pieces = 0;
    const uint64_t n = trace_detail::encode_subcubes_streamed(
        t, [&](uint64_t length) { announced = length; },
        [&](const char* p, size_t k) {
          EXPECT_EQ(announced, expected.size());  // before the first byte
          got.append(p, k);
          ++pieces;
        });
    EXPECT_EQ(got, expected);
    EXPECT_EQ(n, expected.size());
    EXPECT_EQ(announced, expected.size());
    EXPECT_GE(pieces, expected.size() / trace_detail::wire::StreamEncoder::kBufferBytes);
  }
}

TEST(Container, SeekToFrameReadsOnlyThatFramesChunks) {
  TempDir dir;
  const std::string path = write_trace(dir.file("seek.trace"), 5, 2);
  TraceReader r(path);
  const ReadCounters& c = r.counters();
  const uint64_t bytes0 = c.bytes_read;
  const uint64_t info0 = c.chunks_read[size_t(ChunkKind::kFrameInfo)];
  const uint64_t vox0 = c.chunks_read[size_t(ChunkKind::kVoxel)];
  (void)r.read_frame(3, StreamSelection{true, true});
  // exactly frame 3's FRAME_INFO, SUBCUBE and VOXEL chunks, header + payload, and nothing else
  uint64_t expect = 0;
  for (const ChunkLocation& loc : r.chunks())
    if (loc.frame == 3 && loc.kind != ChunkKind::kImage) expect += kChunkHeaderBytes + loc.stored_bytes;
  EXPECT_EQ(c.bytes_read - bytes0, expect);
  EXPECT_EQ(c.chunks_read[size_t(ChunkKind::kFrameInfo)] - info0, 1u);
  EXPECT_EQ(c.chunks_read[size_t(ChunkKind::kVoxel)] - vox0, 1u);
  EXPECT_EQ(c.chunks_read[size_t(ChunkKind::kImage)], 0u);

  // Stronger: destroy the payloads of frames 0..2 on disk; frame 3 still reads, earlier ones fail.
  std::string bytes = read_bytes(path);
  for (const ChunkLocation& loc : r.chunks())
    if (loc.frame < 3) bytes[loc.offset + kChunkHeaderBytes] ^= 0x5a;
  const std::string damaged = dir.file("damaged.trace");
  write_bytes(damaged, bytes);
  TraceReader d(damaged);
  EXPECT_FALSE(d.index_recovered());
  EXPECT_NO_THROW((void)d.read_frame(3, StreamSelection{true, true}));
  EXPECT_NO_THROW((void)d.read_image(4));
  EXPECT_THROW((void)d.read_frame(2, StreamSelection{true, true}), Error);
}

// verify_frame_chunks (the analytic level reads only FRAME_INFO): it checks every chunk of the frame
// without decompressing any, and refuses a flipped payload byte or a chunk header that disagrees
// with the index, naming the chunk.
TEST(Container, VerifyFrameChunksChecksWithoutDecompressing) {
  TempDir dir;
  const std::string path = write_trace(dir.file("v.trace"), 3, 2);
  {
    TraceReader r(path);
    for (uint32_t f = 0; f < 3; ++f) EXPECT_NO_THROW(r.verify_frame_chunks(f));
    for (const ChunkKind k : {ChunkKind::kFrameInfo, ChunkKind::kSubcube, ChunkKind::kVoxel, ChunkKind::kImage})
      EXPECT_EQ(r.counters().chunks_decompressed[size_t(k)], 0u) << int(k);
    EXPECT_EQ(r.counters().chunks_read[size_t(ChunkKind::kSubcube)], 3u);
    EXPECT_THROW(r.verify_frame_chunks(3), Error);
  }
  std::string bytes = read_bytes(path);
  const TraceReader intact(path);
  for (const ChunkLocation& loc : intact.chunks()) {
    if (loc.frame != 1 || loc.kind != ChunkKind::kSubcube) continue;
    std::string payload = bytes, length = bytes;
    payload[loc.offset + kChunkHeaderBytes + loc.stored_bytes / 2] ^= 0x01;
    length[loc.offset + 16] ^= 0x01;  // stored_length: the header hash fails, or the index disagrees
    for (const std::string& damaged : {payload, length}) {
      const std::string file = dir.file("damaged.trace");
      write_bytes(file, damaged);
      TraceReader r(file);
      EXPECT_NO_THROW(r.verify_frame_chunks(0));
      EXPECT_NO_THROW((void)r.read_frame_info(1));  // FRAME_INFO itself is intact
      try {
        r.verify_frame_chunks(1);
        ADD_FAILURE() << "damaged SUBCUBE chunk of frame 1 not refused";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("chunk " + std::to_string(loc.ordinal)), std::string::npos) << e.what();
      }
    }
  }
}

// verify_frame_chunk_headers (what the analytic level checks, so that its work does not grow with the
// frame): it reads no payload, refuses a chunk header that is damaged or disagrees with the index,
// naming the chunk, and lets a flipped payload byte pass (verify_frame_chunks finds that).
TEST(Container, VerifyFrameChunkHeadersReadsNoPayload) {
  TempDir dir;
  const std::string path = write_trace(dir.file("h.trace"), 3, 2);
  {
    TraceReader r(path);
    const uint64_t before = r.counters().bytes_read;
    for (uint32_t f = 0; f < 3; ++f) EXPECT_NO_THROW(r.verify_frame_chunk_headers(f));
    EXPECT_EQ(r.counters().bytes_read - before, 3u * 4u * kChunkHeaderBytes);  // 4 chunks per frame, headers only
    EXPECT_THROW(r.verify_frame_chunk_headers(3), Error);
  }
  const std::string bytes = read_bytes(path);
  const TraceReader intact(path);
  for (const ChunkLocation& loc : intact.chunks()) {
    if (loc.frame != 1 || loc.kind != ChunkKind::kSubcube) continue;
    std::string payload = bytes, length = bytes, kind = bytes;
    payload[loc.offset + kChunkHeaderBytes + loc.stored_bytes / 2] ^= 0x01;
    length[loc.offset + 16] ^= 0x01;  // stored_length: the header hash fails
    kind[loc.offset + 4] ^= 0x01;     // kind: the header hash fails
    const std::string file = dir.file("damaged.trace");
    write_bytes(file, payload);
    EXPECT_NO_THROW(TraceReader(file).verify_frame_chunk_headers(1));
    EXPECT_THROW(TraceReader(file).verify_frame_chunks(1), Error);
    for (const std::string& damaged : {length, kind}) {
      write_bytes(file, damaged);
      TraceReader r(file);
      EXPECT_NO_THROW(r.verify_frame_chunk_headers(0));
      try {
        r.verify_frame_chunk_headers(1);
        ADD_FAILURE() << "damaged SUBCUBE chunk header of frame 1 not refused";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("chunk " + std::to_string(loc.ordinal)), std::string::npos) << e.what();
      }
    }
  }
}

TEST(Container, SubcubeOnlyReadDecompressesNoVoxelChunk) {
  TempDir dir;
  const std::string path = write_trace(dir.file("sub.trace"), 4, 4);
  TraceReader r(path);
  for (uint32_t f = 0; f < 4; ++f) {
    const FrameTrace t = r.read_frame(f, StreamSelection{true, false});
    EXPECT_TRUE(t.has_subcubes);
    EXPECT_FALSE(t.has_voxels);
    EXPECT_TRUE(t.runs.empty());
    EXPECT_EQ(t.touches.size(), make_frame(f, 4).touches.size());
  }
  const ReadCounters& c = r.counters();
  EXPECT_EQ(c.chunks_read[size_t(ChunkKind::kVoxel)], 0u);
  EXPECT_EQ(c.chunks_decompressed[size_t(ChunkKind::kVoxel)], 0u);
  EXPECT_EQ(c.chunks_decompressed[size_t(ChunkKind::kImage)], 0u);
  EXPECT_EQ(c.chunks_decompressed[size_t(ChunkKind::kSubcube)], 4u);
  EXPECT_EQ(c.chunks_decompressed[size_t(ChunkKind::kFrameInfo)], 4u);

  // and the other way round: a voxel-only read never touches SUBCUBE chunks but still has rows
  TraceReader v(path);
  const FrameTrace t = v.read_frame(2, StreamSelection{false, true});
  EXPECT_TRUE(t.has_voxels);
  EXPECT_FALSE(t.has_subcubes);
  const FrameTrace want = make_frame(2, 4);
  ASSERT_EQ(t.rows.size(), want.rows.size());
  for (size_t i = 0; i < t.rows.size(); ++i) {
    EXPECT_EQ(t.rows[i].slice, want.rows[i].slice);
    EXPECT_EQ(t.rows[i].v, want.rows[i].v);
    EXPECT_EQ(t.rows[i].sample_count, want.rows[i].sample_count);
  }
  EXPECT_EQ(v.counters().chunks_read[size_t(ChunkKind::kSubcube)], 0u);
}

TEST(Container, ConcurrentReadsAgreeWithSequentialReads) {
  TempDir dir;
  const std::string path = write_trace(dir.file("mt.trace"), 6, 8);
  TraceReader r(path);
  std::vector<uint64_t> seq(6), par(6);
  for (uint32_t f = 0; f < 6; ++f) seq[f] = hash_voxel_stream(r.read_frame(f, {}));
  std::thread a([&] { for (uint32_t f = 0; f < 6; f += 2) par[f] = hash_voxel_stream(r.read_frame(f, {})); });
  std::thread b([&] { for (uint32_t f = 1; f < 6; f += 2) par[f] = hash_voxel_stream(r.read_frame(f, {})); });
  a.join();
  b.join();
  EXPECT_EQ(seq, par);
  EXPECT_EQ(r.counters().chunks_read[size_t(ChunkKind::kVoxel)], 12u);
}

TEST(Container, WriterUsesTemporaryNameUntilFinish) {
  TempDir dir;
  const std::string path = dir.file("tmp.trace");
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    TraceWriter w(path, make_header(2));
    w.add_frame(make_frame(0, 1), nullptr);
    EXPECT_FALSE(std::filesystem::exists(path));
    EXPECT_TRUE(std::filesystem::exists(tmp));
    // destroyed without finish(): an interrupted recording
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(tmp));
  {
    TraceWriter w(path, make_header(1));
    w.add_frame(make_frame(0, 1), nullptr);
    w.finish();
    EXPECT_TRUE(std::filesystem::exists(path));
    EXPECT_FALSE(std::filesystem::exists(tmp));
  }
  EXPECT_TRUE(std::filesystem::exists(path));  // the destructor of a finished writer keeps the file
  EXPECT_NO_THROW(read_everything(path));
  // a writer that cannot create its temporary file says so and leaves nothing behind
  const std::string nowhere = dir.file("no/such/dir/x.trace");
  try {
    TraceWriter w(nowhere, make_header(1));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), nowhere);
    EXPECT_NE(e.problem().find("cannot create"), std::string::npos) << e.what();
  }
  size_t entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) entries += !entry.is_directory();
  EXPECT_EQ(entries, 1u);  // only tmp.trace
}

TEST(Container, WriterRefusesWhatTheReaderWouldRefuse) {
  TempDir dir;
  const std::string path = dir.file("bad.trace");
  {
    TraceWriter w(path, make_header(2));
    EXPECT_THROW(w.add_frame(make_frame(1, 1), nullptr), Error);  // out of order
    FrameTrace t = make_frame(0, 1);
    t.rows[0].p0[0] = -10 * kFixedOne;  // outside the volume (checked before the stale hash)
    try {
      w.add_frame(t, nullptr);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_NE(e.place().find("frame 0"), std::string::npos) << e.what();
      EXPECT_NE(e.problem().find("outside the volume"), std::string::npos) << e.what();
    }
    FrameTrace h = make_frame(0, 1);
    h.info.set_voxel_hash(h.info.voxel_hash() ^ 1);
    EXPECT_THROW(w.add_frame(h, nullptr), Error);
    w.add_frame(make_frame(0, 1), nullptr);
    EXPECT_THROW(w.finish(), Error);  // header announced 2 frames, 1 added
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  pb::TraceHeader no_dims = make_header(1);
  no_dims.mutable_volume()->clear_dim_y();
  EXPECT_THROW({ TraceWriter w2(path, no_dims); }, Error);
}

TEST(Container, NewerMinorVersionIsRead) {
  TempDir dir;
  const std::string path = write_trace(dir.file("minor.trace"), 2);
  std::string bytes = read_bytes(path);
  put_le(bytes, 10, kFormatMinor + 5, 2);
  put_le(bytes, 12, 0x0001, 4);  // an unknown compatible flag is ignored too
  write_bytes(path, bytes);
  EXPECT_NO_THROW(read_everything(path));
}

TEST(Container, ChunkOrdinalsAndLayoutFollowTheFormat) {
  TempDir dir;
  const std::string path = write_trace(dir.file("layout.trace"), 3);
  TraceReader r(path);
  const std::vector<ChunkLocation>& c = r.chunks();
  ASSERT_EQ(c.size(), 1u + 3u * 4u);
  EXPECT_EQ(c[0].kind, ChunkKind::kHeader);
  EXPECT_EQ(c[0].offset, kFileHeaderBytes);
  const ChunkKind order[4] = {ChunkKind::kFrameInfo, ChunkKind::kSubcube, ChunkKind::kVoxel, ChunkKind::kImage};
  for (size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(c[i].ordinal, i);
    if (i) {
      EXPECT_EQ(c[i].kind, order[(i - 1) % 4]);
      EXPECT_EQ(c[i].frame, (i - 1) / 4);
      EXPECT_EQ(c[i].offset, c[i - 1].offset + kChunkHeaderBytes + c[i - 1].stored_bytes);
    }
  }
  const std::string bytes = read_bytes(path);
  RawTrace raw(bytes);  // the independent parser agrees with the reader
  ASSERT_EQ(raw.chunks.size(), c.size() + 1);
  EXPECT_EQ(raw.chunks.back().kind, uint8_t(ChunkKind::kIndex));
  EXPECT_EQ(raw.serialize(), bytes);  // and re-encodes the file bit for bit
}

TEST(Info, JsonHasFrameCountAndPerStreamBytes) {
  TempDir dir;
  const std::string path = write_trace(dir.file("info.trace"), 3, 6);
  const std::string json = describe_trace(path, true);
  google::protobuf::Struct doc;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(json, &doc).ok()) << json;
  const auto& f = doc.fields();
  ASSERT_TRUE(f.count("frame_count"));
  EXPECT_EQ(f.at("frame_count").kind_case(), google::protobuf::Value::kNumberValue);
  EXPECT_EQ(f.at("frame_count").number_value(), 3);
  uint64_t samples = 0;
  for (uint32_t k = 0; k < 3; ++k) samples += make_frame(k, 6).info.sample_count();
  EXPECT_EQ(f.at("total_samples").number_value(), double(samples));
  EXPECT_EQ(f.at("format_major").number_value(), kFormatMajor);
  EXPECT_EQ(f.at("header").struct_value().fields().at("volume").struct_value().fields().at("spec").string_value(),
            "synthetic:test");
  const auto& chunks = f.at("chunks").list_value().values();
  bool saw_voxel = false;
  TraceReader r(path);
  for (const auto& v : chunks) {
    const auto& c = v.struct_value().fields();
    if (c.at("kind").string_value() != "voxel") continue;
    saw_voxel = true;
    EXPECT_EQ(c.at("chunks").number_value(), 3);
    uint64_t stored = 0;
    for (const ChunkLocation& loc : r.chunks())
      if (loc.kind == ChunkKind::kVoxel) stored += loc.stored_bytes;
    EXPECT_EQ(c.at("stored_bytes").number_value(), double(stored));
    EXPECT_NEAR(c.at("stored_bytes_per_sample").number_value(), double(stored) / double(samples), 1e-5);
  }
  EXPECT_TRUE(saw_voxel);
  // info reads no stream chunk
  EXPECT_EQ(r.counters().chunks_read[size_t(ChunkKind::kVoxel)], 0u);
  (void)summarize_trace(r);
  EXPECT_EQ(r.counters().chunks_read[size_t(ChunkKind::kVoxel)], 0u);
  EXPECT_EQ(r.counters().chunks_read[size_t(ChunkKind::kSubcube)], 0u);
}

TEST(Info, TextNamesFramesStreamsAndRecovery) {
  TempDir dir;
  const std::string path = write_trace(dir.file("text.trace"), 2, 6);
  const std::string text = describe_trace(path, false);
  EXPECT_NE(text.find("frames:     2"), std::string::npos) << text;
  EXPECT_NE(text.find("voxel"), std::string::npos);
  EXPECT_NE(text.find("subcube"), std::string::npos);
  EXPECT_NE(text.find("index:      ok"), std::string::npos);
  std::string bytes = read_bytes(path);
  bytes.resize(bytes.size() - 3);  // footer cut: the info says the index was recovered
  write_bytes(path, bytes);
  const std::string rec = describe_trace(path, false);
  EXPECT_NE(rec.find("recovered 2 frames by forward scan"), std::string::npos) << rec;
  EXPECT_NE(describe_trace(path, true).find("\"index_recovered\": true"), std::string::npos);
}

}  // namespace
}  // namespace volmem::test
