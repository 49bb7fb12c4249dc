// Analytic fidelity level: a closed-form estimate per work unit from the trace's counts (FRAME_INFO and
// the sub-cube stream; never the voxel stream) and the memory config. MODEL.md §8 states the same
// formula; the numbers below refer to its steps.
//
// Inputs per work unit w (MODEL §1 work units, from the sub-cube stream): samples n_w, rows r_w,
// first touches T_w (the rows' touch counts) and Need(w) (touch lists concatenated, repeats dropped).
//
// A1 ideal:  L_w = ceil(n_w / P); ideal = sum L_w (exact).
// A2 post-cache miss rate, from counts: the L1 length of the sample step is estimated from the touch
//    density. A sample's 2x2x2 footprint reaches into (1+1/n)^3 sub-cubes on average; each crossing
//    of a sub-cube boundary plane adds (1+1/n)^2; a row crosses S*|d_a|/n planes per axis. So
//        |d|_1 ~= n * (T_w - r_w (1+1/n)^3) / ((1+1/n)^2 n_w)      (clamped to >= 0)
//    A unit's voxel of parity u changes every second base step along each axis, so with >= 1 entry
//        m_w = min(1, |d|_1 / 2) per (sample, unit), the first sample of a row missing on all 8;
//        reads_w = 8 (r_w + (n_w - r_w) m_w); with no post-cache reads_w = 8 n_w.
// A3 port contention (P > ports R): two pipelines collide in a cycle when their missing unit sets
//    overlap. A base step on one axis misses 4 units; steps on different axes always share units, on
//    the same axis half the time, so per sample p_c ~= 0.75 |d|_1^2 + 2 |d|_1 / row + 1 / row^2
//    (row = samples per row; row starts miss all 8 units). Stall per sample for one pipeline:
//        s = C(P-1, R) p_c^R / (R + 1)
//    and the unit's read throughput caps the work unit: render_w = max(L_w (1 + s), reads_w / (8 R)).
// A4 fills, generations, rotations (prefetch on): work units are grouped into generations as the
//    prefetcher fills them. Bank-space lead (the default): a generation takes fills until its C slots
//    are full, the unit that overflows it split over it and the next. Fixed lead L: a generation takes
//    the fills of L+1 consecutive units (the prefetcher processes unit w+L just before the renderer
//    rotates at w, MODEL §9.6) or fewer if its C slots fill first. A needed sub-cube is resident if it was filled at most R-1 generations before the
//    unit's own (R = banks - 1); otherwise it is filled again. Fills F = sum of those.
// A5 timing: a fluid channel (xfer unrounded, store = the SRAM store after the last byte). Per fill
//    t_f = max(xfer, (lat + xfer) / K). Unit x's fills are eligible when the prefetcher processes x
//    (bank-space lead: when the unit before it fits the writable bank; fixed lead: at the start of
//    x - L) and its generation's bank is writable (the previous generation's rotation); they leave the
//    channel at
//        done_x = max(done_{x-1}, eligible_x + lat + xfer - t_f) + F_x t_f.
//    At the first unit of each generation the renderer waits for its generation's last fill:
//        wait = max(0, done_last + store - t); bank_wait = min(wait, max(0, ideal_last - t)) with
//        ideal_last = eligible_last + lat + xfer + store; bandwidth = wait - bank_wait.
// A6 blocking cache: every fill's SRAM write (w = ceil((n/2)^3 / write rate) cycles) freezes the
//    renderer except those hidden in a rotation wait: write_block = max(0, F w - sum(wait) min(1, w / t_f)).
// A7 no prefetch: a demand cache of B C slots with round-robin placement; a touch misses if the
//    sub-cube was never filled or more than (B - 1/2) C fills happened since. The misses of one
//    sample (same row and touch ordinal) are one group:
//        demand_miss = sum over groups (lat + k xfer + store + restart).
// Hazards are not modelled (0). cycles = sum(render_w) + waits + write_block + demand_miss.
#include "analytic.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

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
  uint64_t row_bytes = 1, previous_last_byte = 0;
  bool have_previous = false;
  double latency_sum = 0;
  uint64_t latency_count = 0;

  // Latency of the next fill in assignment order (updates the row state), counted into the average.
  double next_fill_latency(uint64_t subcube) {
    double lat = latency;
    if (row_model) {
      const uint64_t first = subcube * fill_bytes_unit;
      const bool hit = have_previous && first / row_bytes == previous_last_byte / row_bytes;
      have_previous = true;
      previous_last_byte = first + fill_bytes_unit - 1;
      lat = hit ? hit_latency : miss_latency;
    }
    latency_sum += lat;
    ++latency_count;
    return lat;
  }
  // After the fills are known: the average latency and the per-fill channel time t_f.
  void settle() {
    if (latency_count) latency = latency_sum / double(latency_count);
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

struct Unit {
  uint64_t samples = 0, rows = 0, touches = 0;
  std::vector<uint32_t> rows_index;  // into FrameTrace::rows, render order
  std::vector<uint64_t> need;        // Need(w), in the prefetcher's order
};

// A set of sub-cube ids that is cheap per insert: a bitmap over the sub-cube grid when the grid has at
// most 2^28 sub-cubes (32 MiB), else a hash set. clear() only resets the bits that were set.
class IdSet {
 public:
  explicit IdSet(uint64_t id_count) {
    if (id_count <= (uint64_t(1) << 28)) bits_.assign((id_count + 63) / 64, 0);
  }
  bool insert(uint64_t id) {
    if (bits_.empty()) return hashed_.insert(id).second;
    uint64_t& word = bits_[id >> 6];
    const uint64_t bit = uint64_t(1) << (id & 63);
    if (word & bit) return false;
    word |= bit;
    inserted_.push_back(id);
    return true;
  }
  void clear() {
    for (uint64_t id : inserted_) bits_[id >> 6] = 0;
    inserted_.clear();
    hashed_.clear();
  }
  uint64_t size() const { return bits_.empty() ? hashed_.size() : inserted_.size(); }

 private:
  std::vector<uint64_t> bits_;
  std::vector<uint64_t> inserted_;
  std::unordered_set<uint64_t> hashed_;
};

// MODEL §1 work units: slices, or (segment, slice) pairs segment-major. Need(w) is the prefetcher's:
// ORACLE the touch lists concatenated in first-touch order, GEOMETRIC the engine's scan conversion of
// the slice plane from the frame geometry (replay::geometric_need, a function of the geometry only).
std::vector<Unit> units_of(const FrameTrace& t, const pb::MemoryConfig& c, const uint32_t dims[3]) {
  const uint32_t segment_rows = c.segment_rows();
  std::vector<std::pair<uint64_t, uint32_t>> keyed;  // (segment << 32 | slice, row)
  keyed.reserve(t.rows.size());
  for (uint32_t r = 0; r < t.rows.size(); ++r) {
    if (t.rows[r].sample_count == 0) continue;
    uint64_t seg = segment_rows ? t.rows[r].v / segment_rows : 0;
    keyed.push_back({(seg << 32) | t.rows[r].slice, r});
  }
  if (segment_rows) std::stable_sort(keyed.begin(), keyed.end(), [](auto& a, auto& b) { return a.first < b.first; });
  std::vector<Unit> out;
  std::vector<uint64_t> keys;
  uint64_t current = UINT64_MAX;
  for (auto& [key, r] : keyed) {
    if (key != current) {
      out.emplace_back();
      keys.push_back(key);
      current = key;
    }
    Unit& u = out.back();
    const RowRecord& row = t.rows[r];
    u.samples += row.sample_count;
    u.rows += 1;
    u.touches += row.touch_count;
    u.rows_index.push_back(r);
  }
  const bool geometric = c.prefetch().mode() == pb::PrefetchConfig::GEOMETRIC;
  GridInfo grid;
  grid.n = c.subcube_edge();
  for (int a = 0; a < 3; ++a) {
    grid.dims[a] = dims[a];
    grid.grid[a] = (dims[a] + grid.n - 1) / grid.n;
  }
  IdSet seen(grid.subcube_count());
  for (size_t w = 0; w < out.size(); ++w) {
    Unit& u = out[w];
    if (geometric) {
      const uint32_t slice = uint32_t(keys[w] & 0xffffffffu), segment = uint32_t(keys[w] >> 32);
      const uint32_t height = t.info.geometry().grid_height();
      const uint32_t v_begin = segment_rows ? segment * segment_rows : 0;
      const uint32_t v_end = segment_rows ? std::min(height, v_begin + segment_rows) : height;
      u.need = geometric_need(grid, t.info.geometry(), slice, v_begin, v_end);
      continue;
    }
    seen.clear();
    for (uint32_t r : u.rows_index) {
      const RowRecord& row = t.rows[r];
      for (uint32_t i = 0; i < row.touch_count; ++i) {
        uint64_t id = t.touches[row.touch_begin + i].id;
        if (seen.insert(id)) u.need.push_back(id);
      }
    }
  }
  return out;
}

double binomial(uint32_t n, uint32_t k) {
  if (k > n) return 0;
  double r = 1;
  for (uint32_t i = 1; i <= k; ++i) r = r * double(n - k + i) / double(i);
  return r;
}

}  // namespace

void describe_analytic_level(pb::ReplayReport* report) {
  report->set_fidelity("analytic");
  for (const char* m : {"ideal cycles per work unit (exact)", "post-cache reads from the touch density (estimate)",
                        "port contention from a collision probability (estimate)",
                        "fills from generation-granular residency (estimate)",
                        "rotation waits from a fluid RDRAM channel (estimate)", "blocking write time (estimate)",
                        "demand misses per sample group (estimate)"}) {
    report->add_models(m);
  }
  for (const char* d : {"hazards (not modelled, reported 0)", "per-sample timing", "exact bank slots and mapper",
                        "geometric prefetch misses (treated as the oracle)", "row-buffer hit/miss per fill"}) {
    report->add_dropped(d);
  }
}

pb::FrameStats estimate_analytic_frame(const FrameTrace& frame, const pb::MemoryConfig& c, const uint32_t dims[3]) {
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
  Channel ch = channel_of(c);
  const std::vector<Unit> units = units_of(frame, c, dims);

  pb::FrameStats st;
  st.set_frame(frame.info.frame());
  st.set_samples(frame.sample_count());

  // A1-A3: rendering time per unit.
  const double k2 = (1 + 1.0 / n) * (1 + 1.0 / n), k3 = k2 * (1 + 1.0 / n);
  std::vector<double> render(units.size());
  double reads_total = 0, ideal_total = 0, port_total = 0;
  for (size_t w = 0; w < units.size(); ++w) {
    const Unit& u = units[w];
    const double L = std::ceil(double(u.samples) / P);
    double l1 = std::max(0.0, n * (double(u.touches) - double(u.rows) * k3) / (k2 * double(u.samples)));
    double miss = c.post_cache().entries() == 0 ? 1.0 : std::min(1.0, l1 / 2);
    double reads = c.post_cache().entries() == 0 ? 8.0 * u.samples
                                                 : 8.0 * (double(u.rows) + (double(u.samples) - double(u.rows)) * miss);
    double t = L;
    if (P > ports) {
      double row_len = double(u.samples) / double(u.rows);
      double pc = c.post_cache().entries() == 0 ? 1.0
                                                : std::min(1.0, 0.75 * l1 * l1 + 2 * l1 / row_len + 1 / (row_len * row_len));
      double s = binomial(P - 1, ports) * std::pow(pc, double(ports)) / (ports + 1);
      t = std::max(L * (1 + s), reads / (8.0 * ports));
    }
    render[w] = t;
    reads_total += reads;
    ideal_total += L;
    port_total += t - L;
  }

  // A4 / A7: fills.
  std::unordered_map<uint64_t, int64_t> filled_at;  // sub-cube -> generation (prefetch) or fill count (demand)
  filled_at.reserve(frame.touches.size() / 2 + 16);
  uint64_t fills = 0;
  double demand = 0;
  std::vector<uint64_t> unit_fills(units.size(), 0);
  std::vector<int64_t> unit_gen(units.size(), 0);
  int64_t generations = 0;
  if (prefetch) {
    int64_t gen = 0;
    size_t gen_first = 0;
    uint64_t gen_fills = 0;
    auto count_new = [&](const Unit& u, int64_t g) {
      uint64_t k = 0;
      for (uint64_t id : u.need) {
        auto it = filled_at.find(id);
        if (it == filled_at.end() || g - it->second > readable - 1) ++k;
      }
      return k;
    };
    for (size_t w = 0; w < units.size(); ++w) {
      if (fixed_lead && w > 0 && w >= gen_first + lookahead + 1) {
        ++gen;
        gen_first = w;
        gen_fills = 0;
      }
      uint64_t fresh = count_new(units[w], gen);
      uint64_t carried = 0;  // bank-space rule: the part of this unit's fills that went into the full bank
      if (gen_fills > 0 && gen_fills + fresh > slots) {
        carried = fixed_lead ? 0 : slots - gen_fills;
        ++gen;
        gen_first = w;
        gen_fills = 0;
        fresh = count_new(units[w], gen);
        carried = std::min(carried, fresh);
      }
      for (uint64_t id : units[w].need) {
        auto it = filled_at.find(id);
        if (it == filled_at.end() || gen - it->second > readable - 1) {
          filled_at[id] = gen;
          ch.next_fill_latency(id);
        }
      }
      gen_fills += fresh - carried;
      unit_fills[w] = fresh;
      unit_gen[w] = gen;
      fills += fresh;
    }
    generations = units.empty() ? 0 : gen + 1;
  } else {
    const double capacity = (double(banks) - 0.5) * double(slots);
    for (size_t w = 0; w < units.size(); ++w) {
      for (uint32_t r : units[w].rows_index) {
        const RowRecord& row = frame.rows[r];
        uint32_t group_ordinal = UINT32_MAX;
        uint32_t group_size = 0;
        double group_latency = 0;
        auto close_group = [&] {
          if (group_size) demand += group_latency + group_size * ch.xfer + ch.store + ch.restart;
          group_size = 0;
        };
        for (uint32_t i = 0; i < row.touch_count; ++i) {
          const SubcubeTouch& touch = frame.touches[row.touch_begin + i];
          auto it = filled_at.find(touch.id);
          bool miss = it == filled_at.end() || double(fills) - double(it->second) >= capacity;
          if (!miss) continue;
          const double lat = ch.next_fill_latency(touch.id);
          if (touch.ordinal != group_ordinal) {
            close_group();
            group_ordinal = touch.ordinal;
            group_latency = lat;
          }
          ++group_size;
          filled_at[touch.id] = int64_t(fills);
          ++fills;
          ++unit_fills[w];
        }
        close_group();
      }
    }
  }

  ch.settle();
  // A5 / A6: fluid channel and rotation waits.
  double bank_wait = 0, bandwidth = 0, waits = 0;
  if (prefetch && !units.empty()) {
    std::vector<double> start(units.size(), 0), done(units.size(), 0), eligible(units.size(), 0);
    std::vector<double> writable_at(size_t(generations) + 1, 0);
    double chan_done = 0, t = 0;
    size_t assigned = 0;  // units [0, assigned) have been processed by the prefetcher
    auto assign_through = [&](size_t last, double now) {
      for (; assigned <= last && assigned < units.size(); ++assigned) {
        size_t x = assigned;
        eligible[x] = std::max(now, writable_at[size_t(unit_gen[x])]);
        if (unit_fills[x] > 0) {
          chan_done = std::max(chan_done, eligible[x] + ch.latency + ch.xfer - ch.per_fill) +
                      double(unit_fills[x]) * ch.per_fill;
        }
        done[x] = chan_done;
      }
    };
    int64_t rotated = -1;
    for (size_t w = 0; w < units.size(); ++w) {
      start[w] = t;
      if (fixed_lead) {
        assign_through(w + lookahead, t);
      } else {  // bank-space rule: through the first unit whose fills reach beyond the writable bank
        while (assigned < units.size() && (assigned <= w || unit_gen[assigned - 1] <= rotated + 1))
          assign_through(assigned, t);
      }
      if (unit_gen[w] > rotated) {  // first unit reading a new generation: rotate (wait for its fills)
        for (int64_t g = rotated + 1; g <= unit_gen[w]; ++g) {
          size_t last = 0;
          bool any = false;
          for (size_t x = 0; x < assigned; ++x) {
            if (unit_gen[x] == g && unit_fills[x] > 0) { last = x; any = true; }
          }
          double wait = any ? std::max(0.0, done[last] + ch.store - t) : 0.0;
          double ideal = any ? eligible[last] + ch.latency + ch.xfer + ch.store : t;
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
    write_block = std::max(0.0, double(fills) * ch.write - waits * std::min(1.0, ch.write / ch.per_fill));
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
  st.set_post_cache_hits(u64(8.0 * double(frame.sample_count()) - reads_total));
  st.set_rdram_bytes(fills * ch.fill_bytes_unit * 8);
  st.set_subcube_fills(fills);
  st.set_bank_rotations(uint64_t(generations));
  IdSet distinct(uint64_t((dims[0] + n - 1) / n) * ((dims[1] + n - 1) / n) * ((dims[2] + n - 1) / n));
  for (const SubcubeTouch& t : frame.touches) distinct.insert(t.id);
  st.set_subcubes_touched(distinct.size());
  st.set_max_unit_reads(u64(reads_total / 8));
  return st;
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
  pb::ReplayReport report;
  describe_analytic_level(&report);
  report.set_frame_first(first);
  report.set_frame_count(end - first);
  pb::FrameStats* tot = report.mutable_totals();
  Progress progress;
  progress.frames_total = end - first;
  for (uint32_t f = first; f < end; ++f) {
    FrameTrace frame = trace.read_frame(f, StreamSelection{true, false});
    if (!frame.has_subcubes) throw Error(trace.path(), "frame " + std::to_string(f), "no sub-cube stream");
    pb::FrameStats st = estimate_analytic_frame(frame, config, dims);
    add_frame_stats(tot, st);
    *report.add_frames() = st;
    if (options.progress) {
      progress.frames_done += 1;
      progress.samples_done += st.samples();
      progress.elapsed_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      options.progress(progress);
    }
  }
  tot->set_fps(tot->frame_seconds() > 0 ? double(end - first) / tot->frame_seconds() : 0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  pb::ReplaySpeed* sp = report.mutable_replay_speed();
  sp->set_wall_seconds(wall);
  sp->set_samples_per_second(wall > 0 ? double(tot->samples()) / wall : 0);
  sp->set_threads(1);
  return report;
}

}  // namespace volmem::replay
