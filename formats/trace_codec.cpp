// FORMAT.md §5 SUBCUBE and VOXEL: the stream codecs, column by column between the FrameTrace arrays
// and the chunk bytes, on the wire primitives of trace_wire.h. Apart from the container code because
// they are the only code that knows how each column is predicted and delta-coded, and the only code
// that must track trace.proto's field numbers (checked at compile time below).
#include "trace_codec.h"

#include <functional>

#include <initializer_list>
#include <limits>

#include "trace.pb.h"
#include "trace_wire.h"

namespace volmem::trace_detail {

namespace {

// Arithmetic on deltas wraps in uint64 so that arbitrary (damaged or hostile) values never hit
// signed-overflow UB.
inline int64_t wrap_sub(int64_t a, int64_t b) { return static_cast<int64_t>(uint64_t(a) - uint64_t(b)); }
inline int64_t wrap_add(int64_t a, int64_t b) { return static_cast<int64_t>(uint64_t(a) + uint64_t(b)); }
inline uint32_t zigzag32(int64_t d) {  // d fits int32 for v (v < 2^31 is checked before)
  const int32_t x = static_cast<int32_t>(d);
  return (uint32_t(x) << 1) ^ uint32_t(x >> 31);
}
inline int64_t unzigzag32(uint32_t z) { return int64_t(z >> 1) ^ -int64_t(z & 1); }

// A stored value of a 32-bit field: a larger varint is damage, not a value to truncate (a truncated
// count could still add up and decode as a different, valid-looking frame).
inline uint32_t u32(uint64_t v, ChunkKind kind, const char* what) {
  if (v > std::numeric_limits<uint32_t>::max()) [[unlikely]]
    problem(kind, std::string(what) + " " + num(v) + " does not fit 32 bits");
  return uint32_t(v);
}

// Field numbers of trace.proto, restated because the codec writes tags itself. FORMAT.md fixes them
// for major 1: a renumbered field in trace.proto must fail the build here rather than write traces
// that other protobuf readers decode differently.
namespace sf {  // SubcubeStream
constexpr int kFrame = 1, kEdge = 2, kRowSlice = 3, kRowV = 4, kRowSamples = 5, kRowTouches = 6, kTouchId = 7,
              kTouchOrdinal = 8;
}
namespace vf {  // VoxelStream
constexpr int kFrame = 1, kFracBits = 2, kP0 = 3, kStep = 6, kRowRuns = 9, kRunSkip = 10, kRunLength = 11,
              kRowSlice = 12, kRowV = 13;
}
static_assert(sf::kFrame == pb::SubcubeStream::kFrameFieldNumber);
static_assert(sf::kEdge == pb::SubcubeStream::kSubcubeEdgeFieldNumber);
static_assert(sf::kRowSlice == pb::SubcubeStream::kRowSliceFieldNumber);
static_assert(sf::kRowV == pb::SubcubeStream::kRowVFieldNumber);
static_assert(sf::kRowSamples == pb::SubcubeStream::kRowSamplesFieldNumber);
static_assert(sf::kRowTouches == pb::SubcubeStream::kRowTouchesFieldNumber);
static_assert(sf::kTouchId == pb::SubcubeStream::kTouchIdFieldNumber);
static_assert(sf::kTouchOrdinal == pb::SubcubeStream::kTouchOrdinalFieldNumber);
static_assert(vf::kFrame == pb::VoxelStream::kFrameFieldNumber);
static_assert(vf::kFracBits == pb::VoxelStream::kFracBitsFieldNumber);
// the codec addresses the x, y, z columns as kP0 + axis and kStep + axis
static_assert(vf::kP0 == pb::VoxelStream::kP0XFieldNumber && vf::kP0 + 1 == pb::VoxelStream::kP0YFieldNumber &&
              vf::kP0 + 2 == pb::VoxelStream::kP0ZFieldNumber);
static_assert(vf::kStep == pb::VoxelStream::kStepXFieldNumber &&
              vf::kStep + 1 == pb::VoxelStream::kStepYFieldNumber &&
              vf::kStep + 2 == pb::VoxelStream::kStepZFieldNumber);
static_assert(vf::kRowRuns == pb::VoxelStream::kRowRunsFieldNumber);
static_assert(vf::kRunSkip == pb::VoxelStream::kRunSkipFieldNumber);
static_assert(vf::kRunLength == pb::VoxelStream::kRunLengthFieldNumber);
static_assert(vf::kRowSlice == pb::VoxelStream::kRowSliceFieldNumber);
static_assert(vf::kRowV == pb::VoxelStream::kRowVFieldNumber);
// wire::Message keeps scalar fields 1..2 and varint columns 3..kMaxField and skips any other field.
constexpr bool all_in(std::initializer_list<int> fields, int lo, int hi) {
  for (int f : fields)
    if (f < lo || f > hi) return false;
  return true;
}
static_assert(all_in({sf::kFrame, sf::kEdge, vf::kFrame, vf::kFracBits}, 1, 2));
static_assert(all_in({sf::kRowSlice, sf::kRowV, sf::kRowSamples, sf::kRowTouches, sf::kTouchId, sf::kTouchOrdinal,
                      vf::kP0, vf::kP0 + 2, vf::kStep, vf::kStep + 2, vf::kRowRuns, vf::kRunSkip, vf::kRunLength,
                      vf::kRowSlice, vf::kRowV},
                     3, wire::Message::kMaxField));

// Row slice/v columns shared by both streams.
template <class EncoderT>
void encode_row_order(const FrameTrace& t, EncoderT& e, int slice_field, int v_field, ChunkKind kind) {
  e.column(slice_field, [&](auto& slices) {
    uint32_t prev_slice = 0;
    for (size_t i = 0; i < t.rows.size(); ++i) {
      const RowRecord& r = t.rows[i];
      if (r.slice < prev_slice) problem(kind, "row " + num(i) + ": slice decreases (rows must be in render order)");
      slices.put(r.slice - prev_slice);
      prev_slice = r.slice;
    }
  });
  e.column(v_field, [&](auto& vs) {
    uint32_t prev_slice = 0;
    int64_t prev_v = 0;
    for (size_t i = 0; i < t.rows.size(); ++i) {
      const RowRecord& r = t.rows[i];
      if (r.v > uint32_t(std::numeric_limits<int32_t>::max())) problem(kind, "row " + num(i) + ": v out of range");
      if (r.slice != prev_slice) prev_v = 0;
      vs.put(zigzag32(int64_t(r.v) - prev_v));
      prev_slice = r.slice;
      prev_v = r.v;
    }
  });
}

void decode_row_order(const wire::Column& slice_col, const wire::Column& v_col, FrameVector<RowRecord>& rows,
                      bool compare, ChunkKind kind) {
  wire::ColumnReader slices(slice_col), vs(v_col);
  uint64_t slice = 0;
  int64_t v = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const uint64_t next_slice = slice + u32(slices.next(), kind, "slice delta");
    if (next_slice > std::numeric_limits<uint32_t>::max()) problem(kind, "row " + num(i) + ": slice out of range");
    if (next_slice != slice) v = 0;
    slice = next_slice;
    v += unzigzag32(u32(vs.next(), kind, "scanline delta"));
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

// p0 prediction: linear from the two previous rows of the same slice (FORMAT.md §Voxel stream).
inline int64_t predict_p0(const FrameVector<RowRecord>& rows, size_t i, int axis) {
  if (i == 0) return 0;
  const RowRecord& a = rows[i - 1];
  if (a.slice != rows[i].slice || i < 2 || rows[i - 2].slice != rows[i].slice) return a.p0[axis];
  return wrap_sub(wrap_add(a.p0[axis], a.p0[axis]), rows[i - 2].p0[axis]);
}

}  // namespace

namespace {
// The SUBCUBE message through any encoder with scalar() and column() (wire::Encoder into a string,
// wire::StreamEncoder in pieces): one body, so the streamed message holds the same values.
template <class EncoderT>
void encode_subcubes_with(const FrameTrace& t, EncoderT& e) {
  e.scalar(sf::kFrame, t.info.frame());
  e.scalar(sf::kEdge, t.subcube_edge);
  encode_row_order(t, e, sf::kRowSlice, sf::kRowV, ChunkKind::kSubcube);
  e.column(sf::kRowSamples, [&](auto& c) {
    for (const RowRecord& r : t.rows) c.put(r.sample_count);
  });
  e.column(sf::kRowTouches, [&](auto& c) {
    for (const RowRecord& r : t.rows) c.put(r.touch_count);
  });
  e.column(sf::kTouchId, [&](auto& c) {
    uint64_t prev_id = 0;
    for (const RowRecord& r : t.rows) {
      const SubcubeTouch* touch = t.touches.data() + r.touch_begin;
      for (uint32_t k = 0; k < r.touch_count; ++k) {
        const uint64_t id = touch[k].id;
        c.put(wire::zigzag64(int64_t(id - prev_id)));
        prev_id = id;
      }
    }
  });
  e.column(sf::kTouchOrdinal, [&](auto& c) {
    for (const RowRecord& r : t.rows) {
      const SubcubeTouch* touch = t.touches.data() + r.touch_begin;
      uint32_t prev = 0;
      for (uint32_t k = 0; k < r.touch_count; ++k) {
        const uint32_t ordinal = touch[k].ordinal;
        c.put(ordinal - prev);  // validated non-decreasing before encoding
        prev = ordinal;
      }
    }
  });
}
}  // namespace

void encode_subcubes(const FrameTrace& t, std::string& out) {
  wire::Encoder e(out);
  encode_subcubes_with(t, e);
}

uint64_t encode_subcubes_streamed(const FrameTrace& t, const std::function<void(uint64_t)>& begin,
                                  const std::function<void(const char*, size_t)>& sink) {
  wire::SizingEncoder sizes;
  encode_subcubes_with(t, sizes);
  begin(sizes.bytes());
  wire::StreamEncoder e(sink, sizes.column_bytes());
  encode_subcubes_with(t, e);
  const uint64_t n = e.finish();
  if (n != sizes.bytes()) throw std::logic_error("encode_subcubes_streamed: the message differs from its sizing run");
  return n;
}

// Decodes the stream's frame number into *frame and the rows/touches into t.
void decode_subcubes(Bytes bytes, FrameTrace& t, uint32_t* frame) {
  constexpr ChunkKind K = ChunkKind::kSubcube;
  wire::Message m;
  const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes.data);
  if (const char* why = m.parse(p, p + bytes.size)) problem(K, std::string("payload is not a valid sub-cube stream: ") + why);
  *frame = u32(m.scalar[sf::kFrame], K, "frame number");
  const uint64_t rows = m.column[sf::kRowSlice].count;
  if (m.column[sf::kRowV].count != rows || m.column[sf::kRowSamples].count != rows ||
      m.column[sf::kRowTouches].count != rows)
    problem(K, "row columns have different lengths");
  const uint64_t touches = m.column[sf::kTouchId].count;
  if (m.column[sf::kTouchOrdinal].count != touches) problem(K, "touch columns have different lengths");
  if (rows > std::numeric_limits<uint32_t>::max() || touches > std::numeric_limits<uint32_t>::max())
    problem(K, "too many rows or touches");
  t.subcube_edge = u32(m.scalar[sf::kEdge], K, "sub-cube edge");
  t.rows.assign(size_t(rows), RowRecord{});
  decode_row_order(m.column[sf::kRowSlice], m.column[sf::kRowV], t.rows, false, K);
  wire::ColumnReader samples(m.column[sf::kRowSamples]), counts(m.column[sf::kRowTouches]);
  uint64_t touch_total = 0;
  for (RowRecord& r : t.rows) {
    r.sample_count = u32(samples.next(), K, "row sample count");
    r.touch_begin = uint32_t(touch_total);
    r.touch_count = u32(counts.next(), K, "row touch count");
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
      ordinal += u32(ordinals.next(), K, "touch ordinal delta");
      if (ordinal > std::numeric_limits<uint32_t>::max()) problem(K, "row " + num(i) + ": touch ordinal out of range");
      if (id >= kMaxSubcubeIds)
        problem(K, "row " + num(i) + ": sub-cube id " + num(id) + " beyond 32 bits (this reader holds grids of up to 2^32 sub-cubes)");
      *out = SubcubeTouch{uint32_t(id), uint32_t(ordinal)};
    }
  }
  t.has_subcubes = true;
}

void encode_voxels(const FrameTrace& t, std::string& out) {
  wire::Encoder e(out);
  e.scalar(vf::kFrame, t.info.frame());
  e.scalar(vf::kFracBits, kFracBits);
  for (int a = 0; a < 3; ++a)
    e.column(vf::kP0 + a, [&](wire::VarintWriter& c) {
      for (size_t i = 0; i < t.rows.size(); ++i)
        c.put(wire::zigzag64(wrap_sub(t.rows[i].p0[a], predict_p0(t.rows, i, a))));
    });
  for (int a = 0; a < 3; ++a)
    e.column(vf::kStep + a, [&](wire::VarintWriter& c) {
      for (size_t i = 0; i < t.rows.size(); ++i)
        c.put(wire::zigzag64(wrap_sub(t.rows[i].step[a], i ? t.rows[i - 1].step[a] : 0)));
    });
  e.column(vf::kRowRuns, [&](wire::VarintWriter& c) {
    for (const RowRecord& r : t.rows) c.put(r.run_count);
  });
  e.column(vf::kRunSkip, [&](wire::VarintWriter& c) {
    for (const RowRecord& r : t.rows) {
      uint32_t prev_end = 0;
      for (uint32_t k = 0; k < r.run_count; ++k) {
        const ColumnRun& run = t.runs[r.run_begin + k];
        c.put(run.begin - prev_end);  // validated sorted before encoding
        prev_end = run.begin + run.length;
      }
    }
  });
  e.column(vf::kRunLength, [&](wire::VarintWriter& c) {
    for (const RowRecord& r : t.rows)
      for (uint32_t k = 0; k < r.run_count; ++k) c.put(t.runs[r.run_begin + k].length);
  });
  encode_row_order(t, e, vf::kRowSlice, vf::kRowV, ChunkKind::kVoxel);
}

// Decodes into t. If t already holds rows (from the sub-cube stream), row order and sample counts
// must agree with them.
void decode_voxels(Bytes bytes, FrameTrace& t, bool rows_known, uint32_t* frame) {
  constexpr ChunkKind K = ChunkKind::kVoxel;
  wire::Message m;
  const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes.data);
  if (const char* why = m.parse(p, p + bytes.size)) problem(K, std::string("payload is not a valid voxel stream: ") + why);
  *frame = u32(m.scalar[vf::kFrame], K, "frame number");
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
    r.run_count = u32(run_counts.next(), K, "row run count");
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
      const uint64_t begin = end + u32(skips.next(), K, "run skip");
      const uint32_t length = u32(lengths.next(), K, "run length");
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

}  // namespace volmem::trace_detail
