// Analytic fidelity level: a closed-form estimate per work unit from the frame's summary (FRAME_INFO
// summary, formats/frame_summary.h: recorded by tracegen or computed on the fly) and the memory config;
// it never decodes a stream when the summary is recorded. MODEL.md §8 states the formulas A1-A7; the
// comments below refer to its steps. Work per frame: a few dozen operations per work unit plus the
// A3 simulations (memoised per frame, at most a few dozen), independent of the sample count.
#include "analytic.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <unordered_map>
#include <vector>

#include "frame_summary.h"
#include "models.h"
#include "rdram_channel.h"
#include "status.h"

namespace volmem::replay {
namespace {

int64_t ns_cycles(double ns, double clock_mhz) {
  return static_cast<int64_t>(std::ceil(ns * clock_mhz / 1000.0 - 1e-9));
}

struct Channel {
  uint64_t fill_bytes_unit = 0;
  double latency = 0, xfer = 0, per_fill = 0, outstanding = 1;
  double store = 0, write = 1, restart = 0;  // SRAM store after the last byte, blocking write, miss restart
  // Row model (MODEL C2): hit/miss latency by whether a fill starts in the previous fill's row.
  bool row_model = false;
  double hit_latency = 0, miss_latency = 0;
  uint64_t row_bytes = 1;
  double latency_sum = 0, latency_count = 0;

  // `fills` fills whose address distances to the previous fill are summarised by a need_stride
  // histogram (bin b: distance in [2^b, 2^(b+1))) plus `unknown` fills with no known predecessor
  // (a unit's first, refills): a fill is a row hit with probability max(0, 1 - d * bytes / row) for
  // a distance d (the previous fill's row holds the next row_bytes / bytes sub-cubes).
  void add_fills(const pb::FrameSummary& s, size_t unit, double fills, double unknown) {
    if (fills <= 0) return;
    double lat_sum = 0;
    if (!row_model) {
      lat_sum = fills * latency;
    } else {
      double hits = 0, known = 0;
      for (uint32_t b = 0; b < kSummaryStrideBins; ++b) {
        const double count = s.need_stride(int(unit * kSummaryStrideBins + b));
        if (count == 0) continue;
        const double d = b == 0 ? 1.0 : 1.5 * std::ldexp(1.0, int(b));
        hits += count * std::max(0.0, 1.0 - d * double(fill_bytes_unit) / double(row_bytes));
        known += count;
      }
      const double scale = known > 0 ? std::min(1.0, std::max(0.0, fills - unknown) / known) : 0.0;
      hits *= scale;
      lat_sum = hits * hit_latency + (fills - hits) * miss_latency;
    }
    latency_sum += lat_sum;
    latency_count += fills;
  }
  // After the fills are known: the average latency and the per-fill channel time t_f.
  void settle() {
    if (latency_count > 0) latency = latency_sum / latency_count;
    per_fill = std::max(xfer, (latency + xfer) / outstanding);
  }
};

Channel channel_of(const pb::MemoryConfig& c) {
  const pb::RdramConfig& rd = c.rdram();
  const ChannelTiming timing = channel_timing(c);
  Channel ch;
  ch.fill_bytes_unit = fill_bytes_per_unit(c);
  ch.xfer = double(timing.xfer_ticks) / double(kTicksPerCycle);  // the bus is not rounded to cycles (§5)
  ch.store = double(timing.store_cycles);
  ch.write = double(timing.write_cycles);
  ch.restart = double(ns_cycles(c.prefetch().miss_restart_ns(), c.clock_mhz()));
  auto cycles_of = [&](double ns) { return double(ns_to_ticks(ns, c.clock_mhz())) / double(kTicksPerCycle); };
  ch.latency = cycles_of(rd.request_latency_ns());
  ch.row_model = rd.row_hit_ns() > 0;
  ch.hit_latency = cycles_of(rd.row_hit_ns());
  ch.miss_latency = cycles_of(rd.row_miss_ns());
  ch.row_bytes = std::max<uint32_t>(1, rd.row_bytes());
  ch.outstanding = timing.outstanding;
  ch.settle();
  return ch;
}

// A3: read-port contention from a small simulation of MODEL §2 on a synthetic work unit. The summary
// gives, per work unit, how often each axis's even and odd voxel changes between samples (the sample
// step) and the row length; P pipelines walk straight rows with that step from staggered positions,
// with their post-caches, and the ports are arbitrated cycle by cycle exactly as §2 states (rotating
// priority, kept grants). The stall per sample it measures carries what a collision probability
// cannot: after one collision the pipelines fall out of phase, so a steady step rarely collides again.
// Memoised per replay (frames of one path share their steps) on the rates quantised to 1/kQuantum and
// the row length to 1/16 octave.
class ContentionModel {
 public:
  ContentionModel(const pb::MemoryConfig& c)
      : pipelines_(std::max<uint32_t>(1, c.pipelines())),
        ports_(std::max<uint32_t>(1, c.read_ports_per_unit())),
        entries_(std::min<uint32_t>(c.post_cache().entries(), kMaxEntries)),
        fifo_(c.post_cache().replacement() == pb::PostCacheConfig::FIFO) {}

  // Stall cycles per sample of one pipeline for base-change rates step[3] (changes per sample along
  // each axis) and rows of row_length samples.
  double stall_per_sample(const double step[3], double row_length) {
    if (pipelines_ <= ports_) return 0;  // every unit grants every pipeline in its cycle
    double q[3];
    for (int a = 0; a < 3; ++a) q[a] = std::min(4.0, std::round(step[a] * kQuantum) / kQuantum);
    std::sort(q, q + 3);  // the 8 units are symmetric under axis permutations
    const double rows = std::round(std::log2(std::max(1.0, row_length)) * 16) / 16;
    const uint64_t key = uint64_t(q[0] * kQuantum) | uint64_t(q[1] * kQuantum) << 10 | uint64_t(q[2] * kQuantum) << 20 |
                         uint64_t(rows * 16) << 30;
    auto it = memo_.find(key);
    if (it != memo_.end()) return it->second;
    const double s = simulate(q, std::exp2(rows));
    memo_.emplace(key, s);
    return s;
  }
  size_t simulations() const { return memo_.size(); }

 private:
  static constexpr uint32_t kMaxEntries = 8;
  static constexpr uint32_t kMaxPorts = 8;
  static constexpr uint32_t kSamples = 256;  // per pipeline: several rows and hundreds of phase events
  static constexpr double kQuantum = 32;     // base-change rates are simulated in steps of 1/32 per sample
  // Fixed-point fraction bits of the synthetic positions. Any kFrac >= 5 gives the same masks: the
  // steps are multiples of 1/kQuantum = 2^-5 voxel and the cell boundaries whole voxels, so a start
  // position truncated to 2^-kFrac lies past a boundary minus k steps iff the exact one does. 10 bits
  // let single_entry_row count in 16-bit lanes, eight samples at once.
  static constexpr int kFrac = 10;
  static constexpr uint32_t kMaskSlack = 7;  // masks single_entry_row may write past a row's end

  // One pipeline's walk for `miss_masks`: its position, rows so far and, for post-caches of more than
  // one entry, their contents.
  struct Pipe {
    int64_t pos[3] = {0, 0, 0};
    uint32_t row = 0;
    bool row_start = true;
    uint64_t cache[8][kMaxEntries];  // entry e of unit u is read only once written (e < cached[u])
    uint32_t cached[8] = {};
  };


  // Misses of the next sample with no post-caches (every unit misses) or with post-caches of several
  // entries (single-entry ones: `single_entry_row`).
  uint8_t misses(Pipe& p, const int64_t base[3]) const {
    if (entries_ == 0) return 0xff;
    uint8_t m = 0;
    for (uint32_t u = 0; u < 8; ++u) {  // several entries: the post-cache itself, LRU or FIFO
      const uint64_t id = uint64_t((base[0] + (u & 1 ? 0 : 1)) >> 1) | uint64_t((base[1] + (u & 2 ? 0 : 1)) >> 1) << 21 |
                          uint64_t((base[2] + (u & 4 ? 0 : 1)) >> 1) << 42;
      uint64_t* line = p.cache[u];
      uint32_t& n = p.cached[u];
      if (p.row_start) n = 0;
      uint32_t hit = n;
      for (uint32_t e = 0; e < n; ++e)
        if (line[e] == id) hit = e;
      if (hit < n) {
        if (!fifo_) std::rotate(line, line + hit, line + hit + 1);  // LRU: most recent first
        continue;
      }
      m |= uint8_t(1u << u);
      if (n < entries_) ++n;
      std::copy_backward(line, line + n - 1, line + n);
      line[0] = id;
    }
    return m;
  }

  // The simulation in two passes. A pipeline's misses do not depend on time (its post-caches see only
  // its own samples, in order), so each pipeline's kSamples miss masks are made first (`miss_masks`),
  // then the ports are arbitrated over them cycle by cycle (`arbitrate`, or `arbitrate_pair` for the
  // common two pipelines on one port).
  double simulate(const double step[3], double row_length) {
    masks_.resize(size_t(pipelines_) * kSamples + kMaskSlack);  // no clearing: every mask read is written first
    for (uint32_t k = 0; k < pipelines_; ++k) miss_masks(step, row_length, k, &masks_[size_t(k) * kSamples]);
    const uint64_t cycles = pipelines_ == 2 && ports_ == 1 ? arbitrate_pair(masks_.data()) : arbitrate(masks_.data());
    return std::max(0.0, double(cycles) / kSamples - 1);
  }

  // Pipeline k's walk: row lengths average row_length (a fixed-point accumulator); pipeline k begins
  // part-way through its first row; row start positions are quasi-random (Weyl sequence) within 8
  // voxels, and a new row starts far from the last, so every unit misses at a row's first sample.
  void miss_masks(const double step[3], double row_length, uint32_t k, uint8_t* out) const {
    int64_t fixed_step[3];
    for (int a = 0; a < 3; ++a) {  // 0 <= step <= 4 (stall_per_sample), so a step fits single_entry_row's counters
      fixed_step[a] = int64_t(std::llround(std::clamp(step[a], 0.0, 4.0) * double(int64_t(1) << kFrac)));
    }
    const uint64_t row_fixed = uint64_t(std::max(1.0, row_length) * 256);
    const SingleEntryCounters counters = single_entry_counters(fixed_step);
    Pipe p;
    for (uint32_t i = 0; i < kSamples;) {
      const uint32_t r = p.row++;
      const uint64_t first = r == 0 ? row_fixed * (128 + (uint64_t(k) * 158) % 128) / 256 : row_fixed;
      const uint32_t length = std::min(kSamples - i, std::max<uint32_t>(1, uint32_t((first + 128) >> 8)));
      uint64_t weyl = (uint64_t(r) * 7 + uint64_t(k) * 131 + 1) * 0x9e3779b97f4a7c15ull;
      for (int a = 0; a < 3; ++a) {
        weyl += 0x6a09e667f3bcc909ull;
        p.pos[a] = (int64_t(64) << kFrac) + int64_t(weyl >> (64 - 3 - kFrac));  // 64 + [0, 8) voxels
      }
      if (entries_ == 1) {
        single_entry_row(counters, p.pos, length, out + i);
      } else {
        p.row_start = true;
        for (uint32_t j = 0; j < length; ++j) {
          int64_t base[3];
          for (int a = 0; a < 3; ++a) {
            base[a] = p.pos[a] >> kFrac;
            p.pos[a] += fixed_step[a];
          }
          out[i + j] = misses(p, base);
          p.row_start = false;
        }
      }
      i += length;
    }
  }

  // Rows with single-entry post-caches: a unit misses iff its voxel changed since the previous
  // sample, i.e. per axis the even candidate (b+1)>>1 or the odd one b>>1 changed (kUnitsOfCandidate),
  // with b = pos >> kFrac. A candidate is a cell of C = 2 voxels: with w its position within its cell
  // and s the step (<= 4 voxels), it changes between two samples iff s >= C or w >= C - s. Eight
  // 16-bit lanes hold w for eight consecutive samples (w + 8 s < 9 C < 2^15). What depends on the
  // step alone is set up once per walk; a row adds its start positions.
  using Lanes = int16_t __attribute__((vector_size(16)));
  static constexpr int kCellBits = kFrac + 1;
  static constexpr int16_t kCell = int16_t(1 << kCellBits);
  static_assert(9 * int(kCell) < (1 << 15), "w < C plus 8 steps s < C fit a signed 16-bit lane");

  struct SingleEntryCounters {
    int count = 0;                    // candidates that change now and then (0 < s < C)
    int axis[6];                      // per counter: its axis,
    int64_t offset[6];                // its offset (the even candidate is one voxel off),
    Lanes steps[6], threshold[6], units[6];  // {0, s, .., 7 s}, C - 1 - s, its units,
    int16_t advance[6];               // and 8 s, the eight samples' advance
    Lanes always = Lanes{} + int16_t(0);  // units of candidates that change at every sample (s >= C)
  };

  static SingleEntryCounters single_entry_counters(const int64_t fixed_step[3]) {
    SingleEntryCounters k;
    for (int a = 0; a < 3; ++a) {
      const int16_t s = int16_t(fixed_step[a]);
      if (s == 0) continue;  // a candidate that never changes
      for (int odd = 0; odd < 2; ++odd) {
        const int16_t unit_mask = int16_t(kUnitsOfCandidate[a][odd]);
        if (s >= kCell) {
          k.always |= unit_mask;
          continue;
        }
        const int c = k.count++;
        k.axis[c] = a;
        k.offset[c] = odd ? 0 : int64_t(1) << kFrac;
        for (int lane = 0; lane < 8; ++lane) k.steps[c][lane] = int16_t(lane * s);
        k.threshold[c] = Lanes{} + int16_t(kCell - 1 - s);
        k.units[c] = Lanes{} + unit_mask;
        k.advance[c] = int16_t(8 * s);
      }
    }
    return k;
  }

  // One row from pos: writes length masks, and up to 7 more past them (the caller's buffer has room;
  // the next row overwrites them).
  static void single_entry_row(const SingleEntryCounters& k, const int64_t pos[3], uint32_t length, uint8_t* out) {
    using Bytes = uint8_t __attribute__((vector_size(8)));
    Lanes within[6];
    for (int c = 0; c < k.count; ++c) {
      const int16_t w = int16_t((pos[k.axis[c]] + k.offset[c]) & (kCell - 1));
      within[c] = (k.steps[c] + w) & int16_t(kCell - 1);
    }
    out[0] = 0xff;  // a row's first sample: every unit misses
    for (uint32_t j = 1; j < length; j += 8) {
      Lanes m = k.always;
      for (int c = 0; c < k.count; ++c) {
        m |= (within[c] > k.threshold[c]) & k.units[c];
        within[c] = (within[c] + k.advance[c]) & int16_t(kCell - 1);
      }
      const Bytes b = __builtin_convertvector(m, Bytes);
      std::memcpy(out + j, &b, sizeof b);
    }
  }

  // MODEL §2 port arbitration over the pipelines' masks: in each cycle every idle pipeline takes its
  // next sample; pipelines are served in rotating priority (pipeline cycle mod P first), each taking
  // the free ports of the units it still needs; a sample completes when it holds all its reads (kept
  // grants). Returns the cycles until every pipeline completed kSamples.
  uint64_t arbitrate(const uint8_t* masks) const {
    const uint32_t ports = std::min(ports_, kMaxPorts);
    std::vector<uint32_t> done(pipelines_, 0);
    std::vector<uint8_t> pending(pipelines_, 0), busy(pipelines_, 0);
    uint64_t cycle = 0;
    uint32_t finished = 0, first = 0;  // first: the pipeline with priority in this cycle (cycle mod P)
    while (finished < pipelines_) {
      for (uint32_t k = 0; k < pipelines_; ++k) {
        if (!busy[k] && done[k] < kSamples) {
          pending[k] = masks[size_t(k) * kSamples + done[k]];
          busy[k] = 1;
        }
      }
      uint8_t free_port[kMaxPorts];  // per port layer: the units whose r-th port is still free
      for (uint32_t r = 0; r < ports; ++r) free_port[r] = 0xff;
      for (uint32_t i = 0, k = first; i < pipelines_; ++i, k = k + 1 == pipelines_ ? 0 : k + 1) {
        if (!busy[k]) continue;
        for (uint32_t r = 0; r < ports && pending[k]; ++r) {
          const uint8_t granted = pending[k] & free_port[r];
          pending[k] &= uint8_t(~granted);
          free_port[r] &= uint8_t(~granted);
        }
        if (pending[k] == 0) {
          busy[k] = 0;
          if (++done[k] == kSamples) ++finished;
        }
      }
      ++cycle;
      first = first + 1 == pipelines_ ? 0 : first + 1;
    }
    return cycle;
  }

  // `arbitrate` for two pipelines and one port per unit, with the same result. Both pipelines are busy
  // in every cycle until one has completed all its samples: the one with priority completes; the other
  // keeps the units both need (rem) and completes too if there are none. Once one pipeline is done the
  // other completes a sample per cycle. (Reading one mask past a pipeline's last is harmless: the
  // buffer has kMaskSlack more.)
  static uint64_t arbitrate_pair(const uint8_t* masks) {
    const uint8_t* a = masks;
    const uint8_t* b = masks + kSamples;
    uint32_t i = 0, j = 0, pa = a[0], pb = b[0];
    uint64_t cycle = 0;
    // Two cycles per turn (pipeline 0's priority, then pipeline 1's) while neither can finish within it:
    // a cycle advances each pipeline by at most one sample.
    while (i + 2 < kSamples && j + 2 < kSamples) {
      uint32_t rem = pa & pb;
      pa = a[++i];
      pb = rem ? rem : b[++j];
      rem = pa & pb;
      pb = b[++j];
      pa = rem ? rem : a[++i];
      cycle += 2;
    }
    while (i < kSamples && j < kSamples) {
      const uint32_t rem = pa & pb;
      if ((cycle & 1) == 0) {  // pipeline 0 has priority
        pa = a[++i];
        pb = rem ? rem : b[++j];
      } else {
        pb = b[++j];
        pa = rem ? rem : a[++i];
      }
      ++cycle;
    }
    return cycle + (kSamples - i) + (kSamples - j);
  }

  uint32_t pipelines_, ports_, entries_;
  bool fifo_;
  std::unordered_map<uint64_t, double> memo_;
  std::vector<uint8_t> masks_;  // simulate's scratch: P pipelines' kSamples miss masks each
};

// The work unit's base-change rate per axis (changes per sample within a run) and its main-cache
// reads per memory unit (A2), from the summary's parity counts; without them (a trace recorded
// without the voxel stream) from the touch density.
struct UnitReads {
  double step[3] = {0, 0, 0};
  double reads[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  double total = 0, max_unit = 0, row_length = 1;
};

UnitReads reads_of(const pb::FrameSummary& s, size_t w, uint32_t n, uint32_t entries) {
  UnitReads r;
  const double samples = double(s.unit_samples(int(w))), rows = double(s.unit_rows(int(w)));
  const bool parity = s.parity_changes_size() > 0;
  const double runs = parity ? double(s.unit_runs(int(w))) : rows;
  r.row_length = samples / runs;
  const double steps = std::max(1.0, samples - runs);  // sample-to-sample steps within runs
  double change[3][2];
  if (parity) {
    for (int a = 0; a < 3; ++a) {
      for (int p = 0; p < 2; ++p) change[a][p] = std::min(1.0, double(s.parity_changes(int(w * 6 + a * 2 + p))) / steps);
      r.step[a] = change[a][0] + change[a][1];
    }
  } else {  // A2 of format 1.0: the L1 step from the touch density, all of it on one axis
    const double k2 = (1 + 1.0 / n) * (1 + 1.0 / n), k3 = k2 * (1 + 1.0 / n);
    const double l1 = std::max(0.0, n * (double(s.unit_touches(int(w))) - rows * k3) / (k2 * samples));
    r.step[0] = l1;
    for (int a = 0; a < 3; ++a) change[a][0] = change[a][1] = std::min(1.0, r.step[a] / 2);
  }
  for (uint32_t u = 0; u < 8; ++u) {
    double stay = 1;
    for (int a = 0; a < 3; ++a) stay *= 1 - change[a][(u >> a) & 1];
    r.reads[u] = entries == 0 ? samples : runs + (samples - runs) * (1 - stay);
    r.total += r.reads[u];
    r.max_unit = std::max(r.max_unit, r.reads[u]);
  }
  return r;
}

// A4 for a unit of the bank-space or fixed-lead generation rule: the fills of unit w if it belongs to
// generation g, from its need_age histogram. A need of age a (its run of consecutive needing units
// began at unit w-a, the last bin standing for K-1) was filled at gen[w-a] and is filled again every
// `readable` generations while its run lasts (resident while at most readable-1 generations old), so
// it is filled at w if w is the run's first unit in a generation gen[w-a] + k*readable, k >= 1.
double fills_in_generation(const pb::FrameSummary& s, size_t w, int64_t g, const std::vector<int64_t>& gen,
                           int64_t readable) {
  const uint32_t K = s.age_bins();
  double f = s.need_age(int(w * K));
  if (w == 0 || g == gen[w - 1]) return f;
  for (uint32_t a = 1; a < K; ++a) {
    const uint32_t count = s.need_age(int(w * K + a));
    if (count == 0 || a > w) continue;
    const int64_t age = g - gen[w - a];
    if (age > 0 && age % std::max<int64_t>(1, readable) == 0) f += count;
  }
  return f;
}

}  // namespace

void describe_analytic_level(pb::ReplayReport* report) {
  report->set_fidelity("analytic");
  for (const char* m : {"ideal cycles per work unit (exact)",
                        "post-cache reads per memory unit from the recorded sample step (estimate)",
                        "port contention from a per-step simulation of the port arbitration (estimate)",
                        "fills from generation-granular residency of need runs (estimate)",
                        "rotation waits from a fluid RDRAM channel (estimate)", "blocking write time (estimate)",
                        "demand misses per sample group (estimate)"}) {
    report->add_models(m);
  }
  for (const char* d : {"hazards (not modelled, reported 0)", "per-sample timing", "exact bank slots and mapper",
                        "geometric prefetch Need lists (the touched sub-cubes are used)",
                        "row-buffer hit/miss per fill (estimated from fill address strides)"}) {
    report->add_dropped(d);
  }
}

namespace {

pb::FrameStats estimate_with(const pb::FrameInfo& info, const pb::FrameSummary& sum, const pb::MemoryConfig& c,
                             const uint32_t dims[3], ContentionModel& contention) {
  const uint32_t n = c.subcube_edge();
  const uint32_t P = std::max<uint32_t>(1, c.pipelines());
  const uint32_t ports = std::max<uint32_t>(1, c.read_ports_per_unit());
  const uint32_t banks = c.cache().banks();
  const int64_t readable = int64_t(banks) - 1;
  const uint64_t slots = std::max<uint64_t>(1, effective_bank_size_voxels(c, dims) / (uint64_t(n) * n * n));
  const bool fixed_lead = c.prefetch().lead() == pb::PrefetchConfig::FIXED_UNITS;
  const uint32_t lookahead = c.prefetch().lookahead_slices();
  const bool prefetch = c.prefetch().mode() != pb::PrefetchConfig::NONE;
  const bool blocking = c.cache().blocking();
  const uint32_t entries = c.post_cache().entries();
  Channel ch = channel_of(c);
  const size_t units = summary_unit_count(sum);
  const uint32_t K = sum.age_bins();

  pb::FrameStats st;
  st.set_frame(info.frame());
  st.set_samples(info.sample_count());

  // A1-A3: rendering time per unit.
  std::vector<double> render(units);
  double reads_total = 0, ideal_total = 0, port_total = 0, max_unit_reads = 0;
  for (size_t w = 0; w < units; ++w) {
    const double L = std::ceil(double(sum.unit_samples(int(w))) / P);
    const UnitReads r = reads_of(sum, w, n, entries);
    double t = L;
    if (P > ports) {
      const double s = contention.stall_per_sample(r.step, r.row_length);
      t = std::max(L * (1 + s), r.max_unit / ports);
    }
    render[w] = t;
    reads_total += r.total;
    max_unit_reads += r.max_unit;
    ideal_total += L;
    port_total += t - L;
  }

  // A4 / A7: fills.
  double fills = 0, demand = 0;
  std::vector<double> unit_fills(units, 0);
  std::vector<int64_t> unit_gen(units, 0);
  int64_t generations = 0;
  if (prefetch) {
    int64_t gen = 0;
    size_t gen_first = 0;
    double gen_fills = 0;
    for (size_t w = 0; w < units; ++w) {
      if (fixed_lead && w > 0 && w >= gen_first + lookahead + 1) {
        ++gen;
        gen_first = w;
        gen_fills = 0;
      }
      double fresh = fills_in_generation(sum, w, gen, unit_gen, readable);
      double carried = 0;  // bank-space rule: the part of this unit's fills that went into the full bank
      if (gen_fills > 0 && gen_fills + fresh > double(slots)) {
        carried = fixed_lead ? 0 : double(slots) - gen_fills;
        ++gen;
        gen_first = w;
        gen_fills = 0;
        fresh = fills_in_generation(sum, w, gen, unit_gen, readable);
        carried = std::min(carried, fresh);
      }
      gen_fills += fresh - carried;
      unit_fills[w] = fresh;
      unit_gen[w] = gen;
      fills += fresh;
      ch.add_fills(sum, w, fresh, fresh - double(sum.need_age(int(w * K))) + 1);
    }
    generations = units == 0 ? 0 : gen + 1;
  } else {
    // A7: a demand cache of B C slots, round robin: a need is resident while fewer than (B - 1/2) C
    // fills happened since its run began (its fill); misses of one sample form one group.
    const double capacity = (double(banks) - 0.5) * double(slots);
    std::vector<double> fills_before(units + 1, 0);
    for (size_t w = 0; w < units; ++w) {
      const double fresh = sum.need_age(int(w * K));
      double refills = 0;
      for (uint32_t a = 1; a < K && a <= w; ++a) {
        const uint32_t count = sum.need_age(int(w * K + a));
        if (count && fills_before[w] - fills_before[w - a] >= capacity) refills += count;
      }
      const double groups = double(sum.unit_new_groups(int(w))) + refills;
      unit_fills[w] = fresh + refills;
      fills += unit_fills[w];
      fills_before[w + 1] = fills;
      ch.add_fills(sum, w, unit_fills[w], refills + 1);
      const double lat = ch.row_model ? ch.latency_sum / std::max(1.0, ch.latency_count) : ch.latency;
      demand += groups * (lat + ch.store + ch.restart) + unit_fills[w] * ch.xfer;
    }
  }

  ch.settle();
  // A5 / A6: fluid channel and rotation waits.
  double bank_wait = 0, bandwidth = 0, waits = 0;
  if (prefetch && units > 0) {
    std::vector<double> done(units, 0), eligible(units, 0);
    std::vector<double> writable_at(size_t(generations) + 1, 0);
    std::vector<int64_t> last_filling(size_t(generations), -1);  // per generation: its last unit with fills
    double chan_done = 0, t = 0;
    size_t assigned = 0;  // units [0, assigned) have been processed by the prefetcher
    auto assign_through = [&](size_t last, double now) {
      for (; assigned <= last && assigned < units; ++assigned) {
        size_t x = assigned;
        eligible[x] = std::max(now, writable_at[size_t(unit_gen[x])]);
        if (unit_fills[x] > 0) {
          chan_done = std::max(chan_done, eligible[x] + ch.latency + ch.xfer - ch.per_fill) + unit_fills[x] * ch.per_fill;
          last_filling[size_t(unit_gen[x])] = int64_t(x);
        }
        done[x] = chan_done;
      }
    };
    int64_t rotated = -1;
    for (size_t w = 0; w < units; ++w) {
      if (fixed_lead) {
        assign_through(w + lookahead, t);
      } else {  // bank-space rule: through the first unit whose fills reach beyond the writable bank
        while (assigned < units && (assigned <= w || unit_gen[assigned - 1] <= rotated + 1)) assign_through(assigned, t);
      }
      if (unit_gen[w] > rotated) {  // first unit reading a new generation: rotate (wait for its fills)
        for (int64_t g = rotated + 1; g <= unit_gen[w]; ++g) {
          const int64_t last = last_filling[size_t(g)];
          const bool any = last >= 0;
          double wait = any ? std::max(0.0, done[size_t(last)] + ch.store - t) : 0.0;
          double ideal = any ? eligible[size_t(last)] + ch.latency + ch.xfer + ch.store : t;
          double bw = std::min(wait, std::max(0.0, ideal - t));
          bank_wait += bw;
          bandwidth += wait - bw;
          waits += wait;
          t += wait;
          if (size_t(g + 1) < writable_at.size()) writable_at[size_t(g + 1)] = t;
        }
        rotated = unit_gen[w];
      }
      t += render[w];
    }
  }
  double write_block = 0;
  if (blocking && prefetch) {
    write_block = std::max(0.0, fills * ch.write - waits * std::min(1.0, ch.write / ch.per_fill));
  }

  const double cycles = ideal_total + port_total + waits + write_block + demand;
  auto u64 = [](double v) { return uint64_t(std::llround(std::max(0.0, v))); };
  st.set_cycles(u64(cycles));
  st.set_ideal_cycles(u64(ideal_total));
  pb::StallCycles* sc = st.mutable_stall_cycles();
  sc->set_demand_miss(u64(demand));
  sc->set_bank_wait(u64(bank_wait));
  sc->set_write_block(u64(write_block));
  sc->set_bandwidth(u64(bandwidth));
  sc->set_port_contention(u64(port_total));
  const double hz = c.clock_mhz() * 1e6;
  st.set_frame_seconds(cycles / hz);
  st.set_fps(cycles > 0 ? hz / cycles : 0);
  st.set_hazards(0);
  st.set_main_cache_reads(u64(reads_total));
  st.set_post_cache_hits(u64(8.0 * double(info.sample_count()) - reads_total));
  st.set_rdram_bytes(u64(fills) * ch.fill_bytes_unit * 8);
  st.set_subcube_fills(u64(fills));
  st.set_bank_rotations(uint64_t(generations));
  st.set_subcubes_touched(sum.distinct_subcubes());
  st.set_max_unit_reads(u64(max_unit_reads));
  return st;
}

}  // namespace

pb::FrameStats estimate_analytic_summary(const pb::FrameInfo& info, const pb::FrameSummary& sum,
                                         const pb::MemoryConfig& c, const uint32_t dims[3]) {
  ContentionModel contention(c);
  return estimate_with(info, sum, c, dims, contention);
}

pb::FrameStats estimate_analytic_frame(const FrameTrace& frame, const pb::MemoryConfig& config, const uint32_t dims[3]) {
  const pb::FrameSummary sum = compute_frame_summary(frame, config.segment_rows());
  return estimate_analytic_summary(frame.info, sum, config, dims);
}

pb::ReplayReport estimate_analytic(const TraceReader& trace, const pb::MemoryConfig& config,
                                   const ReplayOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_memory_config(config, "config");
  const pb::TraceHeader& h = trace.header();
  if (h.renderer().subcube_edge() != config.subcube_edge()) {
    throw Error(trace.path(), "header", "trace sub-cube edge " + std::to_string(h.renderer().subcube_edge()) +
                                            " differs from the config's subcube_edge " +
                                            std::to_string(config.subcube_edge()));
  }
  const uint32_t dims[3] = {h.volume().dim_x(), h.volume().dim_y(), h.volume().dim_z()};
  const FrameRange range = resolve_frame_range(options.frames, trace.frame_count(), trace.path());
  const uint32_t first = range.first, end = range.end;
  bool voxel_level = false;
  for (const std::string& l : h.levels()) voxel_level |= l == "voxel";
  pb::ReplayReport report;
  describe_analytic_level(&report);
  report.set_frame_first(first);
  report.set_frame_count(end - first);
  pb::FrameStats* tot = report.mutable_totals();
  Progress progress;
  progress.frames_total = end - first;
  ContentionModel contention(config);  // its memo serves every frame
  std::string on_the_fly;  // why a summary was computed from the streams (first reason met), else empty
  for (uint32_t f = first; f < end; ++f) {
    // only the summary this config uses is parsed (a 512^3 frame's 128-row cut is most of the chunk)
    pb::FrameInfo info = trace.read_frame_info(f, /*with_summary=*/true, config.segment_rows());
    // The summary is all this level reads. The frame's other chunks are checked by their headers only
    // (framing, header checksums, the index): hashing their payloads would cost time in proportion to
    // the frame's samples (about 4 ms per frame on a 256^3 fly-through, against a budget of 1 ms); a
    // damaged payload this level never reads cannot change its estimate, and every other level refuses it.
    trace.verify_frame_chunk_headers(f);
    std::string why;
    const pb::FrameSummary* recorded = recorded_summary_for(info, config.segment_rows());
    if (!info.has_summary()) {
      why = "the trace has no FRAME_INFO summary (written before format 1.1)";
    } else if (recorded == nullptr) {
      std::string cuts = "0";
      for (const pb::FrameSummary& s : info.segment_summaries()) cuts += ", " + std::to_string(s.segment_rows());
      why = "no recorded summary is cut for segment_rows " + std::to_string(config.segment_rows()) + " (recorded: " +
            cuts + ")";
    } else if (recorded->parity_changes_size() == 0 && voxel_level) {
      why = "the recorded summary lacks the sample-step counts";
    }
    pb::FrameSummary computed;
    if (!why.empty()) {
      FrameTrace frame = trace.read_frame(f, StreamSelection{true, voxel_level});
      if (!frame.has_subcubes) throw Error(trace.path(), "frame " + std::to_string(f), "no sub-cube stream");
      computed = compute_frame_summary(frame, config.segment_rows());
      if (on_the_fly.empty()) on_the_fly = why;
    } else {
      validate_frame_summary(info, *recorded, trace.path());  // the cut it uses, not every recorded one
    }
    pb::FrameStats st = estimate_with(info, why.empty() ? *recorded : computed, config, dims, contention);
    add_frame_stats(tot, st);
    *report.add_frames() = st;
    if (options.progress) {
      progress.frames_done += 1;
      progress.samples_done += st.samples();
      progress.elapsed_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      options.progress(progress);
    }
  }
  report.set_analytic_summary(on_the_fly.empty() ? "recorded" : "computed on the fly: " + on_the_fly);
  tot->set_fps(tot->frame_seconds() > 0 ? double(end - first) / tot->frame_seconds() : 0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  pb::ReplaySpeed* sp = report.mutable_replay_speed();
  sp->set_wall_seconds(wall);
  sp->set_samples_per_second(wall > 0 ? double(tot->samples()) / wall : 0);
  sp->set_threads(1);
  return report;
}

}  // namespace volmem::replay
