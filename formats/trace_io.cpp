// The trace container (FORMAT.md): file header, checksummed zstd chunks, trailing index and footer;
// the columnar stream codecs (FrameTrace <-> SubcubeStream / VoxelStream); frame validation; and the
// forward-scan recovery used when the index or footer is missing or damaged.
#include "trace_io.h"
#include "output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>
#include <zstd.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <limits>
#include <optional>

#include "status.h"

namespace volmem {

const char* chunk_kind_name(ChunkKind k) {
  switch (k) {
    case ChunkKind::kHeader: return "header";
    case ChunkKind::kFrameInfo: return "frame_info";
    case ChunkKind::kSubcube: return "subcube";
    case ChunkKind::kVoxel: return "voxel";
    case ChunkKind::kImage: return "image";
    case ChunkKind::kIndex: return "index";
  }
  return "unknown";
}

namespace {

// ---------------------------------------------------------------------------------------------
// Byte layout (FORMAT.md §File header, §Chunk header, §Footer). All integers little-endian.

constexpr unsigned char kFileMagic[8] = {0x89, 'V', 'M', 'T', '\r', '\n', 0x1a, '\n'};
constexpr unsigned char kChunkMagic[4] = {'V', 'M', 'C', 'K'};
constexpr unsigned char kFooterMagic[8] = {0x89, 'V', 'M', 'T', 'E', 'N', 'D', '\n'};
constexpr uint8_t kCodecZstd = 1;
constexpr uint32_t kIncompatibleFlagsMask = 0xffff0000u;  // unknown bits here: refuse the file
// Protobuf refuses messages of 2 GiB and more, so no chunk payload can be larger.
constexpr uint64_t kMaxRawBytes = (uint64_t{1} << 31) - 1;
constexpr int kZstdLevel = 3;

void put_le(unsigned char* p, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}
uint64_t get_le(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= uint64_t(p[i]) << (8 * i);
  return v;
}

struct ChunkHeader {
  uint8_t kind = 0;
  uint8_t codec = 0;
  uint16_t reserved = 0;
  uint32_t ordinal = 0;
  uint32_t frame = kNoFrame;
  uint64_t stored = 0;
  uint64_t raw = 0;
  uint64_t payload_hash = 0;
};

void encode_chunk_header(const ChunkHeader& h, unsigned char* out) {
  std::memcpy(out, kChunkMagic, 4);
  out[4] = h.kind;
  out[5] = h.codec;
  put_le(out + 6, h.reserved, 2);
  put_le(out + 8, h.ordinal, 4);
  put_le(out + 12, h.frame, 4);
  put_le(out + 16, h.stored, 8);
  put_le(out + 24, h.raw, 8);
  put_le(out + 32, h.payload_hash, 8);
  put_le(out + 40, XXH3_64bits(out, 40), 8);
}

// Why a chunk header is not acceptable (nullptr: it is).
const char* decode_chunk_header(const unsigned char* in, ChunkHeader* h) {
  if (std::memcmp(in, kChunkMagic, 4) != 0) return "no chunk magic (not at a chunk boundary)";
  if (get_le(in + 40, 8) != XXH3_64bits(in, 40)) return "chunk header checksum mismatch";
  h->kind = in[4];
  h->codec = in[5];
  h->reserved = static_cast<uint16_t>(get_le(in + 6, 2));
  h->ordinal = static_cast<uint32_t>(get_le(in + 8, 4));
  h->frame = static_cast<uint32_t>(get_le(in + 12, 4));
  h->stored = get_le(in + 16, 8);
  h->raw = get_le(in + 24, 8);
  h->payload_hash = get_le(in + 32, 8);
  if (h->kind < uint8_t(ChunkKind::kHeader) || h->kind > uint8_t(ChunkKind::kIndex)) return "unknown chunk kind";
  if (h->codec != kCodecZstd) return "unknown compression codec";
  if (h->raw > kMaxRawBytes) return "chunk raw length too large";
  return nullptr;
}

std::string frame_text(uint32_t frame) { return frame == kNoFrame ? "-" : std::to_string(frame); }

std::string chunk_place(std::optional<uint32_t> ordinal, uint32_t frame) {
  return "chunk " + (ordinal ? std::to_string(*ordinal) : std::string("-")) + " (frame " + frame_text(frame) + ")";
}

std::string hex64(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// Thread-local zstd decompression context: read_frame may run on several threads at once.
ZSTD_DCtx* thread_dctx() {
  struct Holder {
    ZSTD_DCtx* ctx = ZSTD_createDCtx();
    ~Holder() { ZSTD_freeDCtx(ctx); }
  };
  thread_local Holder holder;
  if (!holder.ctx) throw std::bad_alloc();
  return holder.ctx;
}

// A growable byte buffer that keeps its memory and never zero-fills: chunks are read, decompressed
// and compressed into buffers reused from frame to frame, so a long replay does not pay page faults
// and memsets for every frame's tens of megabytes.
struct Buffer {
  std::unique_ptr<char[]> bytes;
  size_t capacity = 0;
  char* get(size_t n) {
    if (n > capacity) {
      bytes.reset(new char[n]);
      capacity = n;
    }
    return bytes.get();
  }
};
struct Bytes {
  const char* data = nullptr;
  size_t size = 0;
};

// ---------------------------------------------------------------------------------------------
// Stream codecs (FORMAT.md §Sub-cube stream, §Voxel stream). Arithmetic on deltas wraps in uint64 so
// that arbitrary (damaged or hostile) values never hit signed-overflow UB.

inline int64_t wrap_sub(int64_t a, int64_t b) { return static_cast<int64_t>(uint64_t(a) - uint64_t(b)); }
inline int64_t wrap_add(int64_t a, int64_t b) { return static_cast<int64_t>(uint64_t(a) + uint64_t(b)); }
inline uint32_t zigzag32(int64_t d) {  // d fits int32 for v (v < 2^31 is checked before)
  const int32_t x = static_cast<int32_t>(d);
  return (uint32_t(x) << 1) ^ uint32_t(x >> 31);
}
inline int64_t unzigzag32(uint32_t z) { return int64_t(z >> 1) ^ -int64_t(z & 1); }

// Problem found while decoding or validating; the caller turns it into a volmem::Error at its chunk.
struct StreamProblem {
  ChunkKind where;
  std::string what;
};
[[noreturn]] void problem(ChunkKind where, std::string what) { throw StreamProblem{where, std::move(what)}; }

template <class T>
std::string num(T v) { return std::to_string(v); }

// The two stream messages are the bulk of a trace (tens of millions of values per frame), so they are
// encoded and decoded directly in protobuf wire format, column by column, straight between the
// FrameTrace arrays and the chunk bytes: no intermediate RepeatedField (which would double the memory
// touched and regrow while parsing). The bytes are ordinary protobuf: SubcubeStream / VoxelStream of
// trace.proto, packed fields in field-number order, readable by any protobuf library. The decoder
// also accepts unpacked repeated fields and skips unknown fields, as protobuf requires.
namespace wire {

constexpr int kVarint = 0, kFixed64 = 1, kLengthDelimited = 2, kFixed32 = 5;

inline void put_varint(std::string& out, uint64_t v) {
  char buf[10];
  int n = 0;
  while (v >= 0x80) {
    buf[n++] = char(uint8_t(v) | 0x80);
    v >>= 7;
  }
  buf[n++] = char(uint8_t(v));
  out.append(buf, size_t(n));
}
inline uint64_t zigzag64(int64_t v) { return (uint64_t(v) << 1) ^ uint64_t(v >> 63); }
inline int64_t unzigzag64(uint64_t z) { return int64_t(z >> 1) ^ -int64_t(z & 1); }

// Builds one message: scalar fields and packed columns, each column assembled in `scratch` first so
// its length prefix can be written.
class Encoder {
 public:
  explicit Encoder(std::string& out) : out_(out) { out_.clear(); }
  void scalar(int field, uint64_t v) {
    put_varint(out_, uint64_t(field) << 3 | kVarint);
    put_varint(out_, v);
  }
  // Starts a packed column; values go to scratch() until end_column().
  std::string& begin_column() {
    scratch_.clear();
    return scratch_;
  }
  void end_column(int field) {
    if (scratch_.empty()) return;  // an empty repeated field is absent on the wire
    put_varint(out_, uint64_t(field) << 3 | kLengthDelimited);
    put_varint(out_, scratch_.size());
    out_ += scratch_;
  }

 private:
  std::string& out_;
  std::string scratch_;
};

// Byte ranges holding a column's varints (one per packed occurrence or unpacked value, in order).
struct Column {
  std::vector<std::pair<const uint8_t*, const uint8_t*>> parts;
  uint64_t count = 0;  // number of varints
};

// Iterates the varints of a column; the column was checked well-formed by Message::parse.
class ColumnReader {
 public:
  explicit ColumnReader(const Column& c) : c_(c) { next_part(); }
  uint64_t next() {
    while (p_ == end_) {
      ++part_;
      next_part();
    }
    uint64_t v = 0;
    int shift = 0;
    uint8_t b;
    do {
      b = *p_++;
      if (shift < 64) v |= uint64_t(b & 0x7f) << shift;
      shift += 7;
    } while (b & 0x80);
    return v;
  }

 private:
  void next_part() {
    if (part_ < c_.parts.size()) {
      p_ = c_.parts[part_].first;
      end_ = c_.parts[part_].second;
    } else {
      p_ = end_ = nullptr;
    }
  }
  const Column& c_;
  size_t part_ = 0;
  const uint8_t* p_ = nullptr;
  const uint8_t* end_ = nullptr;
};

// One parsed message: scalar fields 1..2 and repeated varint columns 3..kMaxField.
struct Message {
  static constexpr int kMaxField = 13;
  uint64_t scalar[3] = {0, 0, 0};
  Column column[kMaxField + 1];

  // Problems are reported as StreamProblem(kind, ...) by the caller's wrapper.
  const char* parse(const uint8_t* p, const uint8_t* end) {
    while (p < end) {
      uint64_t tag;
      if (!read_varint(p, end, &tag)) return "malformed field tag";
      const uint64_t field = tag >> 3;
      const int type = int(tag & 7);
      if (field == 0) return "malformed field tag";
      if (type == kVarint) {
        const uint8_t* start = p;
        uint64_t v;
        if (!read_varint(p, end, &v)) return "malformed varint";
        if (field <= 2) scalar[field] = v;
        else if (field <= kMaxField) add(field, start, p, 1);
      } else if (type == kLengthDelimited) {
        uint64_t len;
        if (!read_varint(p, end, &len) || len > uint64_t(end - p)) return "malformed length";
        if (field >= 3 && field <= kMaxField) {
          // a packed run of varints: count them, and make sure the last one ends inside
          uint64_t n = 0;
          for (const uint8_t* q = p; q < p + len; ++q) n += (*q & 0x80) == 0;
          if (len && (p[len - 1] & 0x80)) return "malformed packed field";
          add(field, p, p + len, n);
        }
        p += len;
      } else if (type == kFixed64) {
        if (end - p < 8) return "truncated fixed64 field";
        p += 8;
      } else if (type == kFixed32) {
        if (end - p < 4) return "truncated fixed32 field";
        p += 4;
      } else {
        return "unsupported wire type";
      }
    }
    return nullptr;
  }

 private:
  static bool read_varint(const uint8_t*& p, const uint8_t* end, uint64_t* v) {
    uint64_t r = 0;
    for (int shift = 0; shift < 70 && p < end; shift += 7) {
      const uint8_t b = *p++;
      if (shift < 64) r |= uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) {
        *v = r;
        return true;
      }
    }
    return false;
  }
  void add(uint64_t field, const uint8_t* b, const uint8_t* e, uint64_t n) {
    if (n == 0) return;
    column[field].parts.emplace_back(b, e);
    column[field].count += n;
  }
};

}  // namespace wire

// Field numbers of trace.proto.
namespace sf {  // SubcubeStream
constexpr int kFrame = 1, kEdge = 2, kRowSlice = 3, kRowV = 4, kRowSamples = 5, kRowTouches = 6, kTouchId = 7,
              kTouchOrdinal = 8;
}
namespace vf {  // VoxelStream
constexpr int kFrame = 1, kFracBits = 2, kP0 = 3, kStep = 6, kRowRuns = 9, kRunSkip = 10, kRunLength = 11,
              kRowSlice = 12, kRowV = 13;
}

// Row slice/v columns shared by both streams.
void encode_row_order(const FrameTrace& t, wire::Encoder& e, int slice_field, int v_field, ChunkKind kind) {
  std::string& slices = e.begin_column();
  uint32_t prev_slice = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (r.slice < prev_slice) problem(kind, "row " + num(i) + ": slice decreases (rows must be in render order)");
    wire::put_varint(slices, r.slice - prev_slice);
    prev_slice = r.slice;
  }
  e.end_column(slice_field);
  std::string& vs = e.begin_column();
  prev_slice = 0;
  int64_t prev_v = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (r.v > uint32_t(std::numeric_limits<int32_t>::max())) problem(kind, "row " + num(i) + ": v out of range");
    if (r.slice != prev_slice) prev_v = 0;
    wire::put_varint(vs, zigzag32(int64_t(r.v) - prev_v));
    prev_slice = r.slice;
    prev_v = r.v;
  }
  e.end_column(v_field);
}

void decode_row_order(const wire::Column& slice_col, const wire::Column& v_col, std::vector<RowRecord>& rows,
                      bool compare, ChunkKind kind) {
  wire::ColumnReader slices(slice_col), vs(v_col);
  uint64_t slice = 0;
  int64_t v = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const uint64_t next_slice = slice + uint32_t(slices.next());
    if (next_slice > std::numeric_limits<uint32_t>::max()) problem(kind, "row " + num(i) + ": slice out of range");
    if (next_slice != slice) v = 0;
    slice = next_slice;
    v += unzigzag32(uint32_t(vs.next()));
    if (v < 0 || v > int64_t(std::numeric_limits<uint32_t>::max())) problem(kind, "row " + num(i) + ": v out of range");
    if (compare) {
      if (rows[i].slice != slice || rows[i].v != uint32_t(v))
        problem(kind, "row " + num(i) + ": slice/scanline disagree with the sub-cube stream");
    } else {
      rows[i].slice = uint32_t(slice);
      rows[i].v = uint32_t(v);
    }
  }
}

void encode_subcubes(const FrameTrace& t, std::string& out) {
  wire::Encoder e(out);
  e.scalar(sf::kFrame, t.info.frame());
  e.scalar(sf::kEdge, t.subcube_edge);
  encode_row_order(t, e, sf::kRowSlice, sf::kRowV, ChunkKind::kSubcube);
  std::string* c = &e.begin_column();
  for (const RowRecord& r : t.rows) wire::put_varint(*c, r.sample_count);
  e.end_column(sf::kRowSamples);
  c = &e.begin_column();
  for (const RowRecord& r : t.rows) wire::put_varint(*c, r.touch_count);
  e.end_column(sf::kRowTouches);
  c = &e.begin_column();
  uint64_t prev_id = 0;
  for (const RowRecord& r : t.rows)
    for (uint32_t k = 0; k < r.touch_count; ++k) {
      const uint64_t id = t.touches[r.touch_begin + k].id;
      wire::put_varint(*c, wire::zigzag64(int64_t(id - prev_id)));
      prev_id = id;
    }
  e.end_column(sf::kTouchId);
  c = &e.begin_column();
  for (const RowRecord& r : t.rows) {
    uint32_t prev = 0;
    for (uint32_t k = 0; k < r.touch_count; ++k) {
      const uint32_t ordinal = t.touches[r.touch_begin + k].ordinal;
      wire::put_varint(*c, ordinal - prev);  // validated non-decreasing before encoding
      prev = ordinal;
    }
  }
  e.end_column(sf::kTouchOrdinal);
}

// Decodes the stream's frame number into *frame and the rows/touches into t.
void decode_subcubes(Bytes bytes, FrameTrace& t, uint32_t* frame) {
  constexpr ChunkKind K = ChunkKind::kSubcube;
  wire::Message m;
  const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes.data);
  if (const char* why = m.parse(p, p + bytes.size)) problem(K, std::string("payload is not a valid sub-cube stream: ") + why);
  *frame = uint32_t(m.scalar[sf::kFrame]);
  const uint64_t rows = m.column[sf::kRowSlice].count;
  if (m.column[sf::kRowV].count != rows || m.column[sf::kRowSamples].count != rows ||
      m.column[sf::kRowTouches].count != rows)
    problem(K, "row columns have different lengths");
  const uint64_t touches = m.column[sf::kTouchId].count;
  if (m.column[sf::kTouchOrdinal].count != touches) problem(K, "touch columns have different lengths");
  if (rows > std::numeric_limits<uint32_t>::max() || touches > std::numeric_limits<uint32_t>::max())
    problem(K, "too many rows or touches");
  t.subcube_edge = uint32_t(m.scalar[sf::kEdge]);
  t.rows.assign(size_t(rows), RowRecord{});
  decode_row_order(m.column[sf::kRowSlice], m.column[sf::kRowV], t.rows, false, K);
  wire::ColumnReader samples(m.column[sf::kRowSamples]), counts(m.column[sf::kRowTouches]);
  uint64_t touch_total = 0;
  for (RowRecord& r : t.rows) {
    r.sample_count = uint32_t(samples.next());
    r.touch_begin = uint32_t(touch_total);
    r.touch_count = uint32_t(counts.next());
    touch_total += r.touch_count;
  }
  if (touch_total != touches)
    problem(K, "row touch counts sum to " + num(touch_total) + " but " + num(touches) + " touches are stored");
  t.touches.resize(size_t(touches));
  wire::ColumnReader ids(m.column[sf::kTouchId]), ordinals(m.column[sf::kTouchOrdinal]);
  uint64_t id = 0;
  SubcubeTouch* out = t.touches.data();
  for (size_t i = 0; i < t.rows.size(); ++i) {
    uint64_t ordinal = 0;
    for (uint32_t k = 0; k < t.rows[i].touch_count; ++k, ++out) {
      id += uint64_t(wire::unzigzag64(ids.next()));
      ordinal += uint32_t(ordinals.next());
      if (ordinal > std::numeric_limits<uint32_t>::max()) problem(K, "row " + num(i) + ": touch ordinal out of range");
      *out = SubcubeTouch{id, uint32_t(ordinal)};
    }
  }
  t.has_subcubes = true;
}

// p0 prediction: linear from the two previous rows of the same slice (FORMAT.md §Voxel stream).
inline int64_t predict_p0(const std::vector<RowRecord>& rows, size_t i, int axis) {
  if (i == 0) return 0;
  const RowRecord& a = rows[i - 1];
  if (a.slice != rows[i].slice || i < 2 || rows[i - 2].slice != rows[i].slice) return a.p0[axis];
  return wrap_sub(wrap_add(a.p0[axis], a.p0[axis]), rows[i - 2].p0[axis]);
}

void encode_voxels(const FrameTrace& t, std::string& out) {
  wire::Encoder e(out);
  e.scalar(vf::kFrame, t.info.frame());
  e.scalar(vf::kFracBits, kFracBits);
  for (int a = 0; a < 3; ++a) {
    std::string& c = e.begin_column();
    for (size_t i = 0; i < t.rows.size(); ++i)
      wire::put_varint(c, wire::zigzag64(wrap_sub(t.rows[i].p0[a], predict_p0(t.rows, i, a))));
    e.end_column(vf::kP0 + a);
  }
  for (int a = 0; a < 3; ++a) {
    std::string& c = e.begin_column();
    for (size_t i = 0; i < t.rows.size(); ++i)
      wire::put_varint(c, wire::zigzag64(wrap_sub(t.rows[i].step[a], i ? t.rows[i - 1].step[a] : 0)));
    e.end_column(vf::kStep + a);
  }
  std::string* c = &e.begin_column();
  for (const RowRecord& r : t.rows) wire::put_varint(*c, r.run_count);
  e.end_column(vf::kRowRuns);
  c = &e.begin_column();
  for (const RowRecord& r : t.rows) {
    uint32_t prev_end = 0;
    for (uint32_t k = 0; k < r.run_count; ++k) {
      const ColumnRun& run = t.runs[r.run_begin + k];
      wire::put_varint(*c, run.begin - prev_end);  // validated sorted before encoding
      prev_end = run.begin + run.length;
    }
  }
  e.end_column(vf::kRunSkip);
  c = &e.begin_column();
  for (const RowRecord& r : t.rows)
    for (uint32_t k = 0; k < r.run_count; ++k) wire::put_varint(*c, t.runs[r.run_begin + k].length);
  e.end_column(vf::kRunLength);
  encode_row_order(t, e, vf::kRowSlice, vf::kRowV, ChunkKind::kVoxel);
}

// Decodes into t. If t already holds rows (from the sub-cube stream), row order and sample counts
// must agree with them.
void decode_voxels(Bytes bytes, FrameTrace& t, bool rows_known, uint32_t* frame) {
  constexpr ChunkKind K = ChunkKind::kVoxel;
  wire::Message m;
  const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes.data);
  if (const char* why = m.parse(p, p + bytes.size)) problem(K, std::string("payload is not a valid voxel stream: ") + why);
  *frame = uint32_t(m.scalar[vf::kFrame]);
  if (m.scalar[vf::kFracBits] != uint64_t(kFracBits))
    problem(K, "unsupported fixed-point fraction bits " + num(m.scalar[vf::kFracBits]) + " (reader supports " +
                   num(kFracBits) + ")");
  const uint64_t rows = m.column[vf::kRowRuns].count;
  for (int f : {vf::kP0, vf::kP0 + 1, vf::kP0 + 2, vf::kStep, vf::kStep + 1, vf::kStep + 2, vf::kRowSlice, vf::kRowV})
    if (m.column[f].count != rows) problem(K, "row columns have different lengths");
  const uint64_t runs = m.column[vf::kRunSkip].count;
  if (m.column[vf::kRunLength].count != runs) problem(K, "run columns have different lengths");
  if (rows > std::numeric_limits<uint32_t>::max() || runs > std::numeric_limits<uint32_t>::max())
    problem(K, "too many rows or runs");
  if (rows_known) {
    if (t.rows.size() != rows) problem(K, num(rows) + " rows, but the sub-cube stream has " + num(t.rows.size()));
  } else {
    t.rows.assign(size_t(rows), RowRecord{});
  }
  decode_row_order(m.column[vf::kRowSlice], m.column[vf::kRowV], t.rows, rows_known, K);
  wire::ColumnReader run_counts(m.column[vf::kRowRuns]);
  uint64_t run_total = 0;
  for (RowRecord& r : t.rows) {
    r.run_begin = uint32_t(run_total);
    r.run_count = uint32_t(run_counts.next());
    run_total += r.run_count;
  }
  if (run_total != runs) problem(K, "row run counts sum to " + num(run_total) + " but " + num(runs) + " runs are stored");
  for (int a = 0; a < 3; ++a) {
    wire::ColumnReader p0(m.column[vf::kP0 + a]), step(m.column[vf::kStep + a]);
    for (size_t i = 0; i < t.rows.size(); ++i) {
      RowRecord& r = t.rows[i];
      r.p0[a] = wrap_add(wire::unzigzag64(p0.next()), predict_p0(t.rows, i, a));
      r.step[a] = wrap_add(wire::unzigzag64(step.next()), i ? t.rows[i - 1].step[a] : 0);
    }
  }
  t.runs.resize(size_t(runs));
  wire::ColumnReader skips(m.column[vf::kRunSkip]), lengths(m.column[vf::kRunLength]);
  ColumnRun* out = t.runs.data();
  for (size_t i = 0; i < t.rows.size(); ++i) {
    RowRecord& r = t.rows[i];
    uint64_t end = 0, samples = 0;
    for (uint32_t k = 0; k < r.run_count; ++k, ++out) {
      const uint64_t begin = end + uint32_t(skips.next());
      const uint32_t length = uint32_t(lengths.next());
      end = begin + length;
      if (end > std::numeric_limits<uint32_t>::max()) problem(K, "row " + num(i) + ": run column out of range");
      *out = ColumnRun{uint32_t(begin), length};
      samples += length;
    }
    if (samples > std::numeric_limits<uint32_t>::max()) problem(K, "row " + num(i) + ": too many samples");
    if (rows_known && r.sample_count != samples)
      problem(K, "row " + num(i) + ": runs hold " + num(samples) + " samples, the sub-cube stream says " +
                     num(r.sample_count));
    r.sample_count = uint32_t(samples);
  }
  t.has_voxels = true;
}

// Row ordinals of first samples (sample_begin) and touch/run contiguity are derived, not stored.
void assign_sample_begins(FrameTrace& t) {
  uint64_t begin = 0;
  for (RowRecord& r : t.rows) {
    r.sample_begin = begin;
    begin += r.sample_count;
  }
}

// ---------------------------------------------------------------------------------------------
// Validation (FORMAT.md §Validation). Cost: per row, touch and run; never per sample.

struct VolumeLimits {
  int64_t dim[3] = {0, 0, 0};
  uint64_t grid_cells = 0;
};

VolumeLimits volume_limits(const pb::TraceHeader& h, uint32_t edge) {
  VolumeLimits v;
  v.dim[0] = h.volume().dim_x();
  v.dim[1] = h.volume().dim_y();
  v.dim[2] = h.volume().dim_z();
  if (edge >= 2) {
    v.grid_cells = 1;
    for (int a = 0; a < 3; ++a) v.grid_cells *= uint64_t((v.dim[a] + edge - 1) / edge);
  }
  return v;
}

// check_begins: sample_begin is derived by the reader; frames handed to the writer need not fill it.
void validate_rows(const FrameTrace& t, const pb::FrameInfo& info, bool check_begins) {
  const ChunkKind K = t.has_subcubes ? ChunkKind::kSubcube : ChunkKind::kVoxel;
  const pb::SliceGeometry& g = info.geometry();
  if (info.has_row_count() && info.row_count() != t.rows.size())
    problem(K, num(t.rows.size()) + " rows, frame info says " + num(info.row_count()));
  uint64_t samples = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (i && r.slice < t.rows[i - 1].slice) problem(K, "row " + num(i) + ": slice decreases (rows must be in render order)");
    if (g.slice_count() && r.slice >= g.slice_count())
      problem(K, "row " + num(i) + ": slice " + num(r.slice) + " >= slice count " + num(g.slice_count()));
    if (g.grid_height() && r.v >= g.grid_height())
      problem(K, "row " + num(i) + ": scanline " + num(r.v) + " >= grid height " + num(g.grid_height()));
    if (check_begins && r.sample_begin != samples) problem(K, "row " + num(i) + ": sample_begin is not the running sample count");
    samples += r.sample_count;
  }
  if (samples != info.sample_count())
    problem(K, "rows hold " + num(samples) + " samples, frame info says " + num(info.sample_count()));
}

void validate_subcubes(const FrameTrace& t, const pb::FrameInfo& info, const VolumeLimits& lim, uint32_t header_edge) {
  constexpr ChunkKind K = ChunkKind::kSubcube;
  if (t.subcube_edge < 2 || t.subcube_edge % 2) problem(K, "sub-cube edge " + num(t.subcube_edge) + " is not even and >= 2");
  if (header_edge && t.subcube_edge != header_edge)
    problem(K, "sub-cube edge " + num(t.subcube_edge) + " differs from the header's " + num(header_edge));
  uint64_t touch = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (r.touch_begin != touch) problem(K, "row " + num(i) + ": touches not contiguous in render order");
    if (touch + r.touch_count > t.touches.size()) problem(K, "row " + num(i) + ": touch range outside the touch list");
    uint32_t prev_ordinal = 0;
    for (uint32_t k = 0; k < r.touch_count; ++k) {
      const SubcubeTouch& s = t.touches[r.touch_begin + k];
      if (s.id >= lim.grid_cells)
        problem(K, "row " + num(i) + ": sub-cube id " + num(s.id) + " out of range (grid has " + num(lim.grid_cells) + ")");
      if (s.ordinal >= r.sample_count)
        problem(K, "row " + num(i) + ": touch ordinal " + num(s.ordinal) + " >= row samples " + num(r.sample_count));
      if (s.ordinal < prev_ordinal) problem(K, "row " + num(i) + ": touches not in first-touch order");
      prev_ordinal = s.ordinal;
    }
    touch += r.touch_count;
  }
  if (touch != t.touches.size()) problem(K, "touch list longer than the rows' touch counts");
  if (info.has_subcube_touch_count() && info.subcube_touch_count() != touch)
    problem(K, num(touch) + " touches, frame info says " + num(info.subcube_touch_count()));
}

// A row's positions are affine in the column, so each run's extreme positions are at its end columns.
void validate_voxels(const FrameTrace& t, const pb::FrameInfo& info, const VolumeLimits& lim) {
  constexpr ChunkKind K = ChunkKind::kVoxel;
  const uint32_t width = info.geometry().grid_width();
  __int128 limit[3];
  for (int a = 0; a < 3; ++a) limit[a] = __int128(lim.dim[a] - 1) * kFixedOne;
  uint64_t run_index = 0;
  static const char* const kAxis[3] = {"x", "y", "z"};
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (r.run_begin != run_index) problem(K, "row " + num(i) + ": runs not contiguous in render order");
    if (run_index + r.run_count > t.runs.size()) problem(K, "row " + num(i) + ": run range outside the run list");
    uint64_t prev_end = 0, samples = 0;
    for (uint32_t k = 0; k < r.run_count; ++k) {
      const ColumnRun& run = t.runs[r.run_begin + k];
      const uint64_t end = uint64_t(run.begin) + run.length;
      if (run.length == 0) problem(K, "row " + num(i) + ": empty run");
      if (run.begin < prev_end) problem(K, "row " + num(i) + ": runs overlap or are out of order");
      if (width && end > width) problem(K, "row " + num(i) + ": run ends at column " + num(end) + " > grid width " + num(width));
      for (int a = 0; a < 3; ++a) {
        const __int128 first = __int128(r.p0[a]) + __int128(run.begin) * r.step[a];
        const __int128 last = first + __int128(run.length - 1) * r.step[a];
        if (first < 0 || first >= limit[a] || last < 0 || last >= limit[a])
          problem(K, "row " + num(i) + ": sample outside the volume (axis " + kAxis[a] + ")");
      }
      prev_end = end;
      samples += run.length;
    }
    if (samples != r.sample_count) problem(K, "row " + num(i) + ": runs hold " + num(samples) + " samples, row says " + num(r.sample_count));
    run_index += r.run_count;
  }
  if (run_index != t.runs.size()) problem(K, "run list longer than the rows' run counts");
}

void validate_hashes(const FrameTrace& t, const pb::FrameInfo& info) {
  if (t.has_subcubes && info.has_subcube_hash()) {
    const uint64_t h = hash_subcube_stream(t);
    if (h != info.subcube_hash())
      problem(ChunkKind::kSubcube, "sub-cube stream hash mismatch (recorded " + hex64(info.subcube_hash()) +
                                       ", decoded " + hex64(h) + ")");
  }
  if (t.has_voxels && info.has_voxel_hash()) {
    const uint64_t h = hash_voxel_stream(t);
    if (h != info.voxel_hash())
      problem(ChunkKind::kVoxel, "voxel stream hash mismatch (recorded " + hex64(info.voxel_hash()) + ", decoded " +
                                     hex64(h) + ")");
  }
}

// Everything FORMAT.md §Validation lists; info is passed apart so the writer can check a completed copy.
void validate_frame_against(const FrameTrace& t, const pb::FrameInfo& info, const pb::TraceHeader& header,
                            bool check_begins) {
  if (!t.has_subcubes && !t.has_voxels) return;
  const ChunkKind K = t.has_subcubes ? ChunkKind::kSubcube : ChunkKind::kVoxel;
  const VolumeLimits lim = volume_limits(header, t.subcube_edge);
  if (lim.dim[0] < 2 || lim.dim[1] < 2 || lim.dim[2] < 2) problem(K, "header gives no volume dimensions (>= 2 each)");
  validate_rows(t, info, check_begins);
  const uint32_t header_edge = header.renderer().has_subcube_edge() ? header.renderer().subcube_edge() : 0;
  if (t.has_subcubes) validate_subcubes(t, info, lim, header_edge);
  if (t.has_voxels) validate_voxels(t, info, lim);
  validate_hashes(t, info);
}

bool header_lists(const pb::TraceHeader& h, const char* level) {
  for (const std::string& l : h.levels())
    if (l == level) return true;
  return false;
}

}  // namespace

// =============================================================================================
// Writer

struct TraceWriter::Impl {
  std::string path;
  std::unique_ptr<OutputFile> out;  // output_file.h: temporary + rename, or a stream written directly
  pb::TraceHeader header;
  uint64_t offset = 0;
  uint32_t next_ordinal = 0;
  uint32_t frames = 0;
  uint64_t total_samples = 0;
  std::vector<ChunkLocation> chunks;
  ZSTD_CCtx* cctx = nullptr;
  std::string raw;       // serialized payload, reused
  Buffer compressed;     // reused
  bool finished = false;
  bool broken = false;   // a write failed: the temporary file is inconsistent, refuse further work

  // Runs on destruction of the writer and when its constructor throws: an unfinished recording
  // never leaves its temporary file behind.
  ~Impl() {
    // out's destructor removes an uncommitted temporary file
    ZSTD_freeCCtx(cctx);
  }

  [[noreturn]] void fail(const std::string& place, const std::string& what) const { throw Error(path, place, what); }

  void write_all(const void* data, size_t n) {
    const char* p = static_cast<const char*>(data);
    try {
      out->write(p, n);
    } catch (const Error&) {
      broken = true;
      throw;
    }
  }

  void write_chunk(ChunkKind kind, uint32_t frame, const google::protobuf::MessageLite& msg) {
    if (!msg.SerializeToString(&raw)) fail(chunk_place(next_ordinal, frame), "cannot serialise chunk");
    write_raw_chunk(kind, frame);
  }
  // Writes `raw` as the next chunk.
  void write_raw_chunk(ChunkKind kind, uint32_t frame) {
    if (raw.size() > kMaxRawBytes) fail(chunk_place(next_ordinal, frame), "chunk larger than 2 GiB");
    const size_t bound = ZSTD_compressBound(raw.size());
    char* out = compressed.get(bound);
    const size_t n = ZSTD_compressCCtx(cctx, out, bound, raw.data(), raw.size(), kZstdLevel);
    if (ZSTD_isError(n)) fail(chunk_place(next_ordinal, frame), std::string("zstd: ") + ZSTD_getErrorName(n));
    ChunkHeader h;
    h.kind = uint8_t(kind);
    h.codec = kCodecZstd;
    h.ordinal = next_ordinal;
    h.frame = frame;
    h.stored = n;
    h.raw = raw.size();
    h.payload_hash = XXH3_64bits(out, n);
    unsigned char head[kChunkHeaderBytes];
    encode_chunk_header(h, head);
    write_all(head, sizeof head);
    write_all(out, n);
    chunks.push_back(ChunkLocation{kind, frame, offset, n, raw.size(), next_ordinal});
    offset += sizeof head + n;
    ++next_ordinal;
  }
};

TraceWriter::TraceWriter(std::string path, const pb::TraceHeader& header) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = std::move(path);
  w.header = header;
  w.header.set_format_major(kFormatMajor);
  w.header.set_format_minor(kFormatMinor);
  const pb::VolumeRef& v = header.volume();
  if (v.dim_x() < 2 || v.dim_y() < 2 || v.dim_z() < 2)
    w.fail("header", "volume dimensions missing (dim_x, dim_y, dim_z must each be >= 2)");
  w.cctx = ZSTD_createCCtx();
  if (!w.cctx) throw std::bad_alloc();
  w.out = std::make_unique<OutputFile>(w.path, /*durable=*/true);
  unsigned char fh[kFileHeaderBytes];
  std::memcpy(fh, kFileMagic, 8);
  put_le(fh + 8, kFormatMajor, 2);
  put_le(fh + 10, kFormatMinor, 2);
  put_le(fh + 12, 0, 4);  // flags
  w.write_all(fh, sizeof fh);
  w.offset = sizeof fh;
  w.write_chunk(ChunkKind::kHeader, kNoFrame, w.header);
}

TraceWriter::~TraceWriter() = default;  // Impl::~Impl removes an unfinished temporary file

void TraceWriter::add_frame(const FrameTrace& frame, const Image* reference) {
  Impl& w = *impl_;
  const std::string place = "frame " + std::to_string(w.frames);
  if (w.finished || !w.out) w.fail(place, "add_frame after finish");
  if (w.broken) w.fail(place, "an earlier write failed; the recording cannot continue");
  if (frame.info.frame() != w.frames)
    w.fail(place, "frame info says frame " + std::to_string(frame.info.frame()) + " (frames must be added in order)");
  if (header_lists(w.header, "subcube") && !frame.has_subcubes) w.fail(place, "header lists the sub-cube stream but the frame has none");
  if (header_lists(w.header, "voxel") && !frame.has_voxels) w.fail(place, "header lists the voxel stream but the frame has none");
  // Fill what the caller left unset (counts, hashes) from the frame itself, then validate everything:
  // a trace the reader would refuse is never written.
  pb::FrameInfo info = frame.info;
  uint64_t samples = 0;
  for (const RowRecord& r : frame.rows) samples += r.sample_count;
  if (!info.has_sample_count()) info.set_sample_count(samples);
  if (!info.has_row_count() && (frame.has_subcubes || frame.has_voxels)) info.set_row_count(uint32_t(frame.rows.size()));
  if (frame.has_subcubes && !info.has_subcube_touch_count()) info.set_subcube_touch_count(frame.touches.size());
  try {
    if (frame.has_subcubes && !info.has_subcube_hash()) info.set_subcube_hash(hash_subcube_stream(frame));
    if (frame.has_voxels && !info.has_voxel_hash()) info.set_voxel_hash(hash_voxel_stream(frame));
    validate_frame_against(frame, info, w.header, false);
    w.write_chunk(ChunkKind::kFrameInfo, w.frames, info);
    if (frame.has_subcubes) {
      encode_subcubes(frame, w.raw);
      w.write_raw_chunk(ChunkKind::kSubcube, w.frames);
    }
    if (frame.has_voxels) {
      encode_voxels(frame, w.raw);
      w.write_raw_chunk(ChunkKind::kVoxel, w.frames);
    }
    w.total_samples += info.sample_count();
  } catch (const StreamProblem& p) {
    w.fail(place + " (" + chunk_kind_name(p.where) + " stream)", p.what);
  } catch (const Error& e) {
    if (!e.file().empty()) throw;
    w.fail(place + (e.place().empty() ? "" : ", " + e.place()), e.problem());
  }
  if (reference) {
    const uint64_t values = uint64_t(reference->width) * reference->height * 4;
    if (reference->rgba.size() != values) w.fail(place, "reference image has the wrong number of values");
    pb::ImageData img;
    img.set_frame(w.frames);
    img.set_width(reference->width);
    img.set_height(reference->height);
    img.set_channels(4);
    std::string* bytes = img.mutable_rgba_f32();
    bytes->resize(values * 4);
    static_assert(std::endian::native == std::endian::little, "image bytes are stored little-endian");
    std::memcpy(bytes->data(), reference->rgba.data(), bytes->size());
    w.write_chunk(ChunkKind::kImage, w.frames, img);
  }
  ++w.frames;
}

void TraceWriter::finish() {
  Impl& w = *impl_;
  if (w.finished) return;
  if (w.broken) w.fail("", "an earlier write failed; the recording cannot be finished");
  if (w.header.has_frame_count() && w.header.frame_count() != w.frames)
    w.fail("", "header announces " + std::to_string(w.header.frame_count()) + " frames but " +
                   std::to_string(w.frames) + " were added");
  w.broken = true;  // until the rename succeeds: a failed finish() cannot be retried on a half-written tail
  pb::TraceIndex index;
  for (const ChunkLocation& c : w.chunks) {
    pb::TraceIndex::ChunkEntry* e = index.add_chunks();
    e->set_kind(uint32_t(c.kind));
    e->set_frame(c.frame);
    e->set_offset(c.offset);
    e->set_stored_bytes(c.stored_bytes);
    e->set_raw_bytes(c.raw_bytes);
  }
  index.set_frame_count(w.frames);
  index.set_total_samples(w.total_samples);
  const uint64_t index_offset = w.offset;
  w.write_chunk(ChunkKind::kIndex, kNoFrame, index);
  unsigned char footer[kFooterBytes];
  put_le(footer, index_offset, 8);
  put_le(footer + 8, w.offset - index_offset, 8);
  put_le(footer + 16, XXH3_64bits(footer, 16), 8);
  std::memcpy(footer + 24, kFooterMagic, 8);
  w.write_all(footer, sizeof footer);
  w.out->commit();  // fsync, rename (a regular file), fsync of the directory; or close (a stream)
  w.finished = true;
}

// =============================================================================================
// Reader

struct TraceReader::Impl {
  std::string path;
  int fd = -1;
  uint64_t file_size = 0;
  pb::TraceHeader header;
  std::vector<ChunkLocation> chunks;
  struct FrameChunks {
    int info = -1, subcube = -1, voxel = -1, image = -1;  // into chunks
  };
  std::vector<FrameChunks> frames;
  uint32_t index_ordinal = 0;  // ordinal the INDEX chunk has (or would have)
  bool recovered = false;
  std::string note;
  mutable ReadCounters counters;

  [[noreturn]] void fail(std::optional<uint32_t> ordinal, uint32_t frame, const std::string& what) const {
    throw Error(path, chunk_place(ordinal, frame), what);
  }
  [[noreturn]] void fail_at(const ChunkLocation& c, const std::string& what) const { fail(c.ordinal, c.frame, what); }

  // Reads exactly n bytes at off; false if the file ends first.
  bool read_at(uint64_t off, void* buf, size_t n) const {
    char* p = static_cast<char*>(buf);
    size_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd, p + done, n - done, off_t(off + done));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) throw sys_error(path, "", "read failed", errno);
      if (r == 0) break;
      done += size_t(r);
    }
    counters.bytes_read += done;
    return done == n;
  }

  // Per-thread buffers: read_frame may run on several threads at once.
  static Buffer& stored_buffer() {
    thread_local Buffer b;
    return b;
  }
  static Buffer& raw_buffer() {
    thread_local Buffer b;
    return b;
  }

  // Reads the chunk header at off and its stored payload (into the thread's stored buffer); nullptr
  // or the reason it is bad.
  const char* read_chunk_raw(uint64_t off, ChunkHeader* h, Bytes* stored) const {
    unsigned char head[kChunkHeaderBytes];
    if (off + kChunkHeaderBytes > file_size || !read_at(off, head, sizeof head)) return "truncated: chunk header cut off";
    if (const char* why = decode_chunk_header(head, h)) return why;
    if (h->stored > file_size - off - kChunkHeaderBytes) return "truncated: chunk payload runs past the end of the file";
    char* buf = stored_buffer().get(size_t(h->stored) + 1);
    if (!read_at(off + kChunkHeaderBytes, buf, size_t(h->stored)))
      return "truncated: chunk payload runs past the end of the file";
    if (XXH3_64bits(buf, size_t(h->stored)) != h->payload_hash) return "payload checksum mismatch";
    *stored = Bytes{buf, size_t(h->stored)};
    return nullptr;
  }

  // Decompresses into the thread's raw buffer; valid until the next decompress on this thread.
  Bytes decompress(const ChunkLocation& c, const ChunkHeader& h, Bytes stored) const {
    char* raw = raw_buffer().get(size_t(h.raw) + 1);
    const size_t n = ZSTD_decompressDCtx(thread_dctx(), raw, size_t(h.raw), stored.data, stored.size);
    if (ZSTD_isError(n)) fail_at(c, std::string("zstd: ") + ZSTD_getErrorName(n));
    if (n != h.raw) fail_at(c, "decompressed size differs from the chunk header");
    counters.chunks_decompressed[size_t(c.kind)] += 1;
    return Bytes{raw, n};
  }

  // Reads, checks and decompresses the chunk c (as listed by the index).
  Bytes load_bytes(const ChunkLocation& c) const {
    ChunkHeader h;
    Bytes stored;
    if (const char* why = read_chunk_raw(c.offset, &h, &stored)) fail_at(c, why);
    counters.chunks_read[size_t(c.kind)] += 1;
    if (h.kind != uint8_t(c.kind) || h.ordinal != c.ordinal || h.frame != c.frame || h.stored != c.stored_bytes ||
        h.raw != c.raw_bytes)
      fail_at(c, "chunk header disagrees with the index");
    return decompress(c, h, stored);
  }
  // ... and parses it into msg.
  void load(const ChunkLocation& c, google::protobuf::MessageLite* msg) const {
    const Bytes raw = load_bytes(c);
    if (!msg->ParseFromArray(raw.data, int(raw.size)))
      fail_at(c, std::string("payload is not a valid ") + chunk_kind_name(c.kind) + " message");
  }

  void open_file();
  void read_file_header();
  void read_header_chunk();
  std::optional<std::string> load_index();  // nullopt: loaded; else why it is unusable
  void recover(const std::string& why);
  void index_frames(bool from_index);
};

void TraceReader::Impl::open_file() {
  fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw sys_error(path, "", "cannot open", errno);
  struct stat st;
  if (::fstat(fd, &st) != 0) throw sys_error(path, "", "cannot stat", errno);
  if (S_ISDIR(st.st_mode)) throw Error(path, "", "is a directory, not a trace file");
  file_size = uint64_t(st.st_size);
}

void TraceReader::Impl::read_file_header() {
  unsigned char fh[kFileHeaderBytes] = {};
  const size_t have = size_t(std::min<uint64_t>(file_size, sizeof fh));
  read_at(0, fh, have);
  if (have == 0) fail(0, kNoFrame, "empty file, not a volmem trace");
  if (std::memcmp(fh, kFileMagic, std::min<size_t>(have, 8)) != 0) fail(0, kNoFrame, "not a volmem trace (bad magic)");
  if (have < sizeof fh) fail(0, kNoFrame, "truncated: file header cut off");
  const uint32_t major = uint32_t(get_le(fh + 8, 2)), minor = uint32_t(get_le(fh + 10, 2));
  const uint32_t flags = uint32_t(get_le(fh + 12, 4));
  if (major != kFormatMajor)
    fail(0, kNoFrame, "unsupported format major version " + std::to_string(major) + " (this reader reads " +
                          std::to_string(kFormatMajor) + ".x)");
  if (flags & kIncompatibleFlagsMask) fail(0, kNoFrame, "unsupported format flags " + hex64(flags));
  (void)minor;  // a newer minor only adds fields and chunk contents this reader may ignore
}

void TraceReader::Impl::read_header_chunk() {
  ChunkHeader h;
  Bytes stored;
  if (const char* why = read_chunk_raw(kFileHeaderBytes, &h, &stored)) fail(0, kNoFrame, why);
  if (h.kind != uint8_t(ChunkKind::kHeader) || h.ordinal != 0 || h.frame != kNoFrame)
    fail(0, kNoFrame, "first chunk is not the header chunk");
  counters.chunks_read[size_t(ChunkKind::kHeader)] += 1;
  ChunkLocation c{ChunkKind::kHeader, kNoFrame, kFileHeaderBytes, h.stored, h.raw, 0};
  const Bytes raw = decompress(c, h, stored);
  if (!header.ParseFromArray(raw.data, int(raw.size))) fail(0, kNoFrame, "payload is not a valid header message");
  if (header.has_format_major() && header.format_major() != kFormatMajor)
    fail(0, kNoFrame, "header chunk says format major " + std::to_string(header.format_major()) +
                          ", file header says " + std::to_string(kFormatMajor));
  chunks.push_back(c);
}

std::optional<std::string> TraceReader::Impl::load_index() {
  const uint64_t first_after_header = chunks[0].offset + kChunkHeaderBytes + chunks[0].stored_bytes;
  if (file_size < first_after_header + kChunkHeaderBytes + kFooterBytes) return "file too short for index and footer";
  unsigned char footer[kFooterBytes];
  if (!read_at(file_size - kFooterBytes, footer, sizeof footer)) return "footer unreadable";
  if (std::memcmp(footer + 24, kFooterMagic, 8) != 0) return "no footer magic at the end of the file";
  if (get_le(footer + 16, 8) != XXH3_64bits(footer, 16)) return "footer checksum mismatch";
  const uint64_t index_offset = get_le(footer, 8), index_length = get_le(footer + 8, 8);
  if (index_offset < first_after_header || index_length < kChunkHeaderBytes ||
      index_offset > file_size - kFooterBytes || index_length != file_size - kFooterBytes - index_offset)
    return "footer points outside the file";
  ChunkHeader h;
  Bytes stored;
  if (const char* why = read_chunk_raw(index_offset, &h, &stored)) return std::string("index chunk: ") + why;
  if (h.kind != uint8_t(ChunkKind::kIndex) || h.frame != kNoFrame || kChunkHeaderBytes + h.stored != index_length)
    return "footer does not point at an index chunk";
  counters.chunks_read[size_t(ChunkKind::kIndex)] += 1;
  index_ordinal = h.ordinal;
  ChunkLocation ic{ChunkKind::kIndex, kNoFrame, index_offset, h.stored, h.raw, h.ordinal};
  const Bytes raw = decompress(ic, h, stored);
  pb::TraceIndex index;
  if (!index.ParseFromArray(raw.data, int(raw.size))) return "index payload is not a valid index message";

  // The index passed its checksum, so inconsistencies in it are a writer bug: report, do not guess.
  if (index.chunks_size() != int(h.ordinal)) fail_at(ic, "index lists " + std::to_string(index.chunks_size()) +
                                                          " chunks but is chunk " + std::to_string(h.ordinal));
  uint64_t expect_offset = kFileHeaderBytes;
  for (int i = 0; i < index.chunks_size(); ++i) {
    const pb::TraceIndex::ChunkEntry& e = index.chunks(i);
    const std::string entry = "index entry " + std::to_string(i) + ": ";
    if (e.kind() < uint32_t(ChunkKind::kHeader) || e.kind() >= uint32_t(ChunkKind::kIndex)) fail_at(ic, entry + "bad chunk kind");
    if (e.offset() != expect_offset) fail_at(ic, entry + "chunks are not contiguous");
    if (e.offset() + kChunkHeaderBytes > index_offset ||
        e.stored_bytes() > index_offset - e.offset() - kChunkHeaderBytes || e.raw_bytes() > kMaxRawBytes)
      fail_at(ic, entry + "chunk length out of range");
    if (i == 0) {
      if (e.kind() != uint32_t(ChunkKind::kHeader) || e.stored_bytes() != chunks[0].stored_bytes ||
          e.raw_bytes() != chunks[0].raw_bytes)
        fail_at(ic, entry + "does not describe the header chunk");
    } else {
      chunks.push_back(ChunkLocation{ChunkKind(e.kind()), e.frame(), e.offset(), e.stored_bytes(), e.raw_bytes(), uint32_t(i)});
    }
    expect_offset = e.offset() + kChunkHeaderBytes + e.stored_bytes();
  }
  if (expect_offset != index_offset) fail_at(ic, "index does not reach the index chunk");
  index_frames(true);
  if (index.frame_count() != frames.size())
    fail_at(ic, "frame count mismatch: index says " + std::to_string(index.frame_count()) + ", lists " +
                    std::to_string(frames.size()));
  if (header.has_frame_count() && header.frame_count() != frames.size())
    fail_at(ic, "frame count mismatch: header announces " + std::to_string(header.frame_count()) + " frames, index lists " +
                    std::to_string(frames.size()));
  return std::nullopt;
}

// Groups chunks[1..] into frames: each frame starts with FRAME_INFO, then at most one chunk of each
// stream kind. From the index a violation is an error; from the recovery scan the caller pre-filters.
void TraceReader::Impl::index_frames(bool from_index) {
  frames.clear();
  for (size_t i = 1; i < chunks.size(); ++i) {
    const ChunkLocation& c = chunks[i];
    if (c.kind == ChunkKind::kHeader) fail_at(c, "second header chunk");
    if (c.kind == ChunkKind::kFrameInfo) {
      if (c.frame != frames.size()) fail_at(c, "frame info out of order (expected frame " + std::to_string(frames.size()) + ")");
      frames.push_back(FrameChunks{});
      frames.back().info = int(i);
      continue;
    }
    if (frames.empty() || c.frame != frames.size() - 1) fail_at(c, "stream chunk outside its frame");
    int* slot = c.kind == ChunkKind::kSubcube ? &frames.back().subcube
                : c.kind == ChunkKind::kVoxel ? &frames.back().voxel
                                              : &frames.back().image;
    if (*slot >= 0) fail_at(c, std::string("second ") + chunk_kind_name(c.kind) + " chunk in the frame");
    *slot = int(i);
  }
  if (!from_index) return;
  for (size_t f = 0; f < frames.size(); ++f) {
    const ChunkLocation& c = chunks[size_t(frames[f].info)];
    if (header_lists(header, "subcube") && frames[f].subcube < 0) fail_at(c, "frame lacks the sub-cube stream the header lists");
    if (header_lists(header, "voxel") && frames[f].voxel < 0) fail_at(c, "frame lacks the voxel stream the header lists");
  }
}

// Forward scan (FORMAT.md §Recovery): walk chunk headers from the end of the header chunk; keep the
// longest prefix of complete frames; on damage, resynchronise on the chunk magic to report what lies
// beyond, but do not use it (frames must stay contiguous from 0).
void TraceReader::Impl::recover(const std::string& why) {
  chunks.resize(1);
  uint64_t pos = chunks[0].offset + kChunkHeaderBytes + chunks[0].stored_bytes;
  uint32_t expect_ordinal = 1;
  std::string damage;           // empty: no damage met so far
  uint64_t damage_at = 0;
  bool clean_end = false;
  std::vector<ChunkLocation> found;
  while (true) {
    if (pos == file_size) {
      clean_end = true;
      break;
    }
    ChunkHeader h;
    Bytes stored;
    const char* bad = read_chunk_raw(pos, &h, &stored);
    if (!bad && h.ordinal != expect_ordinal) bad = "chunk missing (ordinal gap)";
    if (bad) {
      damage = bad;
      damage_at = pos;
      break;
    }
    if (h.kind == uint8_t(ChunkKind::kIndex)) {
      clean_end = true;
      index_ordinal = h.ordinal;
      break;
    }
    found.push_back(ChunkLocation{ChunkKind(h.kind), h.frame, pos, h.stored, h.raw, h.ordinal});
    pos += kChunkHeaderBytes + h.stored;
    ++expect_ordinal;
  }
  // Keep whole frames only: a frame must start with FRAME_INFO, hold each kind at most once, carry the
  // streams the header lists and be complete (see below).
  size_t keep = 0;  // chunks of found[] in complete frames
  uint32_t frame = 0;
  size_t i = 0;
  while (i < found.size()) {
    if (found[i].kind != ChunkKind::kFrameInfo || found[i].frame != frame) break;
    size_t j = i + 1;
    bool sub = false, vox = false, ok = true, seen[kChunkKinds] = {};
    while (j < found.size() && found[j].kind != ChunkKind::kFrameInfo) {
      const ChunkLocation& c = found[j];
      if (c.frame != frame || c.kind == ChunkKind::kHeader || seen[size_t(c.kind)]) ok = false;
      seen[size_t(c.kind)] = true;
      sub |= c.kind == ChunkKind::kSubcube;
      vox |= c.kind == ChunkKind::kVoxel;
      ++j;
    }
    // Complete: the next frame begins after it, the scan ended cleanly, or it holds its IMAGE chunk,
    // which the writer always writes last in a frame.
    const bool ended = j < found.size() || clean_end || seen[size_t(ChunkKind::kImage)];
    if (!ok || !ended || (header_lists(header, "subcube") && !sub) || (header_lists(header, "voxel") && !vox)) break;
    keep = j;
    ++frame;
    i = j;
  }
  const uint32_t kept_frames = frame;
  // Resynchronise past the damage on the chunk magic, to say how much was left behind.
  uint64_t intact_after = 0;
  if (!damage.empty()) {
    uint64_t p = damage_at + 1;
    std::string window(1 << 16, '\0');
    while (p + kChunkHeaderBytes <= file_size) {
      const size_t n = size_t(std::min<uint64_t>(window.size(), file_size - p));
      if (!read_at(p, window.data(), n)) break;
      const void* hit = memmem(window.data(), n, kChunkMagic, 4);
      if (!hit) {
        p += n > 3 ? n - 3 : 1;
        continue;
      }
      p += uint64_t(static_cast<const char*>(hit) - window.data());
      ChunkHeader h;
      Bytes stored;
      if (!read_chunk_raw(p, &h, &stored)) {
        if (h.kind == uint8_t(ChunkKind::kIndex)) break;
        ++intact_after;
        p += kChunkHeaderBytes + h.stored;
      } else {
        ++p;
      }
    }
  }
  if (kept_frames == 0)
    fail(expect_ordinal, kNoFrame, "index missing/damaged (" + why + ") and no complete frame found by forward scan" +
                                       (damage.empty() ? std::string() : " (" + damage + ")"));
  chunks.insert(chunks.end(), found.begin(), found.begin() + long(keep));
  index_frames(false);
  recovered = true;
  note = "index missing/damaged (" + why + "): recovered " + std::to_string(kept_frames) + " frames by forward scan";
  if (!damage.empty())
    note += "; damage at byte " + std::to_string(damage_at) + " (" + damage + "), " + std::to_string(intact_after) +
            " intact chunks after it not used";
  if (header.has_frame_count() && header.frame_count() != kept_frames)
    note += "; header announced " + std::to_string(header.frame_count()) + " frames";
}

TraceReader::TraceReader(std::string path) : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.path = std::move(path);
  r.open_file();
  r.read_file_header();
  r.read_header_chunk();
  if (std::optional<std::string> why = r.load_index()) r.recover(*why);
}

TraceReader::~TraceReader() {
  if (impl_ && impl_->fd >= 0) ::close(impl_->fd);
}

const std::string& TraceReader::path() const { return impl_->path; }
const pb::TraceHeader& TraceReader::header() const { return impl_->header; }
uint32_t TraceReader::frame_count() const { return uint32_t(impl_->frames.size()); }
bool TraceReader::index_recovered() const { return impl_->recovered; }
const std::string& TraceReader::recovery_note() const { return impl_->note; }
void TraceReader::require_intact() const {
  if (impl_->recovered)
    throw Error(impl_->path, "index", "the trace is damaged or incomplete (" + impl_->note + "); re-record it");
  if (impl_->header.frame_count() > frame_count())
    throw Error(impl_->path, "index", "the header announces " + std::to_string(impl_->header.frame_count()) +
                                          " frames but only " + std::to_string(frame_count()) + " are present");
}
const std::vector<ChunkLocation>& TraceReader::chunks() const { return impl_->chunks; }
const ReadCounters& TraceReader::counters() const { return impl_->counters; }

namespace {
void check_frame_number(const TraceReader::Impl& r, uint32_t frame) {
  if (frame >= r.frames.size())
    r.fail(std::nullopt, frame, "no such frame (trace has " + std::to_string(r.frames.size()) + ")");
}
}  // namespace

pb::FrameInfo TraceReader::read_frame_info(uint32_t frame) const {
  const Impl& r = *impl_;
  check_frame_number(r, frame);
  const ChunkLocation& c = r.chunks[size_t(r.frames[frame].info)];
  pb::FrameInfo info;
  r.load(c, &info);
  if (info.frame() != frame) r.fail_at(c, "frame info names frame " + std::to_string(info.frame()));
  return info;
}

FrameTrace TraceReader::read_frame(uint32_t frame, StreamSelection streams) const {
  FrameTrace t;
  read_frame_into(frame, streams, t);
  return t;
}

void TraceReader::read_frame_into(uint32_t frame, StreamSelection streams, FrameTrace& t) const {
  const Impl& r = *impl_;
  t.rows.clear();
  t.touches.clear();
  t.runs.clear();
  t.has_subcubes = t.has_voxels = false;
  t.subcube_edge = 0;
  t.info = read_frame_info(frame);
  const Impl::FrameChunks& fc = r.frames[frame];
  try {
    if (streams.subcubes && fc.subcube >= 0) {
      const ChunkLocation& c = r.chunks[size_t(fc.subcube)];
      uint32_t named = 0;
      decode_subcubes(r.load_bytes(c), t, &named);
      if (named != frame) r.fail_at(c, "stream names frame " + std::to_string(named));
    }
    if (streams.voxels && fc.voxel >= 0) {
      const ChunkLocation& c = r.chunks[size_t(fc.voxel)];
      uint32_t named = 0;
      decode_voxels(r.load_bytes(c), t, t.has_subcubes, &named);
      if (named != frame) r.fail_at(c, "stream names frame " + std::to_string(named));
      if (!t.has_subcubes) t.subcube_edge = r.header.renderer().subcube_edge();
    }
    assign_sample_begins(t);
    validate_frame_against(t, t.info, r.header, true);
  } catch (const StreamProblem& p) {
    const int slot = p.where == ChunkKind::kSubcube ? fc.subcube : p.where == ChunkKind::kVoxel ? fc.voxel : fc.info;
    r.fail_at(r.chunks[size_t(slot >= 0 ? slot : fc.info)], p.what);
  }
}

bool TraceReader::has_image(uint32_t frame) const {
  check_frame_number(*impl_, frame);
  return impl_->frames[frame].image >= 0;
}

Image TraceReader::read_image(uint32_t frame) const {
  const Impl& r = *impl_;
  check_frame_number(r, frame);
  if (r.frames[frame].image < 0) r.fail(std::nullopt, frame, "frame has no reference image");
  const ChunkLocation& c = r.chunks[size_t(r.frames[frame].image)];
  pb::ImageData data;
  r.load(c, &data);
  if (data.frame() != frame) r.fail_at(c, "image names frame " + std::to_string(data.frame()));
  if (data.channels() != 4) r.fail_at(c, "image has " + std::to_string(data.channels()) + " channels, expected 4");
  const uint64_t values = uint64_t(data.width()) * data.height() * 4;
  if (data.rgba_f32().size() != values * 4) r.fail_at(c, "image byte count does not match its size");
  Image img;
  img.width = data.width();
  img.height = data.height();
  img.rgba.resize(size_t(values));
  std::memcpy(img.rgba.data(), data.rgba_f32().data(), data.rgba_f32().size());
  return img;
}

void TraceReader::validate(const FrameTrace& frame) const {
  const Impl& r = *impl_;
  try {
    validate_frame_against(frame, frame.info, r.header, true);
  } catch (const StreamProblem& p) {
    const uint32_t f = frame.info.frame();
    if (f < r.frames.size()) {
      const int slot = p.where == ChunkKind::kSubcube ? r.frames[f].subcube : r.frames[f].voxel;
      if (slot >= 0) r.fail_at(r.chunks[size_t(slot)], p.what);
    }
    r.fail(std::nullopt, f, p.what);
  }
}

}  // namespace volmem
