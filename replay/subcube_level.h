// The sub-cube fidelity level (MODEL.md §8): what it computes per work unit, without the voxel
// stream. The engine (engine_frame.h, FrameEngine::run_subcube) keeps the exact memory side — bank
// assignment, fills, rotations, RDRAM timing, slot checks — and asks this file two things per work
// unit:
//   - FirstTouchSteps: the unit's Need list in first-touch order, one event per distinct sub-cube at
//     the lock-step step at which a pipeline first reads it (a sub-cube resolved once in a work unit
//     keeps its assignment, MODEL.md §10 fact 3, so later reads change nothing but slot checks);
//   - UnitReadMemo::estimate: how many of the unit's 8-per-sample reads miss the post-caches and how
//     much the pipelines lose to read-port arbitration, from the sample step of the slice geometry.
// Both cost per work unit and per first touch, never per sample.
#pragma once
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "models.h"
#include "trace_model.h"

namespace volmem::replay {

struct SubcubeEvent {
  uint64_t step;   // lock-step step (sample index within every pipeline's chunk) of the first read
  uint64_t id;     // sub-cube
  uint32_t chunk;  // the pipeline's chunk (every_touch mode only; 0 for distinct events)
};

// Per work unit: the distinct sub-cubes of its rows' first touches, each at its smallest step
// (ordinal within the unit mod the chunk length L), ordered by (step, id). The table is kept across
// units (stamped per unit, grown to twice the largest unit's touches) so no unit allocates.
// every_touch: one event per row touch instead, ordered by (step, chunk) — demand fetch without a
// prefetcher, where a sub-cube evicted from the demand cache within a unit is fetched again at its
// next touch, so a unit's first read does not settle it.
class FirstTouchSteps {
 public:
  void build(const FrameTrace& f, const WorkUnit& u, uint64_t L, bool every_touch, std::vector<SubcubeEvent>* out) {
    if (every_touch) return build_every_touch(f, u, L, out);
    uint64_t touches = 0;
    for (uint32_t r = u.row_begin; r < u.row_end; ++r) touches += f.rows[r].touch_count;
    if (slots_.size() < 2 * touches) slots_.assign(std::bit_ceil(std::max<uint64_t>(16, 2 * touches)), Slot{});
    ++stamp_;
    const size_t mask = slots_.size() - 1;
    out->clear();
    uint64_t ord = 0;
    for (uint32_t r = u.row_begin; r < u.row_end; ++r) {
      const RowRecord& row = f.rows[r];
      for (uint32_t t = row.touch_begin; t < row.touch_begin + row.touch_count; ++t) {
        const uint64_t id = f.touches[t].id, step = (ord + f.touches[t].ordinal) % L;
        size_t i = size_t((id * 0x9E3779B97F4A7C15ull) >> 20) & mask;
        while (slots_[i].stamp == stamp_ && slots_[i].id != id) i = (i + 1) & mask;
        Slot& s = slots_[i];
        if (s.stamp != stamp_) {
          s = {id, stamp_, uint32_t(out->size())};
          out->push_back({step, id, 0});
        } else {
          (*out)[s.index].step = std::min((*out)[s.index].step, step);
        }
      }
      ord += row.sample_count;
    }
    std::sort(out->begin(), out->end(),
              [](const SubcubeEvent& a, const SubcubeEvent& b) { return a.step != b.step ? a.step < b.step : a.id < b.id; });
  }

 private:
  void build_every_touch(const FrameTrace& f, const WorkUnit& u, uint64_t L, std::vector<SubcubeEvent>* out) {
    out->clear();
    uint64_t ord = 0;
    for (uint32_t r = u.row_begin; r < u.row_end; ++r) {
      const RowRecord& row = f.rows[r];
      for (uint32_t t = row.touch_begin; t < row.touch_begin + row.touch_count; ++t) {
        const uint64_t o = ord + f.touches[t].ordinal;
        out->push_back({o % L, f.touches[t].id, uint32_t(o / L)});
      }
      ord += row.sample_count;
    }
    std::sort(out->begin(), out->end(), [](const SubcubeEvent& a, const SubcubeEvent& b) {
      return a.step != b.step ? a.step < b.step : a.chunk < b.chunk;
    });
  }

  struct Slot {
    uint64_t id = 0;
    uint64_t stamp = 0;
    uint32_t index = 0;
  };
  std::vector<Slot> slots_;
  uint64_t stamp_ = 0;
};

// The same events from a work unit's recorded Need list (format 1.2, FORMAT.md §5 "Need lists";
// MODEL.md §8 S1), without the sub-cube stream. An entry's step is the smallest over the P chunks
// (boundaries B_k = k L) of its first read in chunk k: in the chunk holding `first`, first - kL; in a
// later chunk whose boundary lies inside the entry's span (first < B_k <= first + last), the first
// touch at or after B_k, estimated by spacing the span's rows evenly: period = last / row_span,
// t = first + ceil(ceil((B_k - first) / period) * period) (the rows between the first and the last
// touching row are not recorded), taken when t < B_{k+1}. With one pipeline (one chunk) nothing is
// estimated and the events are exactly the stream path's. Entries come sorted by `first`, so each
// chunk's entries are a run already in (step, id) order; the few lowered by a later chunk are sorted
// apart and the P + 1 runs merged, never one full sort (one falls back to it only if a foreign
// writer's entries tie on `first` out of id order). Scratch kept across units, as FirstTouchSteps.
class NeedListSteps {
 public:
  void build(const FrameTrace& f, uint32_t unit, uint64_t L, std::vector<SubcubeEvent>* out) {
    const NeedUnit& u = f.need_units[unit];
    const NeedEntry* e = f.need.data() + u.entry_begin;
    const uint32_t n = u.entry_count;
    // Sized once per unit, written through pointers: no capacity check per entry.
    if (runs_.size() < n) runs_.resize(n), lowered_.resize(n);
    SubcubeEvent* const runs = runs_.data();
    SubcubeEvent* const lowered = lowered_.data();
    uint32_t nruns = 0, nlowered = 0;
    run_end_.clear();
    bool sorted = true;
    uint64_t chunk_begin = 0, chunk_end = L;
    uint32_t run_begin = 0;
    for (uint32_t i = 0; i < n; ++i) {
      const NeedEntry& x = e[i];
      while (x.first >= chunk_end) {
        run_end_.push_back(nruns);
        run_begin = nruns;
        chunk_begin = chunk_end;
        chunk_end += L;
      }
      const uint64_t own = x.first - chunk_begin;
      // a later chunk can read it first only if the span reaches that chunk's boundary
      const uint64_t spanned = x.row_span != 0 && x.last >= chunk_end - x.first ? spanned_step(x, chunk_end, L) : UINT64_MAX;
      if (spanned < own) {
        lowered[nlowered++] = SubcubeEvent{spanned, x.id, 0};
      } else {
        const SubcubeEvent ev{own, x.id, 0};
        if (nruns > run_begin && !before(runs[nruns - 1], ev)) sorted = false;
        runs[nruns++] = ev;
      }
    }
    run_end_.push_back(nruns);
    out->resize(size_t(nruns) + nlowered);
    if (!sorted) {  // ties on `first` out of id order: not a tracegen trace; plain sort
      std::copy(runs, runs + nruns, out->begin());
      std::copy(lowered, lowered + nlowered, out->begin() + nruns);
      std::sort(out->begin(), out->end(), before);
      return;
    }
    std::sort(lowered, lowered + nlowered, before);
    merge_runs(nlowered, out);
  }

 private:
  static bool before(const SubcubeEvent& a, const SubcubeEvent& b) {
    return a.step != b.step ? a.step < b.step : a.id < b.id;
  }

  // The smallest step of the entry's estimated first reads in the chunks after its own (UINT64_MAX:
  // none). `boundary` is the end of the entry's own chunk.
  static uint64_t spanned_step(const NeedEntry& e, uint64_t boundary, uint64_t L) {
    uint64_t best = UINT64_MAX;
    if (e.row_span == 0) return best;
    const uint64_t end = e.first + e.last;
    for (uint64_t b = boundary; b <= end; b += L) {
      // rows after the first: m = ceil((b - first) row_span / last); its touch at first + ceil(m last / row_span)
      // (64-bit products: b - first <= last and m <= row_span, so both are at most last row_span)
      const uint64_t span = e.row_span, last = e.last;
      uint64_t t;
      if (last <= UINT32_MAX) {
        const uint64_t m = ((b - e.first) * span + last - 1) / last;
        t = e.first + (m * last + span - 1) / span;
      } else {
        const unsigned __int128 m = ((unsigned __int128)(b - e.first) * span + last - 1) / last;
        t = e.first + uint64_t((m * last + span - 1) / span);
      }
      if (t < b + L) best = std::min(best, t - b);
      if (best == 0) break;
    }
    return best;
  }

  // Merges the chunks' runs [run_end_[k-1], run_end_[k]) of runs_ and the nlowered sorted events of
  // lowered_ into out, in (step, id) order: the runs in pairwise rounds of std::merge between runs_
  // and a scratch buffer, the last merge (with the lowered events) into out; O(n log(P + 1)).
  void merge_runs(uint32_t nlowered, std::vector<SubcubeEvent>* out) {
    bounds_.assign(1, 0);  // the non-empty runs' bounds
    for (uint32_t end : run_end_)
      if (end > bounds_.back()) bounds_.push_back(end);
    const uint32_t nruns = bounds_.back();
    if (scratch_.size() < nruns) scratch_.resize(nruns);
    SubcubeEvent* a = runs_.data();
    SubcubeEvent* b = scratch_.data();
    if (bounds_.size() == 3 && nlowered > 0) {  // two runs (P = 2) and the lowered: one pass, not two
      merge3(a, a + bounds_[1], a + bounds_[1], a + bounds_[2], lowered_.data(), lowered_.data() + nlowered,
             out->data());
      return;
    }
    while (bounds_.size() > 2 + (nlowered == 0)) {  // more than one run (two: the last merge is into out)
      size_t k = 0, kept = 1;
      for (; k + 2 < bounds_.size(); k += 2) {
        std::merge(a + bounds_[k], a + bounds_[k + 1], a + bounds_[k + 1], a + bounds_[k + 2], b + bounds_[k], before);
        bounds_[kept++] = bounds_[k + 2];
      }
      if (k + 1 < bounds_.size()) {  // an odd run out: carried over
        std::copy(a + bounds_[k], a + bounds_[k + 1], b + bounds_[k]);
        bounds_[kept++] = bounds_[k + 1];
      }
      bounds_.resize(kept);
      std::swap(a, b);
    }
    SubcubeEvent* o = out->data();
    if (nlowered > 0)
      std::merge(a, a + nruns, lowered_.data(), lowered_.data() + nlowered, o, before);
    else if (bounds_.size() == 3)
      std::merge(a, a + bounds_[1], a + bounds_[1], a + bounds_[2], o, before);
    else
      std::copy(a, a + nruns, o);
  }

  // The sorted [x, xe), [y, ye), [z, ze) into o in (step, id) order (the keys are distinct: one event
  // per sub-cube). z, the lowered events, is the short one: the head of x and y is compared with it.
  static void merge3(const SubcubeEvent* x, const SubcubeEvent* xe, const SubcubeEvent* y, const SubcubeEvent* ye,
                     const SubcubeEvent* z, const SubcubeEvent* ze, SubcubeEvent* o) {
    while (x != xe && y != ye) {
      const SubcubeEvent*& m = before(*y, *x) ? y : x;
      if (z != ze && before(*z, *m)) {
        *o++ = *z++;
      } else {
        *o++ = *m++;
      }
    }
    // one of x, y is exhausted: the other with z
    if (x == xe) x = y, xe = ye;
    std::merge(x, xe, z, ze, o, before);
  }

  std::vector<SubcubeEvent> runs_, lowered_, scratch_;
  std::vector<uint32_t> run_end_, bounds_;
};

// The sample step along a scanline of `slice`, in voxels per column, from the slice geometry
// (tracegen's render_core: column c of slice s lies at eye + d (view_dir + px u + py v) in
// perspective, eye + d view_dir + px u + py v in parallel, px = ((2c+1)/W - 1) tan_x or half_w;
// d = first_slice_depth + s spacing). False when the trace lacks the fields.
inline bool column_step(const pb::SliceGeometry& g, uint32_t slice, double step[3]) {
  if (g.u_axis_size() != 3 || g.grid_width() == 0 || g.grid_height() == 0) return false;
  const double aspect = double(g.grid_width()) / double(g.grid_height());
  double per_column;
  if (g.perspective()) {
    const double d = g.first_slice_depth() + double(slice) * g.slice_spacing();
    per_column = d * 2.0 * g.tan_half_fov() * aspect / g.grid_width();
  } else {
    per_column = 2.0 * g.parallel_half_width() / g.grid_width();
  }
  if (!(per_column > 0) || !std::isfinite(per_column)) return false;
  for (int a = 0; a < 3; ++a) step[a] = std::fabs(g.u_axis(a)) * per_column;
  return true;
}

// The post-cache and port estimate of one work unit (MODEL.md §8, S2-S3).
struct UnitReadEstimate {
  double reads = 0;                // main-cache reads (of 8 per sample)
  double cycles_per_step = 1;      // render cycles per lock-step step, port arbitration included
};

// A small stand-in for the unit's samples, replayed through the exact post-cache and port rules of
// the voxel level (single-entry post-caches: a unit reads the main cache when its voxel differs from
// the one it read last, a row's first sample reads all 8; rotating-priority arbitration of §2), so
// that the periodic structure of the miss masks — which an independence estimate gets wrong: two
// pipelines that collide fall out of phase and then rarely collide again — is what is measured.
// Each pipeline takes rows of the unit's mean length along the scanline step `step` (voxels per
// column), each row starting at a fractional position from a fixed low-discrepancy sequence (the
// rows' true offsets are not in the sub-cube stream); at most kSimSamples samples per pipeline.
// Deterministic, no per-scene constant; costs O(kSimSamples P) per work unit, never per sample.
inline constexpr uint64_t kUnitSimSamples = 1024;

// Set bits of a byte, by table: std::popcount compiles to a libgcc call without -mpopcnt (once per
// simulated sample).
inline constexpr auto kPopcount8 = [] {
  std::array<uint8_t, 256> t{};
  for (int i = 0; i < 256; ++i) t[size_t(i)] = uint8_t(std::popcount(unsigned(i)));
  return t;
}();

// The simulation for rows of row_len samples, per_pipe samples per pipeline: reads per sample and
// cycles per step.
inline UnitReadEstimate simulate_unit_reads(const double step[3], bool have_step, uint64_t row_len, uint64_t per_pipe,
                                            uint32_t pipelines_active, uint32_t ports, uint32_t post_entries) {
  UnitReadEstimate e;
  const uint32_t P = std::max(1u, pipelines_active), R = std::max(1u, ports);
  const bool all_eight = post_entries == 0 || !have_step;
  if (all_eight && P <= R) {
    e.reads = 8.0;
    return e;
  }
  // a unit's voxel changed iff the candidate of its side changed on some axis (kUnitsOfCandidate)
  struct Lane {
    uint64_t done = 0, in_row = 0, row = 0;
    double x[3] = {0, 0, 0};
    int64_t cand[3][2] = {{0, 0}, {0, 0}, {0, 0}};
    uint8_t rem = 0;
    bool busy = false;
  };
  std::vector<Lane> lanes(P);
  uint64_t reads = 0, taken_samples = 0;
  // the next sample of lane k: its main-cache read mask (post-cache misses)
  auto next_mask = [&](uint32_t k) -> uint8_t {
    Lane& l = lanes[k];
    const bool row_start = l.in_row == 0;
    if (row_start) {
      const uint64_t r = l.row++ * P + k;  // the lanes take interleaved rows of the sequence
      constexpr double kGolden[3] = {0.6180339887498949, 0.7548776662466927, 0.5698402909980532};
      for (int a = 0; a < 3; ++a) l.x[a] = std::fmod(double(r + 1) * kGolden[a], 1.0) + 4;  // floor stays positive
    } else {
      for (int a = 0; a < 3; ++a) l.x[a] += step[a];
    }
    l.in_row = l.in_row + 1 == row_len ? 0 : l.in_row + 1;
    uint8_t miss = row_start || all_eight ? 0xFF : 0;
    for (int a = 0; a < 3; ++a) {
      const int64_t b = int64_t(l.x[a]);  // x > 0: truncation is floor
      const int64_t c0 = (b + 1) & ~int64_t{1}, c1 = b | 1;
      if (c0 != l.cand[a][0]) miss |= kUnitsOfCandidate[a][0];
      if (c1 != l.cand[a][1]) miss |= kUnitsOfCandidate[a][1];
      l.cand[a][0] = c0;
      l.cand[a][1] = c1;
    }
    return miss;
  };
  // Lane k's per_pipe masks (into out, unless null) and their read count: next_mask's steps on locals
  // (through the lane's fields, every byte stored reloaded them). A lane's masks depend on neither
  // time nor the other lanes.
  auto lane_masks = [&](uint32_t k, uint8_t* out) -> uint64_t {
    uint64_t in_row = 0, row = 0, lane_reads = 0;
    double x0 = 0, x1 = 0, x2 = 0;
    int64_t e0 = 0, o0 = 0, e1 = 0, o1 = 0, e2 = 0, o2 = 0;  // per axis the even and odd candidate
    const double s0 = step[0], s1 = step[1], s2 = step[2];
    for (uint64_t i = 0; i < per_pipe; ++i) {
      const bool row_start = in_row == 0;
      if (row_start) {
        const uint64_t r = row++ * P + k;
        constexpr double kGolden[3] = {0.6180339887498949, 0.7548776662466927, 0.5698402909980532};
        x0 = std::fmod(double(r + 1) * kGolden[0], 1.0) + 4;
        x1 = std::fmod(double(r + 1) * kGolden[1], 1.0) + 4;
        x2 = std::fmod(double(r + 1) * kGolden[2], 1.0) + 4;
      } else {
        x0 += s0, x1 += s1, x2 += s2;
      }
      in_row = in_row + 1 == row_len ? 0 : in_row + 1;
      uint8_t miss = row_start || all_eight ? 0xFF : 0;
      auto axis = [&miss](double x, int64_t& even, int64_t& odd, int a) {
        const int64_t b = int64_t(x);
        const int64_t c0 = (b + 1) & ~int64_t{1}, c1 = b | 1;
        if (c0 != even) miss |= kUnitsOfCandidate[a][0];
        if (c1 != odd) miss |= kUnitsOfCandidate[a][1];
        even = c0;
        odd = c1;
      };
      axis(x0, e0, o0, 0);
      axis(x1, e1, o1, 1);
      axis(x2, e2, o2, 2);
      if (out) out[i] = miss;
      lane_reads += kPopcount8[miss];
    }
    return lane_reads;
  };
  if (P <= R) {  // every read is granted in its cycle: nothing lost, only the reads to count
    for (uint32_t k = 0; k < P; ++k) reads += lane_masks(k, nullptr);
    e.reads = double(reads) / double(uint64_t(P) * per_pipe);
    return e;
  }
  if (P == 2 && R == 1) {  // the shipped presets' case: two lanes, one port, over precomputed masks
    // Both lanes' masks first, then the cycles of the loop below for P = 2, R = 1. Each cycle a lane
    // with samples left holds one; the lane (cycle & 1) is granted first, the other gets the units it
    // did not take; a lane whose units are all granted completes its sample, else it loses the cycle.
    // Once one lane is done the other is granted everything each cycle: nothing more is lost.
    std::vector<uint8_t> masks(2 * per_pipe);
    for (uint32_t k = 0; k < 2; ++k) reads += lane_masks(k, masks.data() + k * per_pipe);
    const uint8_t* const m0 = masks.data();
    const uint8_t* const m1 = m0 + per_pipe;
    uint64_t d0 = 0, d1 = 0, lost = 0, cycle = 0;
    uint8_t rem0 = m0[0], rem1 = m1[0];
    while (d0 < per_pipe && d1 < per_pipe) {
      if (cycle & 1) {
        rem0 = uint8_t(rem0 & rem1);  // lane 1 first: lane 0 keeps what lane 1 also wanted
        rem1 = 0;
      } else {
        rem1 = uint8_t(rem1 & rem0);
        rem0 = 0;
      }
      if (rem0 == 0) {
        if (++d0 < per_pipe) rem0 = m0[d0];
      } else {
        ++lost;
      }
      if (rem1 == 0) {
        if (++d1 < per_pipe) rem1 = m1[d1];
      } else {
        ++lost;
      }
      ++cycle;
    }
    e.reads = double(reads) / double(2 * per_pipe);
    e.cycles_per_step = 1 + double(lost) / double(2 * per_pipe);
    return e;
  }
  uint64_t cycle = 0, finished = 0, lost = 0;
  while (finished < P) {
    for (uint32_t k = 0; k < P; ++k) {
      Lane& l = lanes[k];
      if (l.busy || l.done == per_pipe) continue;
      l.rem = next_mask(k);
      l.busy = true;
      reads += kPopcount8[l.rem];
      ++taken_samples;
    }
    if (P > R) {
      const uint32_t first = P == 2 ? uint32_t(cycle & 1) : uint32_t(cycle % P);
      if (R == 1) {  // each unit to the first lane asking for it: the counters below with R = 1, as masks
        uint8_t taken = 0;
        for (uint32_t i = 0, k = first; i < P; ++i, k = k + 1 == P ? 0 : k + 1) {
          Lane& l = lanes[k];
          if (!l.busy) continue;
          const uint8_t g = uint8_t(l.rem & ~taken);
          l.rem = uint8_t(l.rem & ~g);
          taken = uint8_t(taken | g);
        }
      } else {
        uint32_t used[8] = {};
        for (uint32_t i = 0, k = first; i < P; ++i, k = k + 1 == P ? 0 : k + 1) {
          Lane& l = lanes[k];
          if (!l.busy) continue;
          for (uint32_t u = 0; u < 8; ++u)
            if ((l.rem >> u & 1) && used[u] < R) ++used[u], l.rem &= uint8_t(~(1u << u));
        }
      }
    } else {
      for (Lane& l : lanes) l.rem = 0;
    }
    for (Lane& l : lanes) {
      if (!l.busy) continue;
      if (l.rem == 0) {
        l.busy = false;
        if (++l.done == per_pipe) ++finished;
      } else {
        ++lost;
      }
    }
    ++cycle;
  }
  e.reads = double(reads) / double(taken_samples);
  // a pipeline's share of the lost cycles: per step, lost / (P per_pipe) of a cycle
  e.cycles_per_step = 1 + double(lost) / double(P * per_pipe);
  return e;
}

// The estimate of a unit of `samples` samples in `rows` rows (reads: over the whole unit), memoised on
// simulate_unit_reads' exact inputs: in parallel projection every slice has the same step and often
// the same row length, so a frame runs a handful of simulations instead of one per work unit.
class UnitReadMemo {
 public:
  UnitReadEstimate estimate(const double step[3], bool have_step, uint64_t samples, uint64_t rows,
                            uint32_t pipelines_active, uint32_t ports, uint32_t post_entries) {
    if (samples == 0) return {};
    // The function depends on samples and rows only through the mean row length, the samples per
    // pipeline it simulates (capped) and the final scaling of the reads.
    const uint32_t P = std::max(1u, pipelines_active);
    const uint64_t row_len = std::max<uint64_t>(1, samples / std::max<uint64_t>(1, rows));
    const uint64_t per_pipe = std::min<uint64_t>(kUnitSimSamples, (samples + P - 1) / P);
    Key k{};
    for (int a = 0; a < 3; ++a) k.step[a] = have_step ? std::bit_cast<uint64_t>(step[a]) : 0;
    k.row_len = row_len, k.per_pipe = per_pipe, k.P = P, k.ports = ports, k.post = post_entries, k.have = have_step;
    auto it = memo_.find(k);
    if (it == memo_.end())
      it = memo_.emplace(k, simulate_unit_reads(step, have_step, row_len, per_pipe, P, ports, post_entries)).first;
    UnitReadEstimate e = it->second;
    e.reads *= double(samples);
    return e;
  }

 private:
  struct Key {
    uint64_t step[3], row_len, per_pipe;
    uint32_t P, ports, post;
    bool have;
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    size_t operator()(const Key& k) const {
      uint64_t h = 0x9E3779B97F4A7C15ull;
      for (uint64_t x : {k.step[0], k.step[1], k.step[2], k.row_len, k.per_pipe, uint64_t(k.P) << 32 | k.ports,
                         uint64_t(k.post) << 1 | k.have})
        h = (h ^ x) * 0xff51afd7ed558ccdull, h ^= h >> 29;
      return size_t(h);
    }
  };
  std::unordered_map<Key, UnitReadEstimate, KeyHash> memo_;
};

}  // namespace volmem::replay
