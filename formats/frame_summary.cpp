// FRAME_INFO summary (frame_summary.h; byte layout and meaning in FORMAT.md §5 and trace.proto).
#include "frame_summary.h"

#include <algorithm>
#include <unordered_map>
#include <vector>

#include "status.h"

namespace volmem {
namespace {

// Per sub-cube: the last work unit that needed it and the unit its current run began at. A flat array
// indexed by id when the grid is small enough (8 bytes per sub-cube, at most 512 MiB), else a hash map
// (only for grids beyond 2^26 sub-cubes, far above the sizes volmem renders).
class NeedHistory {
 public:
  static constexpr uint32_t kNever = UINT32_MAX;
  explicit NeedHistory(uint64_t id_count) {
    if (id_count <= (uint64_t(1) << 26)) flat_.assign(id_count, Entry{});
  }
  struct Entry {
    uint32_t last = kNever, run_start = 0;
  };
  Entry& at(uint64_t id) { return flat_.empty() ? hashed_[id] : flat_[id]; }

 private:
  std::vector<Entry> flat_;
  std::unordered_map<uint64_t, Entry> hashed_;
};

}  // namespace

namespace summary_detail {

uint32_t floor_log2(uint64_t d) { return 63 - uint32_t(__builtin_clzll(d)); }

// Changes of the even-parity voxel (b+1)>>1 and the odd one b>>1 along one axis over one run of
// `length` samples starting at fixed-point `first` with fixed-point `step`. b advances by at most 2
// per sample when |step| < 2 voxels, so each candidate changes at most once per sample and the count
// is the difference of its end values; from 2 voxels on, both change at every sample.
void add_parity_changes(int64_t first, int64_t step, uint32_t length, uint64_t* even, uint64_t* odd) {
  if (length < 2) return;
  const int64_t last = first + int64_t(length - 1) * step;
  if (step >= 2 * kFixedOne || step <= -2 * kFixedOne) {
    *even += length - 1;
    *odd += length - 1;
    return;
  }
  const int64_t b0 = first >> kFracBits, b1 = last >> kFracBits;
  auto dist = [](int64_t a, int64_t b) { return uint64_t(a > b ? a - b : b - a); };
  *even += dist((b0 + 1) >> 1, (b1 + 1) >> 1);
  *odd += dist(b0 >> 1, b1 >> 1);
}

}  // namespace summary_detail

namespace {
using summary_detail::add_parity_changes;
using summary_detail::floor_log2;

// Rows of each work unit in render order: slices (contiguous row ranges), or (segment, slice) pairs
// segment-major (a stable counting sort by segment keeps slice-major, v-ascending order within one).
std::vector<uint32_t> rows_in_unit_order(const FrameTrace& t, uint32_t segment_rows) {
  std::vector<uint32_t> order;
  order.reserve(t.rows.size());
  if (segment_rows == 0) {
    for (uint32_t r = 0; r < t.rows.size(); ++r)
      if (t.rows[r].sample_count) order.push_back(r);
    return order;
  }
  uint32_t segments = 0;
  for (const RowRecord& row : t.rows) segments = std::max(segments, row.v / segment_rows + 1);
  std::vector<uint32_t> start(size_t(segments) + 1, 0);
  for (const RowRecord& row : t.rows)
    if (row.sample_count) ++start[row.v / segment_rows + 1];
  for (uint32_t s = 0; s < segments; ++s) start[s + 1] += start[s];
  order.assign(start.back(), 0);
  for (uint32_t r = 0; r < t.rows.size(); ++r)
    if (t.rows[r].sample_count) order[start[t.rows[r].v / segment_rows]++] = r;
  return order;
}

}  // namespace

pb::FrameSummary compute_frame_summary(const FrameTrace& t, uint32_t segment_rows) {
  pb::FrameSummary s;
  s.set_segment_rows(segment_rows);
  s.set_age_bins(kSummaryAgeBins);
  uint64_t id_count = 0;
  for (const SubcubeTouch& touch : t.touches) id_count = std::max(id_count, uint64_t(touch.id) + 1);
  NeedHistory history(id_count);
  const std::vector<uint32_t> order = rows_in_unit_order(t, segment_rows);

  uint64_t distinct = 0;
  uint32_t unit = 0;
  size_t i = 0;
  while (i < order.size()) {
    const RowRecord& head = t.rows[order[i]];
    const uint32_t slice = head.slice, segment = segment_rows ? head.v / segment_rows : 0;
    s.add_unit_slice(slice);
    if (segment_rows) s.add_unit_segment(segment);
    uint64_t samples = 0, touches = 0, parity[kSummaryParityCounts] = {0, 0, 0, 0, 0, 0};
    uint32_t rows = 0, need = 0, new_groups = 0, runs = 0;
    uint32_t age[kSummaryAgeBins] = {}, stride[kSummaryStrideBins] = {};
    bool have_new = false;
    uint64_t previous_new = 0;
    for (; i < order.size(); ++i) {
      const RowRecord& row = t.rows[order[i]];
      if (row.slice != slice || (segment_rows && row.v / segment_rows != segment)) break;
      samples += row.sample_count;
      touches += row.touch_count;
      ++rows;
      uint32_t group_ordinal = UINT32_MAX;  // new sample groups: bin-0 needs of one (row, ordinal)
      for (uint32_t k = 0; k < row.touch_count; ++k) {
        const SubcubeTouch& touch = t.touches[row.touch_begin + k];
        NeedHistory::Entry& e = history.at(touch.id);
        if (e.last == unit) continue;  // already in Need(unit)
        if (e.last == NeedHistory::kNever) ++distinct;
        const bool continues = unit > 0 && e.last == unit - 1;
        if (!continues) e.run_start = unit;
        e.last = unit;
        ++need;
        const uint32_t a = unit - e.run_start;
        ++age[std::min(a, kSummaryAgeBins - 1)];
        if (a != 0) continue;
        if (touch.ordinal != group_ordinal) {
          ++new_groups;
          group_ordinal = touch.ordinal;
        }
        if (have_new) {
          const uint64_t d = touch.id > previous_new ? touch.id - previous_new : previous_new - touch.id;
          ++stride[std::min(floor_log2(d), kSummaryStrideBins - 1)];
        }
        have_new = true;
        previous_new = touch.id;
      }
      if (t.has_voxels) {
        for (uint32_t k = 0; k < row.run_count; ++k) {
          const ColumnRun& run = t.runs[row.run_begin + k];
          for (int a = 0; a < 3; ++a) {
            const int64_t first = row.p0[a] + int64_t(run.begin) * row.step[a];
            add_parity_changes(first, row.step[a], run.length, &parity[2 * a], &parity[2 * a + 1]);
          }
        }
        runs += row.run_count;
      }
    }
    s.add_unit_samples(samples);
    s.add_unit_rows(rows);
    s.add_unit_touches(touches);
    s.add_unit_need(need);
    s.add_unit_new_groups(new_groups);
    for (uint32_t b : age) s.add_need_age(b);
    for (uint32_t b : stride) s.add_need_stride(b);
    if (t.has_voxels) {
      for (uint64_t c : parity) s.add_parity_changes(c);
      s.add_unit_runs(runs);
    }
    ++unit;
  }
  s.set_distinct_subcubes(distinct);
  return s;
}

namespace {
void validate_summary(const pb::FrameInfo& info, const pb::FrameSummary& s, const std::string& frame,
                      const std::string& file) {
  auto fail = [&](const std::string& field, const std::string& problem) { throw Error(file, frame + field, problem); };
  const uint64_t units = summary_unit_count(s);
  if (s.age_bins() < 1 || s.age_bins() > 64) fail("age_bins", std::to_string(s.age_bins()) + " is not in 1..64");
  auto expect_size = [&](const char* field, int size, uint64_t per_unit) {
    if (uint64_t(size) != units * per_unit)
      fail(field, std::to_string(size) + " values for " + std::to_string(units) + " work units (expected " +
                      std::to_string(units * per_unit) + ")");
  };
  expect_size("unit_slice", s.unit_slice_size(), 1);
  expect_size("unit_segment", s.unit_segment_size(), s.segment_rows() ? 1 : 0);
  expect_size("unit_rows", s.unit_rows_size(), 1);
  expect_size("unit_touches", s.unit_touches_size(), 1);
  expect_size("unit_need", s.unit_need_size(), 1);
  expect_size("unit_new_groups", s.unit_new_groups_size(), 1);
  expect_size("need_age", s.need_age_size(), s.age_bins());
  expect_size("need_stride", s.need_stride_size(), kSummaryStrideBins);
  const bool parity = s.parity_changes_size() > 0;
  expect_size("parity_changes", s.parity_changes_size(), parity ? kSummaryParityCounts : 0);
  expect_size("unit_runs", s.unit_runs_size(), parity ? 1 : 0);
  uint64_t samples = 0, rows = 0, touches = 0, need = 0;
  for (uint64_t w = 0; w < units; ++w) {
    const std::string at = " (work unit " + std::to_string(w) + ")";
    const int k = int(w);
    if (s.unit_rows(k) == 0 || s.unit_samples(k) < s.unit_rows(k))
      fail("unit_samples", std::to_string(s.unit_samples(k)) + " samples in " + std::to_string(s.unit_rows(k)) +
                               " rows" + at + ": every row of a unit has a sample");
    if (s.unit_need(k) > s.unit_touches(k))
      fail("unit_need", std::to_string(s.unit_need(k)) + " distinct sub-cubes exceed the unit's " +
                            std::to_string(s.unit_touches(k)) + " touches" + at);
    uint64_t aged = 0;
    for (uint32_t b = 0; b < s.age_bins(); ++b) aged += s.need_age(int(w * s.age_bins() + b));
    if (aged != s.unit_need(k))
      fail("need_age", "bins sum to " + std::to_string(aged) + ", unit_need is " + std::to_string(s.unit_need(k)) + at);
    const uint64_t fresh = s.need_age(int(w * s.age_bins()));
    if (s.unit_new_groups(k) > fresh || (fresh > 0 && s.unit_new_groups(k) == 0))
      fail("unit_new_groups", std::to_string(s.unit_new_groups(k)) + " groups for " + std::to_string(fresh) +
                                  " first needs" + at);
    uint64_t strides = 0;
    for (uint32_t b = 0; b < kSummaryStrideBins; ++b) strides += s.need_stride(int(w * kSummaryStrideBins + b));
    if (strides != (fresh ? fresh - 1 : 0))
      fail("need_stride", "bins sum to " + std::to_string(strides) + ", expected " +
                              std::to_string(fresh ? fresh - 1 : 0) + " (first needs - 1)" + at);
    if (parity) {
      for (uint32_t c = 0; c < kSummaryParityCounts; ++c)
        if (s.parity_changes(int(w * kSummaryParityCounts + c)) > s.unit_samples(k))
          fail("parity_changes", std::to_string(s.parity_changes(int(w * kSummaryParityCounts + c))) +
                                     " changes exceed the unit's " + std::to_string(s.unit_samples(k)) + " samples" + at);
      if (s.unit_runs(k) < s.unit_rows(k) || s.unit_runs(k) > s.unit_samples(k))
        fail("unit_runs", std::to_string(s.unit_runs(k)) + " runs for " + std::to_string(s.unit_rows(k)) + " rows and " +
                              std::to_string(s.unit_samples(k)) + " samples" + at);
    }
    samples += s.unit_samples(k);
    rows += s.unit_rows(k);
    touches += s.unit_touches(k);
    need += s.unit_need(k);
  }
  if (samples != info.sample_count())
    fail("unit_samples", "sums to " + std::to_string(samples) + ", the frame has " + std::to_string(info.sample_count()) +
                             " samples");
  if (rows > info.row_count())
    fail("unit_rows", "sums to " + std::to_string(rows) + ", the frame has " + std::to_string(info.row_count()) + " rows");
  if (info.has_subcube_touch_count() && touches != info.subcube_touch_count())
    fail("unit_touches", "sums to " + std::to_string(touches) + ", the frame has " +
                             std::to_string(info.subcube_touch_count()) + " touches");
  if (s.distinct_subcubes() > need)
    fail("distinct_subcubes", std::to_string(s.distinct_subcubes()) + " exceeds the units' needs (" +
                                  std::to_string(need) + ")");
}
}  // namespace

bool segments_cut_slices(const pb::FrameInfo& info, uint32_t segment_rows) {
  return segment_rows > 0 && segment_rows < info.geometry().grid_height();
}

namespace {
// Segment summary i of info: its segment_rows must cut the slices; then the checks of any summary.
void validate_segment_summary(const pb::FrameInfo& info, int i, const std::string& file) {
  const pb::FrameSummary& s = info.segment_summaries(i);
  const std::string place = "frame " + std::to_string(info.frame()) + ": segment_summaries[" + std::to_string(i) + "].";
  if (!segments_cut_slices(info, s.segment_rows()))
    throw Error(file, place + "segment_rows", std::to_string(s.segment_rows()) + " is not in 1.." +
                                                  std::to_string(info.geometry().grid_height()) +
                                                  "-1 (the slice grid's height; taller segments are slices)");
  validate_summary(info, s, place, file);
}
}  // namespace

void validate_frame_summary(const pb::FrameInfo& info, const std::string& file) {
  const std::string frame = "frame " + std::to_string(info.frame()) + ": ";
  if (info.has_summary()) validate_summary(info, info.summary(), frame + "summary.", file);
  for (int i = 0; i < info.segment_summaries_size(); ++i) {
    const uint32_t rows = info.segment_summaries(i).segment_rows();
    for (int k = 0; k < i; ++k)
      if (info.segment_summaries(k).segment_rows() == rows)
        throw Error(file, frame + "segment_summaries[" + std::to_string(i) + "].segment_rows",
                    std::to_string(rows) + " repeats segment_summaries[" + std::to_string(k) + "]");
    validate_segment_summary(info, i, file);
  }
}

void validate_frame_summary(const pb::FrameInfo& info, const pb::FrameSummary& summary, const std::string& file) {
  if (&summary == &info.summary()) {
    validate_summary(info, summary, "frame " + std::to_string(info.frame()) + ": summary.", file);
    return;
  }
  for (int i = 0; i < info.segment_summaries_size(); ++i) {
    if (&summary == &info.segment_summaries(i)) {
      validate_segment_summary(info, i, file);
      return;
    }
  }
  throw Error(file, "frame " + std::to_string(info.frame()), "internal: the summary to validate is not the frame's");
}

const pb::FrameSummary* recorded_summary_for(const pb::FrameInfo& info, uint32_t segment_rows) {
  if (!segments_cut_slices(info, segment_rows)) return info.has_summary() ? &info.summary() : nullptr;
  for (const pb::FrameSummary& s : info.segment_summaries())
    if (s.segment_rows() == segment_rows) return &s;
  return nullptr;
}

}  // namespace volmem
