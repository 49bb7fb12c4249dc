// Damaged traces: wrong magic, unknown major, truncation at every byte, one flipped byte in each chunk
// kind, impossible values with valid checksums, randomized mutations, and the CLI error line format.
#include <gtest/gtest.h>

#include <chrono>
#include <cctype>
#include <cstring>

#include "cli_main.h"
#include "synthetic.h"

namespace volmem::test {
namespace {

// Outcome of opening and fully reading a (possibly damaged) trace.
struct Outcome {
  bool ok = false;
  bool recovered = false;
  uint32_t frames = 0;
  std::string note;
  std::string place, problem, file;
};

Outcome try_read(const std::string& path) {
  Outcome o;
  try {
    TraceReader r(path);
    o.recovered = r.index_recovered();
    o.note = r.recovery_note();
    o.frames = r.frame_count();
    for (uint32_t f = 0; f < r.frame_count(); ++f) {
      (void)r.read_frame(f, StreamSelection{true, true});
      if (r.has_image(f)) (void)r.read_image(f);
    }
    o.ok = true;
  } catch (const Error& e) {
    o.place = e.place();
    o.problem = e.problem();
    o.file = e.file();
  }
  return o;
}

// "chunk <k> (frame <f>)" with k and f numbers or "-" (hand-written: std::regex drags in
// -Wmaybe-uninitialized noise from libstdc++ under the sanitizer build).
bool is_chunk_place(const std::string& s) {
  size_t i = 0;
  auto lit = [&](const char* t) {
    const size_t n = std::strlen(t);
    if (s.compare(i, n, t) != 0) return false;
    i += n;
    return true;
  };
  auto number_or_dash = [&] {
    if (i < s.size() && s[i] == '-') return ++i, true;
    const size_t start = i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    return i > start;
  };
  return lit("chunk ") && number_or_dash() && lit(" (frame ") && number_or_dash() && lit(")") && i == s.size();
}

void expect_clear_error(const Outcome& o, const std::string& path, const std::string& context) {
  EXPECT_FALSE(o.ok) << context;
  EXPECT_EQ(o.file, path) << context;
  EXPECT_TRUE(is_chunk_place(o.place)) << context << ": place '" << o.place << "'";
  EXPECT_FALSE(o.problem.empty()) << context;
}

TEST(Corruption, WrongMagicNonTraceAndEmptyFile) {
  TempDir dir;
  const std::string path = write_trace(dir.file("m.trace"), 2);
  std::string bytes = read_bytes(path);
  bytes[1] = 'X';
  write_bytes(path, bytes);
  Outcome o = try_read(path);
  expect_clear_error(o, path, "bad magic");
  EXPECT_EQ(o.place, "chunk 0 (frame -)");
  EXPECT_NE(o.problem.find("bad magic"), std::string::npos);

  const std::string text = dir.file("text.trace");
  write_bytes(text, "not a trace\n");
  o = try_read(text);
  expect_clear_error(o, text, "text file");
  EXPECT_NE(o.problem.find("not a volmem trace"), std::string::npos);

  const std::string empty = dir.file("empty.trace");
  write_bytes(empty, "");
  expect_clear_error(try_read(empty), empty, "empty file");

  try {
    TraceReader r(dir.file("missing.trace"));
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), dir.file("missing.trace"));
    EXPECT_NE(e.problem().find("cannot open"), std::string::npos);
  }
  EXPECT_THROW(TraceReader r(dir.path()), Error);  // a directory
}

TEST(Corruption, UnknownMajorVersionAndIncompatibleFlags) {
  TempDir dir;
  const std::string path = write_trace(dir.file("v.trace"), 2);
  std::string bytes = read_bytes(path);
  std::string major = bytes;
  put_le(major, 8, kFormatMajor + 1, 2);
  write_bytes(path, major);
  Outcome o = try_read(path);
  expect_clear_error(o, path, "major");
  EXPECT_EQ(o.place, "chunk 0 (frame -)");
  EXPECT_NE(o.problem.find("unsupported format major version 2"), std::string::npos) << o.problem;
  std::string flags = bytes;
  put_le(flags, 12, 0x00010000, 4);
  write_bytes(path, flags);
  o = try_read(path);
  expect_clear_error(o, path, "flags");
  EXPECT_NE(o.problem.find("flags"), std::string::npos);
}

// Every cut point of a small trace: a clear error or, once the header chunk is whole, a recovery
// that says so and whose frames decode exactly as written.
TEST(Corruption, TruncationAtEveryByte) {
  TempDir dir;
  const std::string path = write_trace(dir.file("t.trace"), 2, 9);
  const std::string bytes = read_bytes(path);
  TraceReader full(path);
  const std::vector<ChunkLocation> chunks = full.chunks();
  const uint64_t header_end = chunks[0].offset + kChunkHeaderBytes + chunks[0].stored_bytes;
  const std::string cut = dir.file("cut.trace");
  std::vector<FrameTrace> want;
  for (uint32_t f = 0; f < 2; ++f) want.push_back(make_frame(f, 9));
  size_t errors = 0, recoveries = 0;
  for (size_t n = 0; n < bytes.size(); ++n) {
    write_bytes(cut, bytes.substr(0, n));
    std::vector<FrameTrace> got;
    Outcome o;
    try {  // try_read, keeping the decoded frames
      TraceReader r(cut);
      o.recovered = r.index_recovered();
      o.note = r.recovery_note();
      o.frames = r.frame_count();
      for (uint32_t f = 0; f < r.frame_count(); ++f) {
        got.push_back(r.read_frame(f, StreamSelection{true, true}));
        if (r.has_image(f)) (void)r.read_image(f);
      }
      o.ok = true;
    } catch (const Error& e) {
      o.place = e.place();
      o.problem = e.problem();
      o.file = e.file();
    }
    const std::string ctx = "cut at " + std::to_string(n) + " of " + std::to_string(bytes.size());
    if (!o.ok) {
      expect_clear_error(o, cut, ctx);
      ++errors;
      continue;
    }
    ++recoveries;
    EXPECT_GE(n, header_end) << ctx;
    EXPECT_TRUE(o.recovered) << ctx;
    EXPECT_NE(o.note.find("index missing/damaged"), std::string::npos) << ctx;
    EXPECT_NE(o.note.find("recovered " + std::to_string(o.frames) + " frames by forward scan"), std::string::npos) << o.note;
    // a frame is recovered only if all its chunks lie before the cut
    uint32_t complete = 0;
    for (uint32_t f = 0; f < 2; ++f) {
      uint64_t end = 0;
      for (const ChunkLocation& c : chunks)
        if (c.frame == f) end = c.offset + kChunkHeaderBytes + c.stored_bytes;
      if (end <= n) complete = f + 1;
    }
    // at a cut exactly after frame f's last stream chunk the image may be missing or not: frames end
    // at the next FRAME_INFO or a clean end, so the count is complete or one more (image cut off)
    EXPECT_GE(o.frames, complete) << ctx;
    EXPECT_LE(o.frames, complete + 1) << ctx;
    for (uint32_t f = 0; f < got.size(); ++f) {  // the hashes cover every decoded field (cheap under ASan)
      EXPECT_EQ(hash_voxel_stream(got[f]), hash_voxel_stream(want[f])) << ctx;
      EXPECT_EQ(hash_subcube_stream(got[f]), hash_subcube_stream(want[f])) << ctx;
    }
  }
  EXPECT_GT(errors, 0u);
  EXPECT_GT(recoveries, 0u);
  // the full file reads without recovery
  EXPECT_FALSE(try_read(path).recovered);
  // a cut inside the header chunk names chunk 0
  write_bytes(cut, bytes.substr(0, header_end - 1));
  EXPECT_EQ(try_read(cut).place, "chunk 0 (frame -)");
}

TEST(Corruption, CutAtEachChunkBoundaryKeepsWholeFramesOnly) {
  TempDir dir;
  const std::string path = write_trace(dir.file("b.trace"), 3, 10);
  const std::string bytes = read_bytes(path);
  TraceReader full(path);
  const std::string cut = dir.file("cut.trace");
  for (const ChunkLocation& c : full.chunks()) {
    if (c.kind == ChunkKind::kHeader) continue;
    write_bytes(cut, bytes.substr(0, c.offset));  // everything before chunk c
    const Outcome o = try_read(cut);
    // chunk c is FRAME_INFO of frame f: frames 0..f-1 are whole; else frame c.frame is incomplete,
    // except that a missing IMAGE leaves a frame that has everything the header lists
    uint32_t want = c.frame;
    if (c.kind == ChunkKind::kImage) want = c.frame + 1;
    if (want == 0) {
      EXPECT_FALSE(o.ok) << "cut before chunk " << c.ordinal;
      EXPECT_NE(o.problem.find("no complete frame"), std::string::npos) << o.problem;
    } else {
      EXPECT_TRUE(o.ok) << "cut before chunk " << c.ordinal << ": " << o.problem;
      EXPECT_TRUE(o.recovered);
      EXPECT_EQ(o.frames, want) << "cut before chunk " << c.ordinal << ": " << o.note;
      if (want < 3) {
        EXPECT_NE(o.note.find("header announced 3 frames"), std::string::npos) << o.note;
      }
    }
  }
  // cut exactly before the index chunk: all frames, recovered
  write_bytes(cut, bytes.substr(0, full.chunks().back().offset + kChunkHeaderBytes + full.chunks().back().stored_bytes));
  const Outcome o = try_read(cut);
  EXPECT_TRUE(o.ok && o.recovered);
  EXPECT_EQ(o.frames, 3u);
}

// One flipped byte in each chunk kind, at several places within the chunk (its header and payload).
TEST(Corruption, FlippedByteInEachChunkKind) {
  TempDir dir;
  const std::string path = write_trace(dir.file("f.trace"), 3, 11);
  const std::string bytes = read_bytes(path);
  TraceReader full(path);
  const std::string bad = dir.file("flip.trace");
  std::set<uint8_t> kinds_seen;
  for (const ChunkLocation& c : full.chunks()) {
    kinds_seen.insert(uint8_t(c.kind));
    const uint64_t len = kChunkHeaderBytes + c.stored_bytes;
    for (uint64_t at : {uint64_t(0), uint64_t(4), uint64_t(17), uint64_t(kChunkHeaderBytes), len / 2, len - 1}) {
      std::string b = bytes;
      b[c.offset + at] ^= 0x10;
      write_bytes(bad, b);
      const Outcome o = try_read(bad);
      const std::string ctx = std::string(chunk_kind_name(c.kind)) + " chunk " + std::to_string(c.ordinal) + " byte " +
                              std::to_string(at);
      expect_clear_error(o, bad, ctx);
      const std::string want = "chunk " + std::to_string(c.ordinal) + " (frame " +
                               (c.frame == kNoFrame ? std::string("-") : std::to_string(c.frame)) + ")";
      EXPECT_EQ(o.place, want) << ctx << ": " << o.problem;
    }
  }
  EXPECT_EQ(kinds_seen.size(), 5u);  // header, frame info, subcube, voxel, image
  // the index chunk and the footer: detected, recovered by the scan, all frames intact
  const uint64_t index_offset = le(bytes, bytes.size() - kFooterBytes, 8);
  for (uint64_t at : {index_offset, index_offset + 20, index_offset + kChunkHeaderBytes + 1, uint64_t(bytes.size() - 40),
                      uint64_t(bytes.size() - 32), uint64_t(bytes.size() - 20), uint64_t(bytes.size() - 1)}) {
    std::string b = bytes;
    b[at] ^= 0x01;
    write_bytes(bad, b);
    const Outcome o = try_read(bad);
    EXPECT_TRUE(o.ok) << "byte " << at << ": " << o.place << ": " << o.problem;
    EXPECT_TRUE(o.recovered) << "byte " << at;
    EXPECT_EQ(o.frames, 3u);
    EXPECT_NE(o.note.find("recovered 3 frames by forward scan"), std::string::npos) << o.note;
  }
}

TEST(Corruption, DamageInsideAFrameWithoutIndexStopsBeforeIt) {
  TempDir dir;
  const std::string path = write_trace(dir.file("d.trace"), 4, 12);
  std::string bytes = read_bytes(path);
  TraceReader full(path);
  // frame 2's voxel chunk header damaged, and the footer gone
  for (const ChunkLocation& c : full.chunks())
    if (c.frame == 2 && c.kind == ChunkKind::kVoxel) bytes[c.offset + 9] ^= 0xff;
  bytes.resize(bytes.size() - kFooterBytes);
  const std::string bad = dir.file("bad.trace");
  write_bytes(bad, bytes);
  const Outcome o = try_read(bad);
  ASSERT_TRUE(o.ok) << o.problem;
  EXPECT_EQ(o.frames, 2u);
  EXPECT_NE(o.note.find("damage at byte"), std::string::npos) << o.note;
  // resynchronised on the chunk magic: frame 2's image and frame 3's four chunks were intact
  EXPECT_NE(o.note.find("5 intact chunks after it not used"), std::string::npos) << o.note;
}

// Impossible values written with valid checksums (RawTrace rewrites the chunks).
class ImpossibleValues : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = write_trace(dir_.file("ok.trace"), 3, 13);
    raw_ = std::make_unique<RawTrace>(read_bytes(path_));
  }
  // Writes the rewritten trace and returns its outcome.
  Outcome rewrite(const RawTrace& raw, bool keep_index = false) {
    const std::string p = dir_.file("bad.trace");
    write_bytes(p, raw.serialize(keep_index));
    bad_ = p;
    return try_read(p);
  }
  uint32_t ordinal(ChunkKind k, uint32_t f) { return raw_->chunks[raw_->find(k, f)].ordinal; }
  std::string place(ChunkKind k, uint32_t f) {
    return "chunk " + std::to_string(ordinal(k, f)) + " (frame " + (f == kNoFrame ? "-" : std::to_string(f)) + ")";
  }
  TempDir dir_;
  std::string path_, bad_;
  std::unique_ptr<RawTrace> raw_;
};

TEST_F(ImpossibleValues, UnchangedRewriteReads) { EXPECT_TRUE(rewrite(*raw_).ok); }

TEST_F(ImpossibleValues, FrameCountMismatchHeaderVsIndex) {
  RawTrace r = *raw_;
  auto h = r.get<pb::TraceHeader>(0);
  h.set_frame_count(5);
  r.set(0, h);
  const Outcome o = rewrite(r);
  expect_clear_error(o, bad_, "header frame count");
  EXPECT_EQ(o.place, place(ChunkKind::kIndex, kNoFrame));
  EXPECT_NE(o.problem.find("frame count mismatch"), std::string::npos) << o.problem;

  RawTrace s = *raw_;
  auto idx = s.get<pb::TraceIndex>(s.chunks.size() - 1);
  idx.set_frame_count(2);
  s.set(s.chunks.size() - 1, idx);
  const Outcome p = rewrite(s, true);
  expect_clear_error(p, bad_, "index frame count");
  EXPECT_NE(p.problem.find("frame count mismatch"), std::string::npos) << p.problem;
}

TEST_F(ImpossibleValues, SubcubeIdOutOfRange) {
  RawTrace r = *raw_;
  const size_t i = r.find(ChunkKind::kSubcube, 1);
  auto s = r.get<pb::SubcubeStream>(i);
  s.set_touch_id(0, s.touch_id(0) + 1000000);
  r.set(i, s);
  const Outcome o = rewrite(r);
  expect_clear_error(o, bad_, "id");
  EXPECT_EQ(o.place, place(ChunkKind::kSubcube, 1));
  EXPECT_NE(o.problem.find("sub-cube id"), std::string::npos) << o.problem;
  EXPECT_NE(o.problem.find("out of range"), std::string::npos) << o.problem;
}

TEST_F(ImpossibleValues, SampleOutsideTheVolume) {
  for (int axis = 0; axis < 3; ++axis) {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kVoxel, 2);
    auto s = r.get<pb::VoxelStream>(i);
    auto* col = axis == 0 ? s.mutable_p0_x() : axis == 1 ? s.mutable_p0_y() : s.mutable_p0_z();
    col->Set(0, col->Get(0) + int64_t(kDims[axis]) * kFixedOne);  // row 0 beyond the far face
    r.set(i, s);
    const Outcome o = rewrite(r);
    expect_clear_error(o, bad_, "outside");
    EXPECT_EQ(o.place, place(ChunkKind::kVoxel, 2));
    EXPECT_NE(o.problem.find("sample outside the volume (axis " + std::string(1, "xyz"[axis]) + ")"), std::string::npos)
        << o.problem;
  }
  // the last sample of a run reaching past the edge (the run endpoint check, not only p0)
  RawTrace r = *raw_;
  const size_t i = r.find(ChunkKind::kVoxel, 0);
  auto s = r.get<pb::VoxelStream>(i);
  s.set_step_x(0, s.step_x(0) + 2 * kFixedOne);  // all rows: ~3 voxels per column
  r.set(i, s);
  const Outcome o = rewrite(r);
  EXPECT_NE(o.problem.find("sample outside the volume (axis x)"), std::string::npos) << o.problem;
}

TEST_F(ImpossibleValues, HashMismatch) {
  RawTrace r = *raw_;
  const size_t i = r.find(ChunkKind::kFrameInfo, 1);
  auto info = r.get<pb::FrameInfo>(i);
  info.set_voxel_hash(info.voxel_hash() + 1);
  r.set(i, info);
  const Outcome o = rewrite(r);
  expect_clear_error(o, bad_, "voxel hash");
  EXPECT_EQ(o.place, place(ChunkKind::kVoxel, 1));
  EXPECT_NE(o.problem.find("voxel stream hash mismatch"), std::string::npos) << o.problem;
  // a sub-cube-only read does not hash (nor read) the voxel stream, so it succeeds
  TraceReader reader(bad_);
  EXPECT_NO_THROW((void)reader.read_frame(1, StreamSelection{true, false}));

  RawTrace q = *raw_;
  const size_t k = q.find(ChunkKind::kSubcube, 2);
  auto s = q.get<pb::SubcubeStream>(k);
  // swap the ids of the first two touches (both still in range, ordinals untouched): re-delta them
  const int64_t id0 = s.touch_id(0), id1 = id0 + s.touch_id(1), id2 = id1 + s.touch_id(2);
  s.set_touch_id(0, id1);
  s.set_touch_id(1, id0 - id1);
  s.set_touch_id(2, id2 - id0);
  q.set(k, s);
  const Outcome p = rewrite(q);
  EXPECT_EQ(p.place, place(ChunkKind::kSubcube, 2));
  EXPECT_NE(p.problem.find("sub-cube stream hash mismatch"), std::string::npos) << p.problem;
}

TEST_F(ImpossibleValues, CountsInconsistent) {
  {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kFrameInfo, 0);
    auto info = r.get<pb::FrameInfo>(i);
    info.set_sample_count(info.sample_count() + 1);
    r.set(i, info);
    const Outcome o = rewrite(r);
    expect_clear_error(o, bad_, "sample count");
    EXPECT_NE(o.problem.find("frame info says"), std::string::npos) << o.problem;
  }
  {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kSubcube, 0);
    auto s = r.get<pb::SubcubeStream>(i);
    s.set_row_samples(1, s.row_samples(1) + 1);  // disagrees with the voxel runs
    r.set(i, s);
    const Outcome o = rewrite(r);
    expect_clear_error(o, bad_, "row samples");
    EXPECT_EQ(o.place, place(ChunkKind::kVoxel, 0));
    EXPECT_NE(o.problem.find("row 1"), std::string::npos) << o.problem;
  }
  {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kSubcube, 0);
    auto s = r.get<pb::SubcubeStream>(i);
    s.set_row_touches(0, s.row_touches(0) + 3);  // more touches claimed than stored
    r.set(i, s);
    const Outcome o = rewrite(r);
    EXPECT_NE(o.problem.find("touches are stored"), std::string::npos) << o.problem;
  }
  {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kVoxel, 1);
    auto s = r.get<pb::VoxelStream>(i);
    s.set_run_length(0, 0);
    r.set(i, s);
    const Outcome o = rewrite(r);
    expect_clear_error(o, bad_, "empty run");
    EXPECT_EQ(o.place, place(ChunkKind::kVoxel, 1));
  }
  {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kImage, 1);
    auto img = r.get<pb::ImageData>(i);
    img.set_width(img.width() + 1);
    r.set(i, img);
    const Outcome o = rewrite(r);
    EXPECT_EQ(o.place, place(ChunkKind::kImage, 1));
    EXPECT_NE(o.problem.find("image byte count"), std::string::npos) << o.problem;
  }
  {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kVoxel, 2);
    auto s = r.get<pb::VoxelStream>(i);
    s.set_frac_bits(12);
    r.set(i, s);
    const Outcome o = rewrite(r);
    EXPECT_NE(o.problem.find("fraction bits"), std::string::npos) << o.problem;
  }
}

// A 32-bit field stored as a longer varint (a protobuf reader would truncate it): the frame number
// 2^32 + 1 appended to frame 1's stream (the last value of a field wins) would truncate to a matching
// 1 and read as a valid frame; the reader refuses it instead.
TEST_F(ImpossibleValues, OversizedThirtyTwoBitValue) {
  for (ChunkKind kind : {ChunkKind::kSubcube, ChunkKind::kVoxel}) {
    RawTrace r = *raw_;
    const size_t i = r.find(kind, 1);
    r.chunks[i].raw += std::string("\x08\x81\x80\x80\x80\x10", 6);  // field 1, varint 2^32 + 1
    const Outcome o = rewrite(r);
    expect_clear_error(o, bad_, chunk_kind_name(kind));
    EXPECT_EQ(o.place, place(kind, 1));
    EXPECT_NE(o.problem.find("frame number 4294967297 does not fit 32 bits"), std::string::npos) << o.problem;
  }
}

// A malformed segment cut in FRAME_INFO: the partial read of the analytic level (only the summary it
// uses parsed, TraceReader::read_frame_info(frame, with_summary, segment_rows)) refuses what the full
// parse refuses, whichever cut it keeps.
TEST_F(ImpossibleValues, MalformedSegmentCutIsRefusedByThePartialRead) {
  const std::string cuts[] = {std::string("\x52\x03\x08\x05\xff", 5),               // a cut-off tag inside
                              std::string("\x52\x82\x80\x80\x80\x10\x08\x05", 8)};  // length 2^32 + 2
  for (const std::string& cut : cuts) {
    RawTrace r = *raw_;
    const size_t i = r.find(ChunkKind::kFrameInfo, 1);
    r.chunks[i].raw += cut;
    write_bytes(dir_.file("cut.trace"), r.serialize());
    TraceReader reader(dir_.file("cut.trace"));
    EXPECT_THROW((void)reader.read_frame_info(1), Error);
    for (const uint32_t rows : {0u, 5u}) {
      try {
        (void)reader.read_frame_info(1, true, rows);
        ADD_FAILURE() << "segment_rows " << rows << ": the malformed cut was accepted";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("not a valid frame_info message"), std::string::npos) << e.what();
      }
    }
    EXPECT_NO_THROW((void)reader.read_frame_info(0, true, 0));  // the other frames are intact
  }
}

// Thousands of random mutations (bit flips, byte overwrites, truncations, insertions, deletions) of
// small traces, plus mutations of chunk payloads re-sealed with valid checksums so the decoders and
// validators see hostile data too. The reader must throw volmem::Error or succeed; anything else
// (another exception, a crash, a sanitizer report) fails.
TEST(Corruption, RandomizedMutationsNeverCrash) {
  TempDir dir;
  const std::string a = read_bytes(write_trace(dir.file("a.trace"), 2, 21));
  const std::string b = read_bytes(write_trace(dir.file("b.trace"), 3, 22, false));
  const RawTrace raw_a(a);
  const std::string m = dir.file("mut.trace");
  std::mt19937_64 rng(12345);
  size_t errors = 0, successes = 0, recovered = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int iter = 0; iter < 3000; ++iter) {
    std::string bytes = (iter % 2) ? a : b;
    const int op = int(rng() % 6);
    const int count = 1 + int(rng() % 3);
    for (int k = 0; k < count; ++k) {
      const size_t at = size_t(rng() % bytes.size());
      switch (op) {
        case 0: bytes[at] = char(uint8_t(bytes[at]) ^ uint8_t(1u << (rng() % 8))); break;
        case 1: bytes[at] = char(rng()); break;
        case 2: bytes.resize(at); break;
        case 3: bytes.insert(at, std::string(1 + rng() % 40, char(rng()))); break;
        case 4: bytes.erase(at, 1 + rng() % 60); break;
        default: {  // structured: mutate a decompressed payload, re-seal it
          RawTrace r = raw_a;
          const size_t c = size_t(rng() % r.chunks.size());
          std::string& p = r.chunks[c].raw;
          if (!p.empty()) {
            const size_t pos = size_t(rng() % p.size());
            if (rng() % 2) p[pos] = char(rng());
            else p.insert(pos, 1, char(rng() % 256));
          }
          bytes = r.serialize(rng() % 2 == 0);
          k = count;
        }
      }
      if (bytes.empty()) break;
    }
    write_bytes(m, bytes);
    try {
      TraceReader r(m);
      recovered += r.index_recovered();
      for (uint32_t f = 0; f < r.frame_count(); ++f) {
        try {
          (void)r.read_frame(f, StreamSelection{rng() % 2 == 0, true});
          if (r.has_image(f)) (void)r.read_image(f);
        } catch (const Error& e) {
          EXPECT_TRUE(is_chunk_place(e.place())) << e.what();
          ++errors;
        }
      }
      ++successes;
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), m);
      EXPECT_TRUE(is_chunk_place(e.place())) << e.what();
      ++errors;
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  RecordProperty("seconds", std::to_string(secs));
  EXPECT_GT(errors, 800u);
  EXPECT_GT(successes, 100u);
  EXPECT_GT(recovered, 50u);
}

// The CLI line: "error: <file>: chunk <k> (frame <f>): <problem>", exit status 2.
TEST(Corruption, CliPrintsOneErrorLineAndExits2) {
  TempDir dir;
  const std::string path = write_trace(dir.file("cli.trace"), 2, 30);
  std::string bytes = read_bytes(path);
  TraceReader full(path);
  const ChunkLocation voxel1 = full.chunks()[7];
  ASSERT_EQ(voxel1.kind, ChunkKind::kVoxel);
  bytes[voxel1.offset + kChunkHeaderBytes + 2] ^= 0x40;
  write_bytes(path, bytes);
  CLI::App app("test");
  const char* argv[] = {"test"};
  ::testing::internal::CaptureStderr();
  const int rc = run_cli(app, 1, const_cast<char**>(argv), [&] {
    read_everything(path);
    return 0;
  });
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(rc, 2);
  EXPECT_EQ(err, "error: " + path + ": chunk 7 (frame 1): payload checksum mismatch\n");
  const std::string prefix = "error: " + path + ": ";
  ASSERT_EQ(err.compare(0, prefix.size(), prefix), 0);
  const size_t colon = err.find("): ", prefix.size());
  ASSERT_NE(colon, std::string::npos);
  EXPECT_TRUE(is_chunk_place(err.substr(prefix.size(), colon + 1 - prefix.size())));
  EXPECT_EQ(err.find('\n'), err.size() - 1);  // one line
}

}  // namespace
}  // namespace volmem::test
