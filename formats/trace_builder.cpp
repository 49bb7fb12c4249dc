// FrameBuilder: a plain list of sample positions -> an exact FrameTrace (trace_builder.h).
// Rows are checked against the positions they must decode to, so a foreign renderer's trace is exact
// even when its positions are not arithmetic progressions (the row is then split into several records).
#include "trace_builder.h"

#include <algorithm>
#include <cstdlib>
#include <string>

#include "status.h"

namespace volmem {
namespace {

[[noreturn]] void bad_sample(uint64_t k, const std::string& problem) {
  throw Error("", "sample " + std::to_string(k), problem);
}

// step such that b = a + dc*step exactly on every axis, or false.
bool exact_step(const int64_t a[3], const int64_t b[3], int64_t dc, int64_t step[3]) {
  if (dc <= 0) return false;
  for (int i = 0; i < 3; ++i) {
    const int64_t d = b[i] - a[i];
    if (d % dc != 0) return false;
    step[i] = d / dc;
  }
  return true;
}

// p0 = p - column*step of a row, if it is small enough (|p0| < 2^62) that the decoder's int64
// arithmetic p0 + c*step never overflows for the row's own columns (whose positions are < 2^47).
bool row_origin(const int64_t p[3], int64_t column, const int64_t step[3], int64_t p0[3]) {
  constexpr __int128 kLimit = __int128(1) << 62;
  for (int a = 0; a < 3; ++a) {
    const __int128 v = __int128(p[a]) - __int128(column) * step[a];
    if (v <= -kLimit || v >= kLimit) return false;
    p0[a] = int64_t(v);
  }
  return true;
}

int64_t l1(const int64_t d[3]) { return std::llabs(d[0]) + std::llabs(d[1]) + std::llabs(d[2]); }

}  // namespace

FrameBuilder::FrameBuilder(uint32_t frame, const uint32_t dims[3], uint32_t subcube_edge)
    : frame_(frame), n_(subcube_edge) {
  if (n_ < 2 || n_ % 2 != 0) throw Error("", "sub-cube edge", "n = " + std::to_string(n_) + " must be even and >= 2");
  for (int i = 0; i < 3; ++i) {
    if (dims[i] < 2) throw Error("", "volume dimensions", "every dimension must be >= 2 voxels");
    dims_[i] = dims[i];
    grid_[i] = (dims[i] + n_ - 1) / n_;
    limit_[i] = int64_t(dims[i] - 1) * kFixedOne;
  }
  set_ids_.assign(64, 0);
  set_stamp_.assign(64, 0);
}

void FrameBuilder::add_sample(uint32_t slice, uint32_t v, int64_t column, int64_t x, int64_t y, int64_t z) {
  const uint64_t k = sample_count_;
  const int64_t p[3] = {x, y, z};
  for (int i = 0; i < 3; ++i)
    if (p[i] < 0 || p[i] >= limit_[i])
      bad_sample(k, std::string("position ") + "xyz"[i] + " = " + std::to_string(p[i]) +
                        " is outside [0, " + std::to_string(limit_[i]) + ") (fixed point, " +
                        std::to_string(kFracBits) + " fraction bits): its neighbourhood leaves the volume");
  if (column < kUnknownColumn || column > int64_t(UINT32_MAX)) bad_sample(k, "column outside 0..2^32-1");
  if (have_scanline_ && (slice != cur_slice_ || v != cur_v_)) {
    if (slice < cur_slice_) bad_sample(k, "slice " + std::to_string(slice) + " after slice " + std::to_string(cur_slice_) + ": slices must not decrease");
    if (slice == cur_slice_ && v < cur_v_)
      bad_sample(k, "scanline " + std::to_string(v) + " after scanline " + std::to_string(cur_v_) +
                        " in slice " + std::to_string(slice) + ": scanlines must not decrease");
    flush_scanline();
  }
  if (!scanline_.empty()) {
    const Pending& last = scanline_.back();
    if ((last.column == kUnknownColumn) != (column == kUnknownColumn))
      bad_sample(k, "a scanline mixes samples with and without columns");
    if (column != kUnknownColumn && column <= last.column)
      bad_sample(k, "column " + std::to_string(column) + " after column " + std::to_string(last.column) +
                        ": columns must increase along a scanline");
  }
  have_scanline_ = true;
  cur_slice_ = slice;
  cur_v_ = v;
  scanline_.push_back(Pending{column, {x, y, z}});
  ++sample_count_;
}

// Tries the whole scanline as one progression; otherwise splits it greedily into maximal progressions.
void FrameBuilder::flush_scanline() {
  const size_t m = scanline_.size();
  if (m == 0) return;
  const bool known = scanline_[0].column != kUnknownColumn;
  if (!known) {
    // Assign columns: the smallest non-zero difference is the step candidate; every other difference
    // must be a positive integer multiple of it (holes from early termination or space leaping).
    int64_t best[3] = {0, 0, 0};
    for (size_t i = 1; i < m; ++i) {
      int64_t d[3];
      for (int a = 0; a < 3; ++a) d[a] = scanline_[i].p[a] - scanline_[i - 1].p[a];
      if (l1(d) != 0 && (l1(best) == 0 || l1(d) < l1(best)))
        for (int a = 0; a < 3; ++a) best[a] = d[a];
    }
    int64_t col = 0;
    bool ok = l1(best) != 0 || m == 1;
    scanline_[0].column = 0;
    for (size_t i = 1; ok && i < m; ++i) {
      int64_t mult = 0;
      for (int a = 0; a < 3 && ok; ++a) {
        const int64_t d = scanline_[i].p[a] - scanline_[i - 1].p[a];
        if (best[a] == 0) {
          ok = d == 0;
        } else if (d % best[a] != 0) {
          ok = false;
        } else {
          const int64_t q = d / best[a];
          if (q <= 0 || (mult != 0 && q != mult)) ok = false;
          mult = q;
        }
      }
      col += mult;
      if (col > int64_t(UINT32_MAX)) ok = false;  // columns are 32-bit in the trace
      scanline_[i].column = col;
    }
    if (!ok)  // not one progression: give consecutive columns and let the splitter find progressions
      for (size_t i = 0; i < m; ++i) scanline_[i].column = int64_t(i);
  }
  size_t begin = 0;
  size_t records = 0;
  while (begin < m) {
    size_t end = begin + 1;
    int64_t step[3];
    int64_t origin[3];
    if (end < m && exact_step(scanline_[begin].p, scanline_[end].p,
                              scanline_[end].column - scanline_[begin].column, step) &&
        row_origin(scanline_[begin].p, scanline_[begin].column, step, origin)) {
      while (end < m) {
        const __int128 dc = scanline_[end].column - scanline_[begin].column;
        bool on = true;
        for (int a = 0; a < 3; ++a) on = on && __int128(scanline_[end].p[a]) == scanline_[begin].p[a] + dc * step[a];
        if (!on) break;
        ++end;
      }
    }
    emit_row(scanline_.data() + begin, end - begin);
    ++records;
    begin = end;
  }
  if (records > 1) ++stats_.split_scanlines;
  scanline_.clear();
}

void FrameBuilder::emit_row(const Pending* s, size_t count) {
  RowRecord r;
  r.slice = cur_slice_;
  r.v = cur_v_;
  r.sample_count = static_cast<uint32_t>(count);
  r.sample_begin = out_.rows.empty() ? 0 : out_.rows.back().sample_begin + out_.rows.back().sample_count;
  if (count >= 2) {
    exact_step(s[0].p, s[1].p, s[1].column - s[0].column, r.step);
    row_origin(s[0].p, s[0].column, r.step, r.p0);  // checked by flush_scanline
    ++stats_.progression_rows;
  } else {
    unresolved_.push_back(Unresolved{out_.rows.size(), s[0].column, {s[0].p[0], s[0].p[1], s[0].p[2]}});
  }
  // run mask of the active columns
  r.run_begin = static_cast<uint32_t>(out_.runs.size());
  for (size_t i = 0; i < count; ++i) {
    const uint32_t c = static_cast<uint32_t>(s[i].column);
    if (i > 0 && s[i].column == s[i - 1].column + 1) {
      ++out_.runs.back().length;
    } else {
      out_.runs.push_back(ColumnRun{c, 1});
    }
  }
  r.run_count = static_cast<uint32_t>(out_.runs.size()) - r.run_begin;

  // first touches: per sample its (up to 8) sub-cubes in ascending id, the new ones appended in order
  reset_row_set();
  r.touch_begin = static_cast<uint32_t>(out_.touches.size());
  int64_t prev_cell[6] = {-1, -1, -1, -1, -1, -1};
  for (size_t i = 0; i < count; ++i) {
    int64_t cell[6];  // lo/hi sub-cube coordinate per axis
    for (int a = 0; a < 3; ++a) {
      const int64_t b = s[i].p[a] >> kFracBits;
      cell[2 * a] = b / n_;
      cell[2 * a + 1] = (b + 1) / n_;
    }
    bool same = true;
    for (int q = 0; q < 6; ++q) same = same && cell[q] == prev_cell[q];
    if (same) continue;  // same sub-cube set as the previous sample: nothing new can be touched
    for (int q = 0; q < 6; ++q) prev_cell[q] = cell[q];
    for (int64_t sz = cell[4]; sz <= cell[5]; ++sz)
      for (int64_t sy = cell[2]; sy <= cell[3]; ++sy)
        for (int64_t sx = cell[0]; sx <= cell[1]; ++sx) {
          const uint64_t id = uint64_t(sx) + grid_[0] * (uint64_t(sy) + grid_[1] * uint64_t(sz));
          if (id >= kMaxSubcubeIds)
            throw Error("", "sub-cube " + std::to_string(id), "beyond 32 bits (FrameTrace holds grids of up to 2^32 sub-cubes)");
          if (!touched_in_row(id)) out_.touches.push_back(SubcubeTouch{uint32_t(id), static_cast<uint32_t>(i)});
        }
  }
  r.touch_count = static_cast<uint32_t>(out_.touches.size()) - r.touch_begin;
  out_.rows.push_back(r);
}

void FrameBuilder::reset_row_set() {
  ++stamp_;
  set_used_ = 0;
  if (stamp_ == 0) {  // stamp wrapped: clear once every 2^32 rows
    std::fill(set_stamp_.begin(), set_stamp_.end(), 0);
    stamp_ = 1;
  }
}

// Inserts id into the current row's set; true if it was already there.
bool FrameBuilder::touched_in_row(uint64_t id) {
  if (2 * (set_used_ + 1) > set_ids_.size()) {  // grow and re-insert the live entries
    std::vector<uint64_t> ids;
    for (size_t i = 0; i < set_ids_.size(); ++i)
      if (set_stamp_[i] == stamp_) ids.push_back(set_ids_[i]);
    set_ids_.assign(set_ids_.size() * 2, 0);
    set_stamp_.assign(set_stamp_.size() * 2, 0);
    set_used_ = 0;
    for (uint64_t old : ids) touched_in_row(old);
  }
  const size_t mask = set_ids_.size() - 1;
  size_t h = size_t((id * 0x9E3779B97F4A7C15ull) >> 20) & mask;
  while (set_stamp_[h] == stamp_) {
    if (set_ids_[h] == id) return true;
    h = (h + 1) & mask;
  }
  set_stamp_[h] = stamp_;
  set_ids_[h] = id;
  ++set_used_;
  return false;
}

// A single-sample row carries no step of its own. Any step decodes it exactly (p0 = p - column*step);
// taking the step of the nearest multi-sample row of the same slice (before it, else after it)
// reproduces what a DDA renderer records, since every scanline of a slice plane has the same step.
void FrameBuilder::resolve_single_rows() {
  for (const Unresolved& u : unresolved_) {
    RowRecord& r = out_.rows[u.row];
    const RowRecord* donor = nullptr;
    for (size_t i = u.row; i-- > 0 && out_.rows[i].slice == r.slice;)
      if (out_.rows[i].sample_count >= 2) { donor = &out_.rows[i]; break; }
    for (size_t i = u.row + 1; !donor && i < out_.rows.size() && out_.rows[i].slice == r.slice; ++i)
      if (out_.rows[i].sample_count >= 2) donor = &out_.rows[i];
    const int64_t zero[3] = {0, 0, 0};
    const bool inherit = donor && row_origin(u.p, u.column, donor->step, r.p0);
    for (int a = 0; a < 3; ++a) r.step[a] = inherit ? donor->step[a] : 0;
    if (!inherit) row_origin(u.p, u.column, zero, r.p0);  // step 0: p0 = p
    if (inherit) ++stats_.inherited_steps;
  }
  unresolved_.clear();
}

FrameTrace FrameBuilder::finish() {
  flush_scanline();
  have_scanline_ = false;
  resolve_single_rows();
  FrameTrace t = std::move(out_);
  out_ = FrameTrace{};
  t.subcube_edge = n_;
  t.has_subcubes = true;
  t.has_voxels = true;
  t.info.set_frame(frame_);
  t.info.set_sample_count(sample_count_);
  t.info.set_row_count(static_cast<uint32_t>(t.rows.size()));
  t.info.set_subcube_touch_count(t.touches.size());
  t.info.set_subcube_hash(hash_subcube_stream(t));
  t.info.set_voxel_hash(hash_voxel_stream(t));
  sample_count_ = 0;
  return t;
}

}  // namespace volmem
