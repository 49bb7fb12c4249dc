// One frame's replay (MODEL.md §1-§8), templated on the concrete mapper and post-cache types so the
// per-sample loop makes no virtual call, no allocation and (with the dense mapper) no hash lookup.
// Voxel level (timing / data): the cycle loop over the P pipelines' chunks (§2-§7: taking samples,
// write-block freezes, port arbitration, completion), the same for both levels, and data mode's
// values and batched shading after each work unit (MODEL.md §10.3). Its
// parts live next door: the pipeline state (pipe_state.h), the resolution of a sample's reads and
// the slot checks (sample_resolution.h), the timing level's generated samples (sample_generator.h,
// ahead_generator.h) and quiet-cycle counting (quiet_cycles.h). Sub-cube level: lock-step steps
// with an event per distinct sub-cube of a work unit, post-cache reads and port arbitration
// estimated per unit (subcube_level.h).
#pragma once
#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <cstdint>
#include <optional>
#include <type_traits>
#include <vector>

#include "ahead_generator.h"
#include "image.h"
#include "memory_system.h"
#include "models.h"
#include "pipe_state.h"
#include "quiet_cycles.h"
#include "render_core.h"
#include "report.pb.h"
#include "sample_generator.h"
#include "sample_resolution.h"
#include "subcube_level.h"
#include "volume.h"

namespace volmem::replay {

struct FrameSetup {
  const FrameTrace* frame = nullptr;
  GridInfo grid;
  MemoryParams mem;
  std::vector<WorkUnit> units;
  uint32_t pipelines = 1, ports = 1, post_entries = 0;
  bool fixed_lead = false;     // prefetch.lead FIXED_UNITS: `lookahead` units ahead; else bank space
  uint32_t lookahead = 0;
  uint64_t miss_restart = 0;   // cycles a demand miss adds to its fill's stored time (prefetch.miss_restart_ns)
  bool blocking = false;
  IPrefetcher* prefetcher = nullptr;  // null: demand fetch (prefetch NONE)
  IRdram* rdram = nullptr;
  uint64_t fill_bytes_all_units = 0;
  double clock_mhz = 200;
  // data mode: the volume's quantised voxels, x fastest (what the RDRAM stores), read once per run;
  // null for a volume too large to copy, whose sub-cubes are then read from `volume` as needed
  const uint16_t* voxels = nullptr;
  const VolumeSource* volume = nullptr;
  const render::RenderSetup* render = nullptr;
  bool profile = false;        // one stats.profile entry per work unit (replay run --profile)
  // Voxel level: a second thread generates the pipelines' samples ahead of the cycle loop
  // (MODEL.md §10.2); same report either way.
  bool generate_ahead = false;
  bool exact_data_values = false;  // data mode: no straight-from-the-volume values (ReplayOptions::exact_data_values)
};

struct FrameResult {
  pb::FrameStats stats;
  std::vector<pb::HazardEvent> hazards;  // first kHazardLog
  Image image;
  uint64_t mapper_bytes = 0;
};

// Splits a frame's rows into work units (MODEL.md §1): slices, or (segment, slice) pairs.
std::vector<WorkUnit> make_work_units(const FrameTrace& frame, uint32_t segment_rows);
// The same slices from the frame's FRAME_INFO summary (cut for slices), for a frame read without its
// rows (the sub-cube level on recorded Need lists): samples and rows per unit, need_unit = its index.
std::vector<WorkUnit> make_work_units_from_summary(const FrameTrace& frame);

struct NoPostCache {
  explicit NoPostCache(uint32_t = 0) {}
  bool lookup(uint64_t, uint16_t*) { return false; }
  void insert(uint64_t, uint16_t) {}
};

// A post-cache of exactly one entry per unit: the engine tracks it as each unit's last coordinates.
struct SingleEntryPostCache {
  explicit SingleEntryPostCache(uint32_t = 1) {}
  bool lookup(uint64_t, uint16_t*) { return false; }
  void insert(uint64_t, uint16_t) {}
};

template <Mapper MapperT, class PostCacheT, bool kData>
class FrameEngine {
  static constexpr bool kSingle = std::is_same_v<PostCacheT, SingleEntryPostCache>;
  // Each pipeline's samples come generated ahead (sample_generator.h, MODEL.md §10): which units
  // miss their post-cache and whether any missing unit's sub-cube changed depend only on the
  // pipeline's own sample sequence, never on time, so the cycle loop sees a precomputed mask per
  // sample and runs the sub-cube resolution only when a unit crossed into another sub-cube. Data
  // mode runs the same cycle loop; what its reads returned is settled after each work unit
  // (MODEL.md §10.3).
  using Inline = InlineStream<PostCacheT, kSingle>;
  using Ahead = AheadStreams<PostCacheT, kSingle>;

 public:
  explicit FrameEngine(const FrameSetup& s)
      : s_(s), mem_(s.mem, s.grid.subcube_count(), s.rdram), t_(s.grid), res_(s_, mem_, t_) {
    pipes_.resize(s.pipelines);
    for (uint32_t k = 0; k < s.pipelines; ++k) {
      pipes_[k].run.index = k;
      if constexpr (kData)
        for (auto& pc : pipes_[k].data.pc) pc = PostCacheT(std::max<uint32_t>(1, s.post_entries));
    }
    if constexpr (kData) {
      batch_ = std::make_unique<render::SampleBatch>();
      if (!s.voxels) {  // about 8 MiB of sub-cubes, 64 to 4096 of them
        uint32_t bits = 12;
        while (bits > 6 && (size_t(1) << bits) * t_.n3 * 2 > (size_t(8) << 20)) --bits;
        cache_shift_ = 64 - bits;
        cache_id_.assign(size_t(1) << bits, kNoSubcube);
        cache_.resize((size_t(1) << bits) * t_.n3);
      }
      shaded_ = std::make_unique<render::BatchOut>();
    }
  }

  FrameResult run_voxel() {
    if constexpr (kData) comp_.emplace(*s_.render);
    const bool prefetch = s_.prefetcher != nullptr;
    if (s_.generate_ahead) {
      ahead_ = std::make_unique<Ahead>(*s_.frame, t_, s_.units, s_.pipelines, s_.prefetcher, s_.post_entries);
    } else {
      inline_.reserve(s_.pipelines);
      for (uint32_t k = 0; k < s_.pipelines; ++k) inline_.emplace_back(*s_.frame, t_, prefetch, s_.post_entries);
    }
    uint64_t t = 0;
    for (uint32_t w = 0; w < s_.units.size(); ++w) {
      prefetch_at_unit_start(w, t);
      t = run_voxel_unit(w, t);
    }
    if (ahead_) ahead_->add_reads(&reads_);
    for (const Inline& g : inline_) g.add_reads(&reads_);
    finish_stats(t);
    if constexpr (kData) result_.image = comp_->finish();
    return std::move(result_);
  }

  FrameResult run_subcube() {
    uint64_t t = 0;
    for (uint32_t w = 0; w < s_.units.size(); ++w) {
      prefetch_at_unit_start(w, t);
      t = run_subcube_unit(w, t);
    }
    finish_stats(t);
    // estimated (subcube_level.h): the 8 units are symmetric, so each carries an eighth
    const uint64_t reads = std::min<uint64_t>(8 * samples_, uint64_t(std::llround(main_reads_)));
    result_.stats.set_main_cache_reads(reads);
    result_.stats.set_post_cache_hits(8 * samples_ - reads);
    result_.stats.set_max_unit_reads((reads + 7) / 8);
    return std::move(result_);
  }

 private:
  using PipeT = Pipe<PostCacheT>;
  using Resolution = SampleResolution<MapperT, FrameSetup>;

  // ---- prefetch ----
  void prefetch_at_unit_start(uint32_t w, uint64_t t) {
    if (!s_.prefetcher) return;
    const uint32_t U = uint32_t(s_.units.size());
    auto process = [&](uint32_t u) {
      need_.clear();
      if (ahead_) ahead_->need(u, &need_);  // possibly computed ahead on the generator thread
      else s_.prefetcher->need(*s_.frame, s_.units[u], &need_);
      mem_.process(u, need_, t);
    };
    if (!s_.fixed_lead) {
      // Bank-space lead (MODEL.md §5, DESIGN §2.4): the unit about to be rendered, then the following
      // ones while the next fill would still go into the writable bank. The unit that overflows it is
      // taken too (its remaining fills open the next bank) and the prefetcher stops there until a
      // rotation makes that bank writable.
      while (prefetched_ < U && (prefetched_ <= w || mem_.next_fill_gen() <= mem_.writable_gen())) process(prefetched_++);
    } else if (w == 0) {
      for (uint32_t u = 0; u <= s_.lookahead && u < U; ++u) process(u);
    } else if (uint64_t(w) + s_.lookahead < U) {
      process(w + s_.lookahead);
    }
  }

  void skip_write_block(uint64_t& c, Frozen& fz) {
    if (!s_.blocking) return;
    for (uint64_t e = mem_.write_block_end(c); e > c; e = mem_.write_block_end(c)) {
      fz.write_block += e - c;
      c = e;
    }
  }

  // The pipeline's next generated block (the previous one is fully consumed).
  void refill(PipeT& p) {
    BlockCursor& b = p.gen;
    b.blk = ahead_ ? ahead_->next(p.run.index) : inline_[p.run.index].next();
    b.pos = 0;
    b.len = b.blk->len;
  }

  // The next generated sample; resolution only if a missing unit changed sub-cube.
  void take_generated(PipeT& p, uint32_t w, uint64_t& c, Frozen& fz) {
    if (p.gen.consumed()) refill(p);
    const uint32_t at = p.gen.pos++;
    const Generated g = p.gen.blk->at(at);
    p.run.in_progress = true;
    p.sample.miss = p.sample.rem = g.miss;
    if (g.action == kResolve) {
      p.gen.load_base(at, p.sample);
      res_.resolve_reads(p.sample, p.reads, g.units, w, c, fz);
    } else if (g.action == kMerge) {
      res_.merge_from_siblings(p.reads, g.units, g.merge_xor);
    }
  }

  // The sample completes in cycle c: its slot checks (hazards). Data mode notes the reads that
  // found another sub-cube in their slot (their voxels come from it, MODEL.md §10.3).
  void complete(PipeT& p, uint64_t c, uint32_t slice) {
    const uint8_t wrong = res_.check_reads(p.sample.miss, p.reads, c, slice);
    if constexpr (kData)
      if (wrong) note_wrong_reads(p, wrong);
    p.run.in_progress = false;
    p.run.last_done = c;
    ++p.run.samples;
    --p.run.todo;
  }

  uint64_t run_voxel_unit(uint32_t w, uint64_t start) {
    const WorkUnit& u = s_.units[w];
    const uint32_t P = s_.pipelines;
    const uint64_t L = (u.samples + P - 1) / P;
    res_.start_work_unit();
    uint32_t active = 0;
    for (uint32_t k = 0; k < P; ++k) {
      PipeChunk& r = pipes_[k].run;
      const uint64_t first = k * L;
      r.todo = first < u.samples ? std::min(L, u.samples - first) : 0;
      r.contention = 0;
      r.samples = 0;
      r.last_done = start;
      r.in_progress = false;
      assert(pipes_[k].gen.consumed());  // the previous chunk was consumed to its end
      res_.start_pipe(pipes_[k].reads);
      if (!ahead_) inline_[k].start_unit(u, first, r.todo);
      if constexpr (kData) pipes_[k].data.wrong.clear();
      active += r.todo > 0;
    }
    Frozen fz;
    uint64_t c = start;
    const bool contended = P > 1 && s_.ports < P;
    while (active > 0) {
      {
        // A blocking cache freezes the renderer in write intervals (MODEL.md §6): quiet cycles end
        // before the next one (no fill is timed during them, so the intervals stay as they are).
        const uint64_t writes = s_.blocking ? mem_.next_write_start(c) : UINT64_MAX;
        if (active == P && (P == 1 || P == 2) && writes > c) {
          auto refill_pipe = [this](PipeT& p) { refill(p); };
          const uint64_t timed = mem_.timed_count();
          c += P == 1 ? quiet_cycles<1>(pipes_.data(), res_, timed, c, contended, writes - c, refill_pipe)
                      : quiet_cycles<2>(pipes_.data(), res_, timed, c, contended, writes - c, refill_pipe);
          active = 0;
          for (uint32_t k = 0; k < P; ++k) active += pipes_[k].run.todo > 0;
          if (active == 0) break;
        }
      }
      for (uint32_t k = 0; k < P; ++k) {
        PipeT& p = pipes_[k];
        if (p.run.todo == 0 || p.run.in_progress) continue;
        skip_write_block(c, fz);
        take_generated(p, w, c, fz);
      }
      skip_write_block(c, fz);
      if (contended) arbitrate(c);
      for (uint32_t k = 0; k < P; ++k) {
        PipeT& p = pipes_[k];
        if (!p.run.in_progress) continue;
        if (!contended) p.sample.rem = 0;  // enough ports for everyone: every read is granted
        if (p.sample.rem == 0) {
          complete(p, c, u.slice);
          if (p.run.todo == 0) --active;
        } else {
          ++p.run.contention;
        }
      }
      ++c;
    }
    uint32_t crit = 0;
    for (uint32_t k = 1; k < P; ++k)
      if (pipes_[k].run.last_done > pipes_[crit].run.last_done) crit = k;
    const PipeChunk& cr = pipes_[crit].run;
    const uint64_t T = cr.last_done - start + 1;
    const uint64_t stalls = fz.demand_miss + fz.bank_wait + fz.bandwidth + fz.write_block + cr.contention;
    assert(T == cr.samples + stalls);
    (void)stalls;
    add_unit(u, T, fz, cr.contention, L);
    if constexpr (kData)
      for (uint32_t k = 0; k < P; ++k) shade_chunk(pipes_[k], u, k * L, pipes_[k].run.samples);
    return start + T;
  }

  // ---- data level: values and shading (MODEL.md §10.3) ----
  void note_wrong_reads(PipeT& p, uint8_t wrong) {
    WrongRead e;
    e.ordinal = p.run.samples;
    e.units = wrong;
    for (uint32_t m = wrong; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m));
      e.held[u] = mem_.slots[p.reads.rec[u]->slot].current;  // check_reads brought it to cycle c
    }
    p.data.wrong.push_back(e);
  }

  // Without the run's copy of the volume (too large): voxel `off` of sub-cube `id`, through a
  // direct-mapped cache of sub-cubes read from the volume (zero outside it), so that a huge
  // procedural volume is evaluated only where the frame reads it.
  uint16_t cached_voxel(uint64_t id, uint32_t off) {
    const size_t e = size_t((id * 0x9E3779B97F4A7C15ull) >> cache_shift_);
    if (cache_id_[e] != id) {
      load_subcube(id, &cache_[e * t_.n3]);
      cache_id_[e] = id;
    }
    return cache_[e * t_.n3 + off];
  }

  void load_subcube(uint64_t id, uint16_t* buf) {
    const GridInfo& g = s_.grid;
    const uint32_t n = g.n;
    const uint32_t ix = uint32_t(id % g.grid[0]), iy = uint32_t((id / g.grid[0]) % g.grid[1]),
                   iz = uint32_t(id / (uint64_t(g.grid[0]) * g.grid[1]));
    const uint32_t x0 = ix * n, y0 = iy * n, z0 = iz * n;
    const uint32_t sx = std::min(n, g.dims[0] - x0), sy = std::min(n, g.dims[1] - y0), sz = std::min(n, g.dims[2] - z0);
    box_.resize(size_t(sx) * sy * sz);
    s_.volume->read_box(x0, y0, z0, sx, sy, sz, box_.data());
    std::fill(buf, buf + t_.n3, uint16_t(0));
    for (uint32_t z = 0; z < sz; ++z)
      for (uint32_t y = 0; y < sy; ++y)
        for (uint32_t x = 0; x < sx; ++x) buf[x + n * (y + n * z)] = box_[x + sx * (y + size_t(sy) * z)];
  }

  // A wrong read (MODEL.md §10.3): the voxel at offset `off` of the sub-cube `held` its slot held,
  // 0 where that offset lies outside the volume (an edge sub-cube) or the slot was never filled.
  uint16_t held_voxel(uint64_t held, uint32_t off) {
    if (held == kNoSubcube) return 0;
    if (!s_.voxels) return cached_voxel(held, off);
    const GridInfo& g = s_.grid;
    const uint32_t n = g.n;
    const uint32_t x = uint32_t(held % g.grid[0]) * n + off % n, y = uint32_t((held / g.grid[0]) % g.grid[1]) * n + off / n % n,
                   z = uint32_t(held / (uint64_t(g.grid[0]) * g.grid[1])) * n + off / (n * n);
    if (x >= g.dims[0] || y >= g.dims[1] || z >= g.dims[2]) return 0;
    return s_.voxels[x + g.dims[0] * (y + uint64_t(g.dims[1]) * z)];
  }

  // The values the 8 units deliver for the sample with base (bx, by, bz), into d.uval (MODEL.md §2,
  // §9.1): a post-cache hit gives the value stored with the entry, a miss reads the voxel from the
  // sub-cube its slot held when the sample completed (`wrong`'s, or else the sub-cube that contains
  // the voxel) and inserts it.
  void unit_values(DataValues<PostCacheT>& d, uint32_t bx, uint32_t by, uint32_t bz, const WrongRead* wrong) {
    if (d.have_last && bx == d.last_base[0] && by == d.last_base[1] && bz == d.last_base[2] && s_.post_entries > 0)
      return;  // same base: every unit's voxel is its post-cache's newest entry
    d.last_base[0] = bx;
    d.last_base[1] = by;
    d.last_base[2] = bz;
    const uint32_t cand[3][2] = {{(bx + 1) & ~1u, bx | 1u}, {(by + 1) & ~1u, by | 1u}, {(bz + 1) & ~1u, bz | 1u}};
    uint8_t miss = 0xFF;
    if constexpr (kSingle) {
      miss = d.have_last ? single_entry_misses(cand, d.cand) : uint8_t(0xFF);
      for (int a = 0; a < 3; ++a) d.cand[a][0] = cand[a][0], d.cand[a][1] = cand[a][1];
      d.have_last = true;
      if (!miss) return;
    }
    // per axis and candidate: its term of the voxel's linear index
    uint64_t key[3][2];
    for (int a = 0; a < 3; ++a)
      for (int e = 0; e < 2; ++e) key[a][e] = t_.key[a][cand[a][e]];
    const uint16_t* voxels = s_.voxels;
    auto read = [&](uint32_t u) -> uint16_t {
      const uint32_t ex = u & 1, ey = (u >> 1) & 1, ez = u >> 2;
      if (wrong && (wrong->units >> u & 1)) [[unlikely]]
        return held_voxel(wrong->held[u], t_.off[0][cand[0][ex]] + t_.off[1][cand[1][ey]] + t_.off[2][cand[2][ez]]);
      if (!voxels) [[unlikely]]  // the sub-cube that contains the voxel
        return cached_voxel(t_.sc[0][cand[0][ex]] + t_.sc[1][cand[1][ey]] + t_.sc[2][cand[2][ez]],
                            t_.off[0][cand[0][ex]] + t_.off[1][cand[1][ey]] + t_.off[2][cand[2][ez]]);
      return voxels[key[0][ex] + key[1][ey] + key[2][ez]];
    };
    if constexpr (kSingle) {
      for (uint32_t m = miss; m; m &= m - 1) {
        const uint32_t u = uint32_t(std::countr_zero(m));
        d.uval[u] = read(u);
      }
    } else {
      for (uint32_t u = 0; u < 8; ++u) {
        // the post-cache key as the generator forms it (sample_generator.h: x unclamped)
        const uint64_t k = cand[0][u & 1] + key[1][(u >> 1) & 1] + key[2][u >> 2];
        if (s_.post_entries > 0 && d.pc[u].lookup(k, &d.uval[u])) continue;
        d.uval[u] = read(u);
        if (s_.post_entries > 0) d.pc[u].insert(k, d.uval[u]);
      }
      d.have_last = true;
    }
  }

  // The `count` samples of pipeline p's chunk of work unit u from sample `first` on, in the order
  // it rendered them: their values (unit_values), then shading in batches of one row through the
  // shared kernel (render::Compositor::add_batch). A pixel's samples lie in distinct work units,
  // which complete in order, so compositing a unit after its cycle loop gives the same image.
  //
  // While no read of the pipeline's frame has been wrong, every value its post-caches hold is the
  // volume's own voxel, so a chunk without wrong reads gets the values unit_values would give
  // straight from the volume (`kFromVolume`): eight loads per sample, no post-cache bookkeeping. It
  // needs the run's copy of the volume and post-caches of at most one entry (whose state the exact
  // path can rebuild by reading every unit once).
  void shade_chunk(PipeT& p, const WorkUnit& u, uint64_t first, uint64_t count) {
    if (count == 0) return;
    DataValues<PostCacheT>& d = p.data;
    const bool clean = d.wrong.empty();
    if (!clean && s_.post_entries > 0) d.exact = false;  // a wrong value may stay in a post-cache
    if (clean && d.exact && s_.voxels && (kSingle || s_.post_entries == 0) && !s_.exact_data_values)
      shade_samples<true>(d, u, first, count);
    else
      shade_samples<false>(d, u, first, count);
  }

  template <bool kFromVolume>
  void shade_samples(DataValues<PostCacheT>& d, const WorkUnit& u, uint64_t first, uint64_t count) {
    const FrameTrace& f = *s_.frame;
    d.cur.left = count;
    d.cur.seek(f, u, first);
    render::SampleBatch& b = *batch_;
    b.n = 0;
    uint32_t batch_row = d.cur.row;
    size_t next_wrong = 0;
    constexpr float kInvOne = 1.f / float(kFixedOne);
    for (uint64_t i = 0; i < count;) {
      const RowRecord& row = f.rows[d.cur.row];
      if (d.cur.row != batch_row) {
        flush_batch(f.rows[batch_row]);
        batch_row = d.cur.row;
      }
      const uint32_t run = uint32_t(std::min<uint64_t>(d.cur.run_end - d.cur.col, d.cur.left));
      int64_t x = d.cur.x, y = d.cur.y, z = d.cur.z;
      for (uint32_t j = 0; j < run; ++j, ++i, x += row.step[0], y += row.step[1], z += row.step[2]) {
        const uint32_t bx = uint32_t(x >> kFracBits), by = uint32_t(y >> kFracBits), bz = uint32_t(z >> kFracBits);
        if (b.n == render::kBatch) flush_batch(row);
        const uint32_t k = b.n++;
        if constexpr (kFromVolume) {
          volume_neighbours(bx, by, bz, b, k);
        } else {
          const WrongRead* wrong = nullptr;
          if (next_wrong < d.wrong.size() && d.wrong[next_wrong].ordinal == i) wrong = &d.wrong[next_wrong++];
          unit_values(d, bx, by, bz, wrong);
          switch ((bx & 1) | (by & 1) << 1 | (bz & 1) << 2) {  // unit u holds neighbour u ^ (base parity)
            case 0: put_neighbours<0>(d.uval, b, k); break;
            case 1: put_neighbours<1>(d.uval, b, k); break;
            case 2: put_neighbours<2>(d.uval, b, k); break;
            case 3: put_neighbours<3>(d.uval, b, k); break;
            case 4: put_neighbours<4>(d.uval, b, k); break;
            case 5: put_neighbours<5>(d.uval, b, k); break;
            case 6: put_neighbours<6>(d.uval, b, k); break;
            default: put_neighbours<7>(d.uval, b, k); break;
          }
        }
        b.fx[k] = float(x & (kFixedOne - 1)) * kInvOne;
        b.fy[k] = float(y & (kFixedOne - 1)) * kInvOne;
        b.fz[k] = float(z & (kFixedOne - 1)) * kInvOne;
        b.col[k] = d.cur.col + j;
      }
      d.cur.skip(f, run);
    }
    flush_batch(f.rows[batch_row]);
    // The exact path after this chunk starts with every unit missing its post-cache: it reads the
    // volume's voxels (or a wrong read's), which are what the post-caches held.
    if constexpr (kFromVolume) d.have_last = false;
  }

  // Sample k's 8 voxels straight from the run's copy of the volume: neighbour i = dx | dy<<1 | dz<<2
  // of base (bx, by, bz).
  void volume_neighbours(uint32_t bx, uint32_t by, uint32_t bz, render::SampleBatch& b, uint32_t k) const {
    const uint16_t* v = s_.voxels;
    const uint64_t x0 = t_.key[0][bx], x1 = t_.key[0][bx + 1];
    const uint64_t y0z0 = t_.key[1][by] + t_.key[2][bz], y1z0 = t_.key[1][by + 1] + t_.key[2][bz];
    const uint64_t y0z1 = t_.key[1][by] + t_.key[2][bz + 1], y1z1 = t_.key[1][by + 1] + t_.key[2][bz + 1];
    b.vox[0][k] = float(v[x0 + y0z0]);
    b.vox[1][k] = float(v[x1 + y0z0]);
    b.vox[2][k] = float(v[x0 + y1z0]);
    b.vox[3][k] = float(v[x1 + y1z0]);
    b.vox[4][k] = float(v[x0 + y0z1]);
    b.vox[5][k] = float(v[x1 + y0z1]);
    b.vox[6][k] = float(v[x0 + y1z1]);
    b.vox[7][k] = float(v[x1 + y1z1]);
  }

  // Sample k's 8 voxels into the batch: vox[i] is neighbour i = dx | dy<<1 | dz<<2, held by unit
  // i ^ kParity (constant indices: eight plain stores).
  template <uint32_t kParity>
  static void put_neighbours(const uint16_t uval[8], render::SampleBatch& b, uint32_t k) {
    for (uint32_t i = 0; i < 8; ++i) b.vox[i][k] = float(uval[i ^ kParity]);
  }

  void flush_batch(const RowRecord& row) {
    if (batch_->n == 0) return;
    comp_->begin_row(row.slice, row.v);
    comp_->add_batch(*batch_, *shaded_, row.v);
    batch_->n = 0;
  }

  void arbitrate(uint64_t c) {
    const uint32_t P = s_.pipelines;
    // rotating priority: pipeline (c mod P) first (no division on the common P = 2 path)
    const uint32_t first = P == 2 ? uint32_t(c & 1) : uint32_t(c % P);
    if (s_.ports == 1) {
      uint8_t taken = 0;
      for (uint32_t i = 0, k = first; i < P; ++i, k = k + 1 == P ? 0 : k + 1) {
        PipeT& p = pipes_[k];
        if (!p.run.in_progress) continue;
        const uint8_t g = p.sample.rem & uint8_t(~taken);
        p.sample.rem &= uint8_t(~g);
        taken |= g;
      }
      return;
    }
    uint32_t used[8] = {};
    for (uint32_t i = 0, k = first; i < P; ++i, k = k + 1 == P ? 0 : k + 1) {
      PipeT& p = pipes_[k];
      if (!p.run.in_progress) continue;
      for (uint32_t u = 0; u < 8; ++u)
        if ((p.sample.rem >> u & 1) && used[u] < s_.ports) {
          ++used[u];
          p.sample.rem &= uint8_t(~(1u << u));
        }
    }
  }

  // ---- sub-cube level (MODEL.md §8, §9.8; the per-unit parts: subcube_level.h) ----
  uint64_t work_cycles(uint64_t c, uint64_t cycles, Frozen& fz) {  // `cycles` working cycles from c
    if (!s_.blocking) return c + cycles;
    while (cycles > 0) {
      skip_write_block(c, fz);
      const uint64_t next = mem_.next_write_start(c);
      const uint64_t run = next == UINT64_MAX ? cycles : std::min(cycles, next - c);
      if (run == 0) continue;
      c += run;
      cycles -= run;
    }
    return c;
  }

  // One work unit in lock step: the P chunks advance one step per cycles_per_step cycles (the port
  // estimate); each distinct sub-cube is resolved (demand fetch, rotation) and slot-checked at the
  // step of its first read.
  uint64_t run_subcube_unit(uint32_t w, uint64_t start) {
    const WorkUnit& u = s_.units[w];
    const uint32_t P = s_.pipelines;
    const uint64_t L = (u.samples + P - 1) / P;
    const uint32_t chunks = uint32_t((u.samples + L - 1) / L);
    if (s_.frame->has_need && !s_.frame->has_subcubes)  // recorded Need lists (run_replay: prefetch on)
      need_steps_.build(*s_.frame, u.need_unit, L, &events_);
    else
      first_touches_.build(*s_.frame, u, L, /*every_touch=*/s_.prefetcher == nullptr, &events_);
    const UnitReadEstimate est = unit_reads_.estimate(step_of_slice(u.slice), have_step_, u.samples, u.rows, chunks,
                                                      s_.ports, s_.post_entries);
    main_reads_ += est.reads;
    // render cycles of steps [0, j): rounded once per unit, so the parts add up to the total
    auto render_cycles = [&](uint64_t j) { return round_half_up(double(j) * est.cycles_per_step); };
    Frozen fz;
    uint64_t c = start, j = 0, rc_j = 0;  // rc_j = render_cycles(j), kept from step to step
    for (size_t e = 0; e < events_.size(); ++e) {
      const SubcubeEvent& ev = events_[e];
      if (ev.step != j || e == 0) {
        const uint64_t rc = render_cycles(ev.step);
        c = work_cycles(c, rc - rc_j, fz);
        j = ev.step;
        rc_j = rc;
        skip_write_block(c, fz);
      }
      Assignment a;
      res_.resolve(&ev.id, 1, w, c, &a, fz);
      res_.check_read(ev.id, mem_.slot_index(a), c, u.slice);
    }
    const uint64_t rc_L = render_cycles(L);
    c = work_cycles(c, rc_L - rc_j, fz);
    const uint64_t T = c - start;
    const uint64_t contention = rc_L - L;
    add_unit(u, T, fz, contention, L);
    return c;
  }

  // std::llround for 0 <= x < 2^63 without its libm call (once per event): the truncation and the
  // difference x - t are exact there, so ties round up as llround's do.
  static uint64_t round_half_up(double x) {
    const uint64_t t = uint64_t(x);
    return x - double(t) >= 0.5 ? t + 1 : t;
  }

  const double* step_of_slice(uint32_t slice) {
    have_step_ = column_step(s_.frame->info.geometry(), slice, step_);
    return step_;
  }

  // ---- statistics ----
  void add_unit(const WorkUnit& u, uint64_t T, const Frozen& fz, uint64_t contention, uint64_t ideal) {
    cycles_ += T;
    ideal_ += ideal;
    samples_ += u.samples;
    st_.demand_miss += fz.demand_miss;
    st_.bank_wait += fz.bank_wait;
    st_.bandwidth += fz.bandwidth;
    st_.write_block += fz.write_block;
    st_.port_contention += contention;
    if (s_.profile) add_unit_profile(u, T, fz, contention, ideal);
  }

  // Per work unit, never per sample (MODEL.md §3 "Per-work-unit profile"): the unit's fills and
  // rotations are those since the previous unit's end, so the entries sum to the frame's totals.
  void add_unit_profile(const WorkUnit& u, uint64_t T, const Frozen& fz, uint64_t contention, uint64_t ideal) {
    pb::FrameProfile* fp = result_.stats.mutable_profile();
    pb::WorkUnitProfile* e = fp->add_units();
    e->set_unit(uint32_t(fp->units_size() - 1));
    e->set_slice(u.slice);
    e->set_segment(u.segment);  // cleared by run_replay when work units are whole slices
    e->set_samples(u.samples);
    e->set_cycles(T);
    e->set_ideal_cycles(ideal);
    pb::StallCycles* sc = e->mutable_stall_cycles();
    sc->set_demand_miss(fz.demand_miss);
    sc->set_bank_wait(fz.bank_wait);
    sc->set_write_block(fz.write_block);
    sc->set_bandwidth(fz.bandwidth);
    sc->set_port_contention(contention);
    e->set_subcube_fills(mem_.fill_count() - profile_fills_);
    e->set_bank_rotations(mem_.rotations - profile_rotations_);
    profile_fills_ = mem_.fill_count();
    profile_rotations_ = mem_.rotations;
  }

  void finish_stats(uint64_t) {
    pb::FrameStats& s = result_.stats;
    s.set_frame(s_.frame->info.frame());
    s.set_samples(samples_);
    s.set_cycles(cycles_);
    pb::StallCycles* sc = s.mutable_stall_cycles();
    sc->set_demand_miss(st_.demand_miss);
    sc->set_bank_wait(st_.bank_wait);
    sc->set_write_block(st_.write_block);
    sc->set_bandwidth(st_.bandwidth);
    sc->set_port_contention(st_.port_contention);
    const double seconds = double(cycles_) / (s_.clock_mhz * 1e6);
    s.set_frame_seconds(seconds);
    s.set_fps(seconds > 0 ? 1.0 / seconds : 0);
    s.set_hazards(res_.hazards());
    result_.hazards = res_.take_hazard_log();
    s.set_subcube_fills(mem_.fill_count());
    s.set_rdram_bytes(mem_.fill_count() * s_.fill_bytes_all_units);
    s.set_bank_rotations(mem_.rotations);
    s.set_ideal_cycles(ideal_);
    s.set_subcubes_touched(res_.touched());
    uint64_t reads = 0;
    for (uint64_t r : reads_.reads) reads += r;
    s.set_main_cache_reads(reads);
    s.set_post_cache_hits(8 * samples_ - reads);
    s.set_max_unit_reads(*std::max_element(reads_.reads, reads_.reads + 8));
    result_.mapper_bytes = mem_.mapper.memory_bytes();
  }

  const FrameSetup& s_;
  MemorySystem<MapperT> mem_;
  const GridTables t_;
  Resolution res_;
  std::vector<PipeT> pipes_;
  std::vector<uint64_t> need_;
  uint32_t prefetched_ = 0;  // bank-space lead: work units [0, prefetched_) processed
  std::vector<SubcubeEvent> events_;  // sub-cube level: the current unit's first reads
  FirstTouchSteps first_touches_;
  UnitReadMemo unit_reads_;  // sub-cube level: the per-unit read estimate, one simulation per distinct input
  NeedListSteps need_steps_;
  double main_reads_ = 0, step_[3] = {0, 0, 0};
  bool have_step_ = false;
  // data level: the sub-cube cache (no copy of the volume), the batch being filled and the
  // kernel's output
  uint32_t cache_shift_ = 64;
  std::vector<uint64_t> cache_id_;
  std::vector<uint16_t> cache_, box_;
  std::unique_ptr<render::SampleBatch> batch_;
  std::unique_ptr<render::BatchOut> shaded_;
  std::optional<render::Compositor> comp_;
  FrameResult result_;
  struct {
    uint64_t demand_miss = 0, bank_wait = 0, bandwidth = 0, write_block = 0, port_contention = 0;
  } st_;
  uint64_t cycles_ = 0, ideal_ = 0, samples_ = 0;
  UnitReadCounter reads_;  // main-cache reads per memory unit (the generators')
  std::vector<Inline> inline_;    // one thread: each pipeline's generator
  std::unique_ptr<Ahead> ahead_;  // generate_ahead: the generator thread
  uint64_t profile_fills_ = 0, profile_rotations_ = 0;  // --profile: counts at the previous unit's end
};

}  // namespace volmem::replay
