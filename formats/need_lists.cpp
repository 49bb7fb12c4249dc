// Need lists (need_lists.h; byte layout and meaning in FORMAT.md §5 "Need lists" and trace.proto).
#include "need_lists.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <unordered_map>
#include <vector>

#include "frame_summary.h"
#include "status.h"
#include "trace.pb.h"
#include "trace_wire.h"

namespace volmem {
namespace {

// Field numbers of NeedLists, restated because the codec writes tags itself (as trace_codec.cpp does).
namespace nf {
constexpr int kFrame = 1, kSegmentRows = 2, kUnitSlice = 3, kUnitEntries = 4, kEntryId = 5, kEntryFirst = 6,
              kEntryRowSpan = 7, kEntryLast = 8;
}
static_assert(nf::kFrame == pb::NeedLists::kFrameFieldNumber);
static_assert(nf::kSegmentRows == pb::NeedLists::kSegmentRowsFieldNumber);
static_assert(nf::kUnitSlice == pb::NeedLists::kUnitSliceFieldNumber);
static_assert(nf::kUnitEntries == pb::NeedLists::kUnitEntriesFieldNumber);
static_assert(nf::kEntryId == pb::NeedLists::kEntryIdFieldNumber);
static_assert(nf::kEntryFirst == pb::NeedLists::kEntryFirstFieldNumber);
static_assert(nf::kEntryRowSpan == pb::NeedLists::kEntryRowSpanFieldNumber);
static_assert(nf::kEntryLast == pb::NeedLists::kEntryLastFieldNumber);
static_assert(nf::kEntryLast <= trace_detail::wire::Message::kMaxField);

}  // namespace

// Per sub-cube id: the unit that last listed it (stamp) and its entry there. A flat array over the ids
// seen so far while they stay below 2^26 (slots of 16 bytes: 1 GiB), else a hash map (grids far beyond what volmem
// renders), as frame_summary.cpp's NeedHistory. The array grows to the largest id on its first touch,
// so no pass over the touches sizes it; stamps only increase (stamp_base), so a kept array needs no
// clearing between frames.
class NeedListsScratch::Stamps {
 public:
  struct Slot {
    uint32_t stamp = 0;  // stamp_base + unit + 1 of the unit that listed the id last (<= stamp_base: none)
    uint32_t entry = 0;  // index into the frame's entries
    uint32_t row = 0;    // the unit row of its last touch so far
    uint32_t run_start = 0;  // the summary's: stamp of the first unit of the id's run of consecutive units
  };
  Slot& at(uint64_t id) {
    if (id < flat_size_) [[likely]] return flat_data_[size_t(id)];
    return grow_to(id);
  }
  // The stamp base for a frame of `units` units: above every stamp stored so far.
  uint32_t begin_frame(size_t units) {
    if (units >= std::numeric_limits<uint32_t>::max() - next_base_) {  // after ~4e9 units: start over
      std::fill(flat_.begin(), flat_.end(), Slot{});
      hashed_.clear();
      next_base_ = 0;
    }
    const uint32_t base = next_base_;
    next_base_ += uint32_t(units);
    return base;
  }

 private:
  // Slow path of at(): ids beyond the array so far.
  Slot& grow_to(uint64_t id) {
    if (id >= (uint64_t(1) << 26)) return hashed_[id];
    flat_.resize(std::min(size_t(id) + 1 + size_t(id) / 2, size_t(1) << 26));
    flat_data_ = flat_.data();  // the hot path reads these, not the vector's own fields
    flat_size_ = flat_.size();
    return flat_[size_t(id)];
  }
  Slot* flat_data_ = nullptr;
  size_t flat_size_ = 0;
  std::vector<Slot> flat_;
  std::unordered_map<uint64_t, Slot> hashed_;
  uint32_t next_base_ = 0;
};

NeedListsScratch::NeedListsScratch() : stamps_(std::make_unique<Stamps>()) {}
NeedListsScratch::~NeedListsScratch() = default;

uint64_t subcube_grid_count(const pb::TraceHeader& header, uint32_t edge) {
  const uint64_t dims[3] = {header.volume().dim_x(), header.volume().dim_y(), header.volume().dim_z()};
  if (edge < 2) return 0;
  uint64_t cells = 1;
  for (uint64_t d : dims) cells *= (d + edge - 1) / edge;
  return cells;
}

namespace {

// Where need_pass puts a unit's entries: `entries` holds them from entry_begin() on while the unit is
// passed (the pass updates an entry through its index there); end_unit(slice) then takes the unit.
// Into the frame's vectors (compute_need_lists):
struct IntoFrame {
  FrameTrace& t;
  FrameVector<NeedEntry>& entries;
  explicit IntoFrame(FrameTrace& frame) : t(frame), entries(frame.need) {}
  size_t entry_begin() const { return entries.size(); }
  void end_unit(uint32_t slice, size_t begin) {
    t.need_units.push_back(NeedUnit{slice, uint32_t(begin), uint32_t(entries.size() - begin)});
  }
};

// The NeedLists message's six columns, unit by unit: the one statement of their coding (FORMAT.md §5
// "Need lists"; trace.proto NeedLists), for encode_need_lists and compute_encoded_need_lists.
class NeedColumns {
 public:
  explicit NeedColumns(std::string (&c)[6])
      : columns_(c), slice_(c[0]), count_(c[1]), id_(c[2]), first_(c[3]), row_span_(c[4]), last_(c[5]) {
    for (std::string& column : c) column.clear();
  }
  void add_unit(uint32_t slice, const NeedEntry* entries, size_t n) {
    slice_.put(slice - previous_slice_);
    previous_slice_ = slice;
    count_.put(n);
    uint64_t previous_first = 0;  // restarts per unit (first is nondecreasing within one)
    for (const NeedEntry* e = entries; e != entries + n; ++e) {
      id_.put(trace_detail::wire::zigzag64(int64_t(e->id - previous_id_)));  // across units
      previous_id_ = e->id;
      first_.put(e->first - previous_first);
      previous_first = e->first;
      row_span_.put(e->row_span);
      last_.put(e->last);
    }
  }
  // The message into out: the frame number, then the columns in field-number order (an empty one is
  // absent; segment_rows 0 is the default and absent too).
  void finish(uint64_t frame, std::string& out) {
    for (trace_detail::wire::VarintWriter* w : {&slice_, &count_, &id_, &first_, &row_span_, &last_}) w->flush();
    size_t bytes = 32;
    for (const std::string& c : columns_) bytes += c.size() + 16;
    if (out.capacity() < bytes) {  // one buffer for the frame, room for a larger next one
      out.clear();
      out.reserve(bytes + bytes / 2);
    }
    trace_detail::wire::Encoder e(out);
    e.scalar(nf::kFrame, frame);
    const int fields[6] = {nf::kUnitSlice, nf::kUnitEntries, nf::kEntryId, nf::kEntryFirst, nf::kEntryRowSpan, nf::kEntryLast};
    for (int i = 0; i < 6; ++i) e.encoded_column(fields[i], columns_[i]);
  }

 private:
  std::string (&columns_)[6];
  trace_detail::wire::VarintWriter slice_, count_, id_, first_, row_span_, last_;
  uint32_t previous_slice_ = 0;
  uint64_t previous_id_ = 0;
};

// Straight into the columns (compute_encoded_need_lists): a unit's entries live in a small reused vector
// only until the unit ends, so the frame's entries (24 bytes each, ~280 MB for a 512^3 paper frame)
// never exist at once.
struct IntoColumns {
  FrameVector<NeedEntry>& entries;  // the unit's
  NeedColumns& columns;
  size_t entry_begin() {
    entries.clear();
    return 0;
  }
  void end_unit(uint32_t slice, size_t) { columns.add_unit(slice, entries.data(), entries.size()); }
};

// The one pass of compute_need_lists and compute_encoded_need_lists over t's rows and touches.
template <class Sink>
void need_pass(const FrameTrace& t, NeedListsScratch::Stamps& stamps, pb::FrameSummary* summary, Sink& sink);

}  // namespace

void compute_need_lists(FrameTrace& t, NeedListsScratch* scratch, pb::FrameSummary* summary) {
  NeedListsScratch local;
  NeedListsScratch::Stamps& stamps = *(scratch ? scratch : &local)->stamps_;
  t.need_units.clear();
  t.need.clear();
  // Sized once instead of growing (and copying, into fresh pages) through the frame: exactly, from the
  // summary cut for slices when the frame has one; else from the bounds (a unit per row at most, an
  // entry per touch), with room for a larger next frame. Room never written costs nothing (a large
  // allocation is its own mapping, its untouched pages are never faulted in).
  const pb::FrameSummary* counted = t.info.has_summary() && t.info.summary().segment_rows() == 0 ? &t.info.summary() : nullptr;
  if (counted) {
    uint64_t entries = 0;
    for (uint32_t n : counted->unit_need()) entries += n;
    t.need_units.reserve(size_t(summary_unit_count(*counted)));
    t.need.reserve(size_t(entries));
  } else {
    auto reserve_room = [](auto& v, size_t n) {
      if (v.capacity() < n) v.reserve(n + n / 2);
    };
    reserve_room(t.need_units, t.rows.size());
    reserve_room(t.need, t.touches.size());
  }
  IntoFrame sink(t);
  need_pass(t, stamps, summary, sink);
  t.has_need = true;
}

void compute_encoded_need_lists(const FrameTrace& t, NeedListsScratch* scratch, pb::FrameSummary* summary,
                                std::string& out) {
  NeedListsScratch local;
  NeedListsScratch& k = scratch ? *scratch : local;
  std::string (&c)[6] = k.columns_;
  NeedColumns columns(c);
  // Room for the bounds (an entry per touch, a unit per row; a few bytes per value), kept for the next
  // frame: a column that grows by doubling would copy itself into fresh pages at every step, while room
  // never written costs nothing (a large allocation is its own mapping).
  const size_t touches = t.touches.size(), rows = t.rows.size();
  const size_t room[6] = {2 * rows, 3 * rows, 3 * touches, 3 * touches, touches, 3 * touches};
  for (int i = 0; i < 6; ++i)
    if (c[i].capacity() < room[i]) c[i].reserve(room[i]);
  IntoColumns sink{k.unit_entries_, columns};
  need_pass(t, *k.stamps_, summary, sink);
  columns.finish(t.info.frame(), out);
}

namespace {

template <class Sink>
void need_pass(const FrameTrace& t, NeedListsScratch::Stamps& stamps, pb::FrameSummary* summary, Sink& sink) {
  FrameVector<NeedEntry>& entries = sink.entries;
  if (summary) {
    summary->Clear();
    summary->set_segment_rows(0);
    summary->set_age_bins(kSummaryAgeBins);
  }
  // Units are the slices with samples; the rows' slices never decrease, so a frame has at most as
  // many units as distinct slices, and at most as many as rows.
  const uint32_t base = stamps.begin_frame(t.rows.size());
  uint64_t distinct = 0;
  uint32_t units = 0;
  size_t r = 0;
  while (r < t.rows.size()) {
    if (t.rows[r].sample_count == 0) {  // rows without samples belong to no unit (as in the summary)
      ++r;
      continue;
    }
    const uint32_t slice = t.rows[r].slice, stamp = base + units + 1;
    ++units;
    const size_t entry_begin = sink.entry_begin();
    uint64_t ord = 0;    // unit ordinal of the row's first sample
    uint32_t row = 0;    // the row's index among the unit's rows with samples
    // The summary's counts of the unit (compute_frame_summary's, from the same entries: a unit's entries
    // are its touches that are the first of their sub-cube in the unit, in touch order)
    uint64_t touches = 0, parity[kSummaryParityCounts] = {0, 0, 0, 0, 0, 0};
    uint32_t new_groups = 0, runs = 0;
    uint32_t age[kSummaryAgeBins] = {}, stride[kSummaryStrideBins] = {};
    bool have_new = false;
    uint64_t previous_new = 0;
    uint64_t group_first = UINT64_MAX;  // new sample groups: bin-0 needs of one sample (unit ordinal)
    for (; r < t.rows.size() && t.rows[r].slice == slice; ++r) {
      const RowRecord& rec = t.rows[r];
      if (rec.sample_count == 0) continue;
      const SubcubeTouch* touch = t.touches.data() + rec.touch_begin;
      if (!summary) {
        for (uint32_t k = 0; k < rec.touch_count; ++k) {
          NeedListsScratch::Stamps::Slot& s = stamps.at(touch[k].id);
          const uint64_t at = ord + touch[k].ordinal;
          if (s.stamp != stamp) {
            s.stamp = stamp, s.entry = uint32_t(entries.size()), s.row = row;
            entries.push_back(NeedEntry{.first = at, .last = 0, .id = touch[k].id, .row_span = 0});
          } else if (s.row != row) {  // a row lists a sub-cube once, at its first touch in the row
            NeedEntry& e = entries[s.entry];
            e.row_span += row - s.row;
            e.last = at - e.first;
            s.row = row;
          }
        }
      } else {
        for (uint32_t k = 0; k < rec.touch_count; ++k) {
          NeedListsScratch::Stamps::Slot& s = stamps.at(touch[k].id);
          const uint64_t at = ord + touch[k].ordinal;
          if (s.stamp != stamp) {
            // The summary's history of the sub-cube: units of this frame are stamps above base, the
            // previous unit's stamp is stamp - 1; a run of consecutive units began at run_start.
            const uint32_t previous = s.stamp;
            if (previous <= base) ++distinct;
            if (!(previous > base && previous == stamp - 1)) s.run_start = stamp;
            const uint32_t a = stamp - s.run_start;
            ++age[std::min(a, kSummaryAgeBins - 1)];
            if (a == 0) {
              const uint64_t id = touch[k].id;
              if (at != group_first) {
                ++new_groups;
                group_first = at;
              }
              if (have_new) {
                const uint64_t d = id > previous_new ? id - previous_new : previous_new - id;
                ++stride[std::min(summary_detail::floor_log2(d), kSummaryStrideBins - 1)];
              }
              have_new = true;
              previous_new = id;
            }
            s.stamp = stamp, s.entry = uint32_t(entries.size()), s.row = row;
            entries.push_back(NeedEntry{.first = at, .last = 0, .id = touch[k].id, .row_span = 0});
          } else if (s.row != row) {
            NeedEntry& e = entries[s.entry];
            e.row_span += row - s.row;
            e.last = at - e.first;
            s.row = row;
          }
        }
        touches += rec.touch_count;
        if (t.has_voxels) {
          for (uint32_t k = 0; k < rec.run_count; ++k) {
            const ColumnRun& run = t.runs[rec.run_begin + k];
            for (int a = 0; a < 3; ++a) {
              const int64_t first = rec.p0[a] + int64_t(run.begin) * rec.step[a];
              summary_detail::add_parity_changes(first, rec.step[a], run.length, &parity[2 * a], &parity[2 * a + 1]);
            }
          }
          runs += rec.run_count;
        }
      }
      ord += rec.sample_count;
      ++row;
    }
    const uint32_t entry_count = uint32_t(entries.size() - entry_begin);
    sink.end_unit(slice, entry_begin);
    if (summary) {
      summary->add_unit_slice(slice);
      summary->add_unit_samples(ord);
      summary->add_unit_rows(row);
      summary->add_unit_touches(touches);
      summary->add_unit_need(entry_count);
      summary->add_unit_new_groups(new_groups);
      for (uint32_t b : age) summary->add_need_age(b);
      for (uint32_t b : stride) summary->add_need_stride(b);
      if (t.has_voxels) {
        for (uint64_t c : parity) summary->add_parity_changes(c);
        summary->add_unit_runs(runs);
      }
    }
  }
  if (summary) summary->set_distinct_subcubes(distinct);
}

}  // namespace

namespace {
// The FRAME_INFO summary when it is cut for slices (the Need lists' work units), else null.
const pb::FrameSummary* slice_summary(const pb::FrameInfo& info) {
  return info.has_summary() && info.summary().segment_rows() == 0 ? &info.summary() : nullptr;
}
}  // namespace

void check_need_counts(uint64_t units, uint64_t entries, const pb::FrameInfo& info, const std::string& file) {
  auto fail = [&](const char* field, const std::string& problem) {
    throw Error(file, "frame " + std::to_string(info.frame()) + ": need." + field, problem);
  };
  if (const pb::FrameSummary* s = slice_summary(info)) {
    if (units != summary_unit_count(*s))
      fail("unit_slice", std::to_string(units) + " work units, the FRAME_INFO summary has " +
                             std::to_string(summary_unit_count(*s)));
    uint64_t need = 0;
    for (uint32_t n : s->unit_need()) need += n;
    if (entries != need)
      fail("unit_entries", std::to_string(entries) + " entries, the FRAME_INFO summary's unit_need sums to " +
                               std::to_string(need));
    return;
  }
  // without a summary, the frame's counts bound them: a unit has a row, an entry is a distinct touch of its unit
  if (units > info.row_count())
    fail("unit_slice", std::to_string(units) + " work units, the frame has " + std::to_string(info.row_count()) + " rows");
  if (info.has_subcube_touch_count() && entries > info.subcube_touch_count())
    fail("unit_entries", std::to_string(entries) + " entries, the frame has " +
                             std::to_string(info.subcube_touch_count()) + " sub-cube touches");
}

void validate_need_lists(const FrameTrace& t, const pb::FrameInfo& info, uint64_t subcube_count,
                         const std::string& file) {
  // The place is built only on failure: this runs per entry on every read.
  int64_t unit = -1, entry = -1;
  auto fail = [&](const char* field, const std::string& problem) {
    std::string where;
    if (unit >= 0) where = " (work unit " + std::to_string(unit) + (entry >= 0 ? ", entry " + std::to_string(entry) : "") + ")";
    throw Error(file, "frame " + std::to_string(info.frame()) + ": need." + field, problem + where);
  };
  const pb::FrameSummary* s = slice_summary(info);
  const uint64_t units = t.need_units.size();
  check_need_counts(units, t.need.size(), info, file);
  std::vector<uint32_t> seen(subcube_count <= (uint64_t(1) << 26) ? size_t(subcube_count) : 0, 0);
  std::unordered_map<uint64_t, uint32_t> seen_hashed;
  uint64_t entries = 0;
  for (uint64_t w = 0; w < units; ++w) {
    const NeedUnit& u = t.need_units[size_t(w)];
    unit = int64_t(w);
    entry = -1;
    if (w > 0 && u.slice <= t.need_units[size_t(w - 1)].slice)
      fail("unit_slice", "slice " + std::to_string(u.slice) + " after slice " +
                             std::to_string(t.need_units[size_t(w - 1)].slice) + ": slices must increase");
    if (u.entry_begin != entries || uint64_t(u.entry_begin) + u.entry_count > t.need.size())
      fail("unit_entries", "entries out of range");
    entries += u.entry_count;
    // without a summary the bounds are the frame's (a unit has at most all its samples and rows)
    uint64_t samples = info.sample_count(), rows = info.row_count();
    if (s) {
      if (u.slice != s->unit_slice(int(w)))
        fail("unit_slice", "slice " + std::to_string(u.slice) + ", the FRAME_INFO summary's unit is slice " +
                               std::to_string(s->unit_slice(int(w))));
      if (u.entry_count != s->unit_need(int(w)))
        fail("unit_entries", std::to_string(u.entry_count) + " entries, the FRAME_INFO summary's unit_need is " +
                                 std::to_string(s->unit_need(int(w))));
      samples = s->unit_samples(int(w));
      rows = s->unit_rows(int(w));
    }
    uint64_t previous_first = 0;
    const NeedEntry* const x = t.need.data() + u.entry_begin;
    const uint32_t stamp = uint32_t(w + 1);
    for (uint32_t k = 0; k < u.entry_count; ++k) {
      const NeedEntry& e = x[k];
      // every condition evaluated (& not &&: no branch per condition); samples - first may wrap when
      // first >= samples, which the condition before it already fails
      const bool ok = (e.id < subcube_count) & (e.first >= previous_first) & (e.first < samples) &
                      (e.last < samples - e.first) & (uint64_t(e.row_span) < rows) &
                      ((e.last == 0) == (e.row_span == 0)) & (e.last >= e.row_span);
      if (ok) {
        uint32_t& mark = seen.empty() ? seen_hashed[e.id] : seen[size_t(e.id)];
        if (mark != stamp) {
          mark = stamp;
          previous_first = e.first;
          continue;
        }
      }
      entry = k;  // the failing entry: say why, in the documented order of the checks
      if (e.id >= subcube_count)
        fail("entry_id", "sub-cube " + std::to_string(e.id) + " outside the grid of " + std::to_string(subcube_count));
      if (ok) fail("entry_id", "sub-cube " + std::to_string(e.id) + " listed twice");
      if (e.first < previous_first) fail("entry_first", "decreases");
      if (e.first >= samples)
        fail("entry_first", std::to_string(e.first) + " is not below the unit's " + std::to_string(samples) + " samples");
      if (e.last >= samples - e.first)
        fail("entry_last", "first + last = " + std::to_string(e.first) + " + " + std::to_string(e.last) +
                               " is not below the unit's " + std::to_string(samples) + " samples");
      if (rows == 0 || e.row_span > rows - 1)
        fail("entry_row_span", std::to_string(e.row_span) + " exceeds the unit's " + std::to_string(rows) + " rows - 1");
      fail("entry_last", std::to_string(e.last) + " for a row span of " + std::to_string(e.row_span) +
                             " (0 exactly when the span is 0, else at least one sample per row)");
    }
  }
  unit = entry = -1;
  if (entries != t.need.size())
    fail("unit_entries", "sum to " + std::to_string(entries) + ", " + std::to_string(t.need.size()) + " entries are stored");
}

namespace trace_detail {

void encode_need_lists(const FrameTrace& t, std::string& out) {
  std::string c[6];
  NeedColumns columns(c);
  for (const NeedUnit& u : t.need_units) columns.add_unit(u.slice, t.need.data() + u.entry_begin, u.entry_count);
  columns.finish(t.info.frame(), out);
}

namespace {

// Calls f(v) for each varint of a column, in order (one tight loop per column: the four entry
// columns are decoded one after the other, not interleaved). Message::parse checked the column
// well-formed: no varint runs past its part's end.
template <class F>
void for_each_varint(const wire::Column& c, F&& f) {
  for (const auto& [begin, end] : c.parts) {
    const uint8_t* p = begin;
    while (p < end) {
      uint64_t v = *p++;
      if (v >= 0x80) {  // most values of the lists take one or two bytes
        v = (v & 0x7f) | uint64_t(*p & 0x7f) << 7;
        if (*p++ >= 0x80) {
          int shift = 14;
          uint8_t b;
          do {
            b = *p++;
            if (shift < 64) v |= uint64_t(b & 0x7f) << shift;
            shift += 7;
          } while (b & 0x80);
        }
      }
      f(v);
    }
  }
}

}  // namespace

const char* decode_need_lists(Bytes bytes, const pb::FrameInfo& info, const std::string& file, FrameTrace& t,
                              uint64_t* frame) {
  wire::Message m;
  const uint8_t* p = reinterpret_cast<const uint8_t*>(bytes.data);
  if (const char* why = m.parse(p, p + bytes.size)) return why;
  *frame = m.scalar[nf::kFrame];
  if (m.scalar[nf::kSegmentRows] != 0) return "segment_rows is not 0 (this reader reads Need lists cut for slices)";
  const uint64_t units = m.column[nf::kUnitSlice].count, entries = m.column[nf::kEntryId].count;
  if (m.column[nf::kUnitEntries].count != units) return "unit columns have different lengths";
  if (m.column[nf::kEntryFirst].count != entries || m.column[nf::kEntryRowSpan].count != entries ||
      m.column[nf::kEntryLast].count != entries)
    return "entry columns have different lengths";
  if (units > std::numeric_limits<uint32_t>::max() || entries > std::numeric_limits<uint32_t>::max())
    return "too many units or entries";
  // Before anything is sized from the columns: their lengths against what FRAME_INFO declares, so a
  // payload of zeros that decompresses to 2 GiB cannot make the reader allocate 16 GiB of entries.
  check_need_counts(units, entries, info, file);
  t.need_units.resize(size_t(units));
  {
    uint64_t slice = 0;
    NeedUnit* u = t.need_units.data();
    bool ok = true;
    for_each_varint(m.column[nf::kUnitSlice], [&](uint64_t d) {
      slice += d;
      ok &= slice <= std::numeric_limits<uint32_t>::max() && d <= std::numeric_limits<uint32_t>::max();
      (u++)->slice = uint32_t(slice);
    });
    if (!ok) return "unit slices out of range";
  }
  {
    uint64_t total = 0;
    NeedUnit* u = t.need_units.data();
    bool ok = true;
    for_each_varint(m.column[nf::kUnitEntries], [&](uint64_t n) {
      ok &= n <= entries - std::min(total, entries);
      u->entry_begin = uint32_t(total);
      (u++)->entry_count = uint32_t(n);
      total += std::min(n, entries);
    });
    if (!ok) return "unit entry counts out of range";
    if (total != entries) return "unit entry counts do not sum to the stored entries";
  }
  t.need.resize(size_t(entries));
  NeedEntry* const e = t.need.data();
  {
    uint64_t id = 0, wide = 0;
    NeedEntry* x = e;
    for_each_varint(m.column[nf::kEntryId], [&](uint64_t z) {
      id += uint64_t(wire::unzigzag64(z));
      wide |= id >> 32;
      (x++)->id = uint32_t(id);
    });
    if (wide) return "entry_id beyond 32 bits (this reader holds grids of up to 2^32 sub-cubes)";
  }
  {
    // first is a delta within its unit: restart at each unit's first entry
    const NeedUnit* u = t.need_units.data();
    uint64_t first = 0, left = units ? u->entry_count : 0;
    NeedEntry* x = e;
    bool ok = true;
    for_each_varint(m.column[nf::kEntryFirst], [&](uint64_t step) {
      while (left == 0) first = 0, left = (++u)->entry_count;
      --left;
      ok &= step <= std::numeric_limits<uint64_t>::max() - first;
      (x++)->first = first += step;
    });
    if (!ok) return "entry_first overflows";
  }
  {
    NeedEntry* x = e;
    uint64_t wide = 0;
    for_each_varint(m.column[nf::kEntryRowSpan], [&](uint64_t span) {
      wide |= span >> 32;
      (x++)->row_span = uint32_t(span);
    });
    if (wide) return "entry_row_span out of range";
  }
  {
    NeedEntry* x = e;
    for_each_varint(m.column[nf::kEntryLast], [&](uint64_t last) { (x++)->last = last; });
  }
  t.has_need = true;
  return nullptr;
}

}  // namespace trace_detail
}  // namespace volmem
