// Reference simulator: replay/MODEL.md implemented literally, one pipeline cycle per loop iteration.
// Section numbers in the comments (§n, §9.n, Cn) point at the rule of MODEL.md being implemented.
#include "reference_sim.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <list>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

namespace volmem::reference {

const char* stall_cause_name(int cause) {
  static const char* const kNames[kStallCauses] = {"demand_miss", "bank_wait", "write_block", "bandwidth",
                                                   "port_contention"};
  return (cause >= 0 && cause < kStallCauses) ? kNames[cause] : "?";
}

std::vector<WorkUnit> work_units(const FrameTrace& frame, uint32_t segment_rows) {
  // §1: with S_z = 0 the slices in render order; with S_z > 0 (segment, slice) pairs, segment-major.
  std::map<std::pair<uint32_t, uint32_t>, WorkUnit> by_key;
  std::vector<WorkUnit> whole_slices;
  for (uint32_t r = 0; r < frame.rows.size(); ++r) {
    const RowRecord& row = frame.rows[r];
    if (row.sample_count == 0) continue;
    if (segment_rows == 0) {
      if (whole_slices.empty() || whole_slices.back().slice != row.slice) {
        whole_slices.push_back(WorkUnit{row.slice, 0, {}});
      }
      whole_slices.back().rows.push_back(r);
    } else {
      uint32_t segment = row.v / segment_rows;
      WorkUnit& unit = by_key[{segment, row.slice}];
      unit.slice = row.slice;
      unit.segment = segment;
      unit.rows.push_back(r);
    }
  }
  if (segment_rows == 0) return whole_slices;
  std::vector<WorkUnit> out;
  for (auto& entry : by_key) out.push_back(std::move(entry.second));
  return out;
}

namespace {

using Voxel = std::array<int64_t, 3>;

// C1: ns to cycles with ceil, guarded against products that are exact in decimal.
int64_t ns_to_cycles(double ns, double clock_mhz) {
  return static_cast<int64_t>(std::ceil(ns * clock_mhz / 1000.0 - 1e-9));
}

// §5: the RDRAM channel keeps time in ticks of 1/4096 pipeline cycle.
constexpr int64_t kTick = 4096;
int64_t ns_to_ticks(double ns, double clock_mhz) {
  if (ns <= 0) return 0;
  return static_cast<int64_t>(std::ceil(ns * clock_mhz / 1000.0 * double(kTick) - 1e-6));
}

struct Assignment {
  bool present = false;
  int64_t generation = 0;
  uint32_t slot = 0;
  int64_t tag = 0;  // the work unit whose processing (or demand fetch) made it (§9.2)
};

struct MapperEntry {
  Assignment newest, older;
};

struct Fill {
  uint64_t subcube = 0;
  int64_t generation = 0;
  uint32_t slot = 0;
  int64_t processed_at = 0;       // prefetch processing time, or the cycle of the demand miss
  bool demand_without_prefetch = false;
  int64_t latency = 0;            // ticks (1/4096 cycle): request to first data
  bool issued = false;
  int64_t issue = 0, data_start = 0, bus_done = 0;  // ticks: the channel is not rounded to cycles
  int64_t done = 0;               // cycle: stored in the SRAM
  int64_t write_start = 0;        // blocking cache: the SRAM write occupies [write_start, done)
  bool applied = false;           // its data is in the slot
};

struct Read {
  int unit = 0;
  uint64_t subcube = 0;
  bool granted = false;
};

enum class PipeState { kIdle, kChecking, kReady };

struct Pipeline {
  uint64_t next = 0, end = 0;      // work-unit ordinals still to do: [next, end)
  PipeState state = PipeState::kIdle;
  std::vector<Read> reads;         // the current sample's main-cache reads
  std::vector<Voxel> miss_voxels;  // voxel of each read (same order), inserted at completion
  std::vector<std::pair<int, Voxel>> hits;  // (unit, voxel) served by the post-cache
  int check_phase = 0;             // 0: demand check, 1: waiting for demand fills, 2: rotation check
  std::vector<size_t> demand_fills;
  bool sample_had_demand = false;
  int64_t restart_until = -1;      // §7: the stall/restart after a demand miss ends here
  uint64_t samples_done = 0;
  int64_t last_completion = -1;
  uint64_t stalls[kStallCauses] = {0, 0, 0, 0, 0};
  bool has_work() const { return next < end; }
};

class Simulator {
 public:
  Simulator(const FrameTrace& frame, const pb::MemoryConfig& config, const SimSetup& setup)
      : frame_(frame), config_(config), setup_(setup) {
    n_ = config.subcube_edge();
    for (int a = 0; a < 3; ++a) grid_[a] = (setup.dims[a] + n_ - 1) / n_;
    pipelines_ = std::max<uint32_t>(1, config.pipelines());
    ports_ = std::max<uint32_t>(1, config.read_ports_per_unit());
    banks_ = config.cache().banks();
    readable_ = banks_ - 1;
    slots_ = setup.bank_size_voxels / (uint64_t(n_) * n_ * n_);
    if (slots_ == 0) throw std::logic_error("reference: bank holds no sub-cube");
    lookahead_ = config.prefetch().lookahead_slices();
    fixed_lead_ = config.prefetch().lead() == pb::PrefetchConfig::FIXED_UNITS;
    restart_ = ns_to_cycles(config.prefetch().miss_restart_ns(), config.clock_mhz());
    prefetch_ = config.prefetch().mode() != pb::PrefetchConfig::NONE;
    blocking_ = config.cache().blocking();
    post_entries_ = config.post_cache().entries();
    lru_ = config.post_cache().replacement() == pb::PostCacheConfig::LRU;
    // §5 RDRAM channel.
    const pb::RdramConfig& rd = config.rdram();
    uint64_t half = n_ / 2;
    uint64_t raw_bytes = half * half * half * 2;
    uint64_t granule = std::max<uint32_t>(1, rd.transfer_granule_bytes());
    fill_bytes_ = (raw_bytes + granule - 1) / granule * granule;
    // §5: the data bus moves a fill in fill_bytes / sustained, in ticks of 1/4096 cycle (nearest).
    xfer_ = std::max<int64_t>(1, std::llround(double(fill_bytes_) * config.clock_mhz() / rd.sustained_bandwidth_mbs() * kTick));
    outstanding_ = std::max<uint32_t>(1, rd.outstanding_requests());
    row_model_ = rd.row_hit_ns() > 0;  // C2
    sram_write_ = ns_to_cycles(rd.sram_write_ns(), config.clock_mhz());
    request_latency_ = ns_to_ticks(rd.request_latency_ns(), config.clock_mhz());
    row_hit_ = ns_to_ticks(rd.row_hit_ns(), config.clock_mhz());
    row_miss_ = ns_to_ticks(rd.row_miss_ns(), config.clock_mhz());
    const double unit_voxels = double(half * half * half);  // one fill's voxels per unit
    write_cycles_ = std::max<int64_t>(
        1, static_cast<int64_t>(std::ceil(unit_voxels / config.cache().sram_write_voxels_per_cycle() - 1e-9)));
    row_bytes_ = std::max<uint32_t>(1, rd.row_bytes());
    post_caches_.assign(size_t(pipelines_) * 8, {});
    writable_since_[0] = 0;  // §5: generation 0's bank is writable from time 0
  }

  FrameResult run() {
    units_ = work_units(frame_, config_.segment_rows());
    FrameResult result;
    std::set<uint64_t> touched;
    for (const SubcubeTouch& t : frame_.touches) touched.insert(t.id);
    result.subcubes_touched = touched.size();

    for (size_t w = 0; w < units_.size(); ++w) {
      run_work_unit(w, result);
    }
    result.samples = frame_.sample_count();
    result.hazards = hazards_;
    result.main_cache_reads = main_cache_reads_;
    result.post_cache_hits = post_cache_hits_;
    result.subcube_fills = fills_.size();
    result.rdram_bytes = fills_.size() * fill_bytes_ * 8;
    result.bank_rotations = rotations_;
    result.max_unit_reads = *std::max_element(unit_reads_.begin(), unit_reads_.end());
    return result;
  }

 private:
  // ---------------------------------------------------------------- work units and pipelines (§1-§3)
  void run_work_unit(size_t w, FrameResult& result) {
    current_unit_ = int64_t(w);
    collect_samples(units_[w]);
    const uint64_t n = samples_.size();
    const uint64_t chunk = (n + pipelines_ - 1) / pipelines_;
    pipes_.assign(pipelines_, Pipeline{});
    for (uint32_t k = 0; k < pipelines_; ++k) {
      pipes_[k].next = std::min<uint64_t>(n, k * chunk);
      pipes_[k].end = std::min<uint64_t>(n, (k + 1) * chunk);
    }
    const int64_t start = now_;
    // §5 prefetcher: at time 0 it processes units 0..L, afterwards unit w+L at the start of unit w
    // (§9.6: before the renderer takes its first samples).
    if (prefetch_ && !fixed_lead_) {
      // Bank-space lead: unit w itself, then following units while the next fill would still go
      // into the writable bank (the unit that overflows it is taken too).
      while (prefetched_ < units_.size() && (prefetched_ <= w || next_position().first <= writable_gen_))
        process_prefetch(prefetched_++);
    } else if (prefetch_) {
      if (w == 0) {
        for (size_t j = 0; j <= lookahead_ && j < units_.size(); ++j) process_prefetch(j);
      } else if (w + lookahead_ < units_.size()) {
        process_prefetch(w + lookahead_);
      }
    }
    while (std::any_of(pipes_.begin(), pipes_.end(), [](const Pipeline& p) { return p.has_work(); })) {
      step_cycle();
      ++now_;
    }
    // §3: the critical pipeline is the one whose last sample completes last (ties: lowest index).
    int critical = -1;
    for (uint32_t k = 0; k < pipelines_; ++k) {
      if (pipes_[k].samples_done == 0) continue;
      if (critical < 0 || pipes_[k].last_completion > pipes_[critical].last_completion) critical = int(k);
    }
    const Pipeline& cp = pipes_[critical];
    const int64_t cycles = cp.last_completion - start + 1;
    uint64_t stall_sum = 0;
    for (int s = 0; s < kStallCauses; ++s) {
      result.stalls[s] += cp.stalls[s];
      stall_sum += cp.stalls[s];
    }
    if (uint64_t(cycles) != cp.samples_done + stall_sum) {
      throw std::logic_error("reference: work unit " + std::to_string(w) + " takes " + std::to_string(cycles) +
                             " cycles but its critical pipeline has " + std::to_string(cp.samples_done) +
                             " samples and " + std::to_string(stall_sum) + " stalls");
    }
    result.cycles += uint64_t(cycles);
    result.ideal_cycles += chunk;
    now_ = cp.last_completion + 1;  // §2 barrier: the next unit starts in the following cycle
  }

  void collect_samples(const WorkUnit& unit) {
    samples_.clear();
    for (uint32_t r : unit.rows) {
      for_each_sample(frame_, frame_.rows[r], [&](uint32_t, int64_t x, int64_t y, int64_t z) {
        samples_.push_back(Voxel{x >> kFracBits, y >> kFracBits, z >> kFracBits});
      });
    }
  }

  // One pipeline cycle (§2, §3, §9.3, §9.4, C7).
  void step_cycle() {
    apply_completed_fills();
    issue_fills();
    // A check that froze everyone resumes first; while it still waits the whole cycle is frozen.
    for (uint32_t k = 0; k < pipelines_; ++k) {
      if (pipes_[k].state == PipeState::kChecking) {
        if (!run_checks(k)) return;
        pipes_[k].state = PipeState::kReady;
      }
    }
    // C7 / §9.4: in blocking mode a cycle in which a fill writes the SRAM is write_block.
    if (blocking_ && some_fill_writing()) {
      stall_all(kWriteBlock);
      return;
    }
    // Pipelines in index order take their next sample and run its checks (§9.3).
    for (uint32_t k = 0; k < pipelines_; ++k) {
      Pipeline& p = pipes_[k];
      if (!p.has_work()) continue;
      if (p.state == PipeState::kIdle) take_sample(k);
      if (p.state == PipeState::kChecking) {
        if (!run_checks(k)) return;
        p.state = PipeState::kReady;
      }
    }
    // Read ports, rotating priority (§2).
    for (int u = 0; u < 8; ++u) {
      uint32_t granted = 0;
      for (uint32_t i = 0; i < pipelines_; ++i) {
        uint32_t k = uint32_t((uint64_t(now_) + i) % pipelines_);
        Pipeline& p = pipes_[k];
        if (p.state != PipeState::kReady) continue;
        for (Read& r : p.reads) {
          if (r.unit == u && !r.granted && granted < ports_) {
            r.granted = true;
            ++granted;
          }
        }
      }
    }
    for (uint32_t k = 0; k < pipelines_; ++k) {
      Pipeline& p = pipes_[k];
      if (p.state != PipeState::kReady) continue;
      bool all = std::all_of(p.reads.begin(), p.reads.end(), [](const Read& r) { return r.granted; });
      if (all) {
        complete_sample(k);
      } else {
        ++p.stalls[kPortContention];
      }
    }
  }

  void stall_all(int cause) {
    for (Pipeline& p : pipes_) {
      if (p.has_work()) ++p.stalls[cause];
    }
  }

  // The sample's reads: post-cache misses, one per unit at most (§2).
  void take_sample(uint32_t k) {
    Pipeline& p = pipes_[k];
    const Voxel& base = samples_[p.next];
    p.reads.clear();
    p.miss_voxels.clear();
    p.hits.clear();
    for (int u = 0; u < 8; ++u) {
      Voxel v;
      for (int a = 0; a < 3; ++a) {
        int64_t parity = (u >> a) & 1;
        v[a] = base[a] + ((parity - base[a]) & 1);  // the voxel of parity u in {b..b+1}^3
      }
      const std::list<Voxel>& cache = post_caches_[size_t(k) * 8 + u];
      if (std::find(cache.begin(), cache.end(), v) != cache.end()) {
        p.hits.push_back({u, v});
      } else {
        p.reads.push_back(Read{u, subcube_of(v), false});
        p.miss_voxels.push_back(v);
      }
    }
    p.state = PipeState::kChecking;
    p.check_phase = 0;
    p.sample_had_demand = false;
    p.restart_until = -1;
    p.demand_fills.clear();
  }

  uint64_t subcube_of(const Voxel& v) const {
    return uint64_t(v[0] / n_) + grid_[0] * (uint64_t(v[1] / n_) + grid_[1] * uint64_t(v[2] / n_));
  }

  void complete_sample(uint32_t k) {
    Pipeline& p = pipes_[k];
    // §4 / §9.3: hazard check in the completion cycle, through the assignment the read uses.
    for (const Read& r : p.reads) {
      const Assignment& a = assignment_for_read(r.subcube);
      auto it = slot_content_.find({uint32_t(a.generation % banks_), a.slot});
      if (it == slot_content_.end() || it->second != r.subcube) ++hazards_;
      ++unit_reads_[r.unit];
    }
    main_cache_reads_ += p.reads.size();
    post_cache_hits_ += p.hits.size();
    if (post_entries_ > 0) {
      for (auto& [unit, voxel] : p.hits) {
        std::list<Voxel>& cache = post_caches_[size_t(k) * 8 + unit];
        if (lru_) {  // LRU: a hit refreshes the entry; FIFO: hits do not reorder
          cache.remove(voxel);
          cache.push_back(voxel);
        }
      }
      for (size_t i = 0; i < p.reads.size(); ++i) {
        std::list<Voxel>& cache = post_caches_[size_t(k) * 8 + p.reads[i].unit];
        cache.push_back(p.miss_voxels[i]);
        if (cache.size() > post_entries_) cache.pop_front();
      }
    }
    p.samples_done += 1;
    p.last_completion = now_;
    p.next += 1;
    p.state = PipeState::kIdle;
  }

  // ---------------------------------------------------------------- checks (§5, §7, §9.3-§9.5)
  // Returns true when the sample may proceed; false when everyone is frozen this cycle (the stall is
  // attributed here).
  bool run_checks(uint32_t k) {
    Pipeline& p = pipes_[k];
    if (p.check_phase == 0) {
      demand_check(p);
      p.check_phase = prefetch_ ? 2 : 1;
    }
    if (p.check_phase == 1) {  // §7 without prefetch: frozen [t, done_f + restart) of the sample's fills
      int64_t last_done = 0;
      for (size_t f : p.demand_fills) {
        if (!(fills_[f].issued && fills_[f].done <= now_)) {
          stall_all(kDemandMiss);
          return false;
        }
        last_done = std::max(last_done, fills_[f].done);
      }
      if (p.restart_until < 0) p.restart_until = last_done + restart_;
      if (now_ < p.restart_until) {
        stall_all(kDemandMiss);
        return false;
      }
      return true;
    }
    // §5 rotation, repeated while the sample reads a generation >= the writable one.
    while (true) {
      int64_t newest = -1;
      for (const Read& r : p.reads) newest = std::max(newest, assignment_for_read(r.subcube).generation);
      if (newest < writable_gen_) {
        wait_active_ = false;
        if (p.sample_had_demand) {  // §7: the stall and restart after a late prefetch's demand fill
          if (p.restart_until < 0) p.restart_until = now_ + restart_;
          if (now_ < p.restart_until) {
            stall_all(kDemandMiss);
            return false;
          }
        }
        return true;
      }
      const int64_t k_gen = writable_gen_;
      if (!wait_active_ || wait_generation_ != k_gen) {
        wait_active_ = true;
        wait_generation_ = k_gen;
        wait_start_ = now_;
      }
      if (generation_complete(k_gen)) {
        rotate();
        continue;  // the next check starts now (C8)
      }
      stall_all(rotation_wait_cause(p, k_gen));
      return false;
    }
  }

  void demand_check(Pipeline& p) {
    std::set<uint64_t> missing;  // id order (§7)
    for (const Read& r : p.reads) {
      auto it = mapper_.find(r.subcube);
      if (prefetch_) {
        if (it == mapper_.end()) missing.insert(r.subcube);  // §9.5: in no Need list so far
      } else {
        if (it == mapper_.end() || !valid(it->second)) missing.insert(r.subcube);  // C6
      }
    }
    for (uint64_t x : missing) {
      p.demand_fills.push_back(assign_fill(x, now_, current_unit_, !prefetch_));
    }
    if (!missing.empty()) {
      p.sample_had_demand = true;
      issue_fills();
    }
  }

  int rotation_wait_cause(const Pipeline& p, int64_t gen) const {
    if (p.sample_had_demand) return kDemandMiss;  // §9.5
    // §5: the last fill f of the generation; cycles after max(t, ideal_f) are bandwidth.
    const Fill* last = nullptr;
    for (size_t i = fills_.size(); i-- > 0 && !last;) {
      if (fills_[i].generation == gen) last = &fills_[i];
    }
    int64_t ideal = ceil_cycles(eligible_time(*last).value() * kTick + last->latency + xfer_) + sram_write_;
    return now_ >= std::max(wait_start_, ideal) ? kBandwidth : kBankWait;
  }

  bool generation_complete(int64_t gen) const {
    for (size_t i = first_unapplied_; i < fills_.size(); ++i) {  // applied fills are complete
      const Fill& f = fills_[i];
      if (f.generation == gen && !(f.issued && f.done <= now_)) return false;
    }
    return true;
  }

  void rotate() {
    // §5: generation k becomes readable (and closed); the bank of k+1 becomes writable now (§9.4).
    const int64_t k = writable_gen_;
    if (open_gen_ == k) open_closed_ = true;
    writable_gen_ = k + 1;
    writable_since_[k + 1] = now_;
    ++rotations_;
    wait_active_ = false;
    issue_fills();
  }

  // ---------------------------------------------------------------- prefetcher (§5)
  std::vector<uint64_t> need(size_t w) const {
    const WorkUnit& unit = units_[w];
    if (config_.prefetch().mode() == pb::PrefetchConfig::GEOMETRIC && setup_.geometric_need) {
      return setup_.geometric_need(frame_, unit);
    }
    std::vector<uint64_t> out;  // ORACLE: row touch lists concatenated, repeats dropped
    std::set<uint64_t> seen;
    for (uint32_t r : unit.rows) {
      const RowRecord& row = frame_.rows[r];
      for (uint32_t i = 0; i < row.touch_count; ++i) {
        uint64_t id = frame_.touches[row.touch_begin + i].id;
        if (seen.insert(id).second) out.push_back(id);
      }
    }
    return out;
  }

  void process_prefetch(size_t w) {
    const std::vector<uint64_t> needed = need(w);
    // §5 step 2: valid mapped sub-cubes, and the iteration for M.
    auto mapped_gen = [&](uint64_t x) -> std::optional<int64_t> {
      auto it = mapper_.find(x);
      if (it == mapper_.end() || !valid(it->second)) return std::nullopt;
      return it->second.newest.generation;
    };
    auto [open_g, open_s] = next_position();
    auto last_fill_generation = [&](uint64_t count) { return open_g + int64_t((open_s + count - 1) / slots_); };
    auto non_resident = [&](int64_t m) {
      std::vector<uint64_t> out;
      for (uint64_t x : needed) {
        auto g = mapped_gen(x);
        if (!g || *g < m - int64_t(readable_) + 1) out.push_back(x);
      }
      return out;
    };
    auto newest_resident = [&](int64_t m) {
      int64_t best = -1;
      for (uint64_t x : needed) {
        auto g = mapped_gen(x);
        if (g && *g >= m - int64_t(readable_) + 1) best = std::max(best, *g);
      }
      return best;
    };
    uint64_t unmapped = 0;
    int64_t newest_valid = -1;
    for (uint64_t x : needed) {
      auto g = mapped_gen(x);
      if (!g) ++unmapped; else newest_valid = std::max(newest_valid, *g);
    }
    // Rotations only move forward: w is rendered after every unit processed before it, so M is at
    // least the newest generation those read.
    int64_t m = std::max(unmapped > 0 ? open_g : newest_valid, read_floor_);
    for (int guard = 0;; ++guard) {
      if (guard > 1000000) throw std::logic_error("reference: residency iteration does not converge");
      std::vector<uint64_t> fresh = non_resident(m);
      int64_t next_m = std::max(fresh.empty() ? newest_resident(m) : last_fill_generation(fresh.size()), read_floor_);
      if (next_m == m) break;
      m = next_m;
    }
    read_floor_ = m;
    for (uint64_t x : non_resident(m)) assign_fill(x, now_, int64_t(w), false);
  }

  // C3: where the next fill goes.
  std::pair<int64_t, uint32_t> next_position() const {
    if (open_gen_ >= 0 && !open_closed_ && next_slot_ < slots_) return {open_gen_, uint32_t(next_slot_)};
    return {open_gen_ + 1, 0};
  }

  bool valid(const MapperEntry& e) const {
    // §4: opening generation g invalidates the entries of generation g - B.
    return e.newest.present && e.newest.generation > open_gen_ - int64_t(banks_);
  }

  size_t assign_fill(uint64_t subcube, int64_t when, int64_t tag, bool demand_without_prefetch) {
    auto [g, s] = next_position();
    if (g != open_gen_) {
      open_gen_ = g;
      open_closed_ = false;
    }
    next_slot_ = s + 1;
    Fill f;
    f.subcube = subcube;
    f.generation = g;
    f.slot = s;
    f.processed_at = when;
    f.demand_without_prefetch = demand_without_prefetch;
    f.latency = fill_latency(subcube);
    fills_.push_back(f);
    MapperEntry& e = mapper_[subcube];
    e.older = e.newest;
    e.newest = Assignment{true, g, s, tag};
    return fills_.size() - 1;
  }

  int64_t fill_latency(uint64_t subcube) {
    if (!row_model_) return request_latency_;
    uint64_t first_byte = subcube * fill_bytes_;
    bool hit = have_previous_fill_ && first_byte / row_bytes_ == previous_last_byte_ / row_bytes_;
    have_previous_fill_ = true;
    previous_last_byte_ = first_byte + fill_bytes_ - 1;
    return hit ? row_hit_ : row_miss_;
  }

  // §9.2 / C5: the assignment a read in the current work unit uses.
  const Assignment& assignment_for_read(uint64_t subcube) const {
    const MapperEntry& e = mapper_.at(subcube);
    if (e.newest.tag <= current_unit_) return e.newest;
    if (e.older.present) return e.older;
    return e.newest;
  }

  // ---------------------------------------------------------------- RDRAM channel (§5)
  std::optional<int64_t> eligible_time(const Fill& f) const {
    if (f.demand_without_prefetch) return f.processed_at;
    if (f.generation > writable_gen_) return std::nullopt;  // its bank is not writable yet
    return std::max(f.processed_at, writable_since_.at(f.generation));
  }

  // Issues, in assignment order, every fill that may issue in the current cycle: eligible, and one
  // of the K internal banks frees (its fill's last byte leaves the channel) before the cycle ends.
  // Times inside the channel are ticks: issue_f = max(eligible_f, issue_{f-1}, bus_done_{f-K}).
  void issue_fills() {
    while (next_issue_ < fills_.size()) {
      Fill& f = fills_[next_issue_];
      std::optional<int64_t> eligible = eligible_time(f);
      if (!eligible || *eligible > now_) return;
      int64_t issue = std::max(*eligible * kTick, next_issue_ > 0 ? fills_[next_issue_ - 1].issue : 0);
      if (next_issue_ >= outstanding_) issue = std::max(issue, fills_[next_issue_ - outstanding_].bus_done);
      if (issue >= (now_ + 1) * kTick) return;  // its bank is still busy in this cycle
      f.issued = true;
      f.issue = issue;
      int64_t previous_bus_done = next_issue_ > 0 ? fills_[next_issue_ - 1].bus_done : 0;
      f.data_start = std::max(f.issue + f.latency, previous_bus_done);
      f.bus_done = f.data_start + xfer_;
      f.done = ceil_cycles(f.bus_done) + sram_write_;  // the SRAM store is on the cache side
      f.write_start = std::max(f.issue / kTick, f.done - write_cycles_);
      ++next_issue_;
    }
  }
  static int64_t ceil_cycles(int64_t ticks) { return (ticks + kTick - 1) / kTick; }

  // Fills complete in assignment order (data_start_f >= done_{f-1}), so the ones not yet applied are
  // a suffix of fills_ starting at first_unapplied_; only that suffix is scanned.
  void apply_completed_fills() {
    while (first_unapplied_ < fills_.size()) {
      Fill& f = fills_[first_unapplied_];
      if (!(f.issued && f.done <= now_)) break;
      slot_content_[{uint32_t(f.generation % banks_), f.slot}] = f.subcube;
      f.applied = true;
      ++first_unapplied_;
    }
  }

  bool some_fill_writing() const {
    for (size_t i = first_unapplied_; i < next_issue_; ++i) {
      const Fill& f = fills_[i];
      if (f.write_start <= now_ && now_ < f.done) return true;
    }
    return false;
  }

  // ---------------------------------------------------------------- state
  const FrameTrace& frame_;
  const pb::MemoryConfig& config_;
  const SimSetup& setup_;
  uint32_t n_ = 4;
  uint64_t grid_[3] = {1, 1, 1};
  uint32_t pipelines_ = 1, ports_ = 1, banks_ = 3, readable_ = 2;
  uint64_t slots_ = 1;
  size_t lookahead_ = 2;
  bool fixed_lead_ = false;
  int64_t read_floor_ = 0;   // §5 step 2: the newest generation a processed unit reads
  size_t prefetched_ = 0;     // bank-space lead: units [0, prefetched_) processed
  int64_t restart_ = 0;       // §7 miss restart, cycles
  int64_t write_cycles_ = 1;  // §6 SRAM write of one fill
  bool prefetch_ = true, blocking_ = false, lru_ = true;
  uint32_t post_entries_ = 1;
  uint64_t fill_bytes_ = 32;
  int64_t xfer_ = 1;
  size_t outstanding_ = 4;
  bool row_model_ = false;
  int64_t sram_write_ = 0, request_latency_ = 0, row_hit_ = 0, row_miss_ = 0;
  uint64_t row_bytes_ = 2048;
  bool have_previous_fill_ = false;
  uint64_t previous_last_byte_ = 0;

  std::vector<WorkUnit> units_;
  std::vector<Voxel> samples_;  // bases of the current work unit's samples, by ordinal
  std::vector<Pipeline> pipes_;
  std::vector<std::list<Voxel>> post_caches_;  // [pipeline * 8 + unit]
  int64_t now_ = 0;
  int64_t current_unit_ = 0;

  std::map<uint64_t, MapperEntry> mapper_;
  std::map<std::pair<uint32_t, uint32_t>, uint64_t> slot_content_;  // (bank, slot) -> sub-cube
  std::vector<Fill> fills_;
  size_t next_issue_ = 0;
  size_t first_unapplied_ = 0;
  int64_t open_gen_ = -1;
  bool open_closed_ = false;
  uint64_t next_slot_ = 0;
  int64_t writable_gen_ = 0;
  std::map<int64_t, int64_t> writable_since_;
  bool wait_active_ = false;
  int64_t wait_generation_ = 0, wait_start_ = 0;

  uint64_t hazards_ = 0, main_cache_reads_ = 0, post_cache_hits_ = 0, rotations_ = 0;
  std::array<uint64_t, 8> unit_reads_{};
};

}  // namespace

FrameResult simulate_frame(const FrameTrace& frame, const pb::MemoryConfig& config, const SimSetup& setup) {
  if (!frame.has_voxels || !frame.has_subcubes) {
    throw std::logic_error("reference: the frame needs both the voxel and the sub-cube stream");
  }
  Simulator sim(frame, config, setup);
  return sim.run();
}

}  // namespace volmem::reference
