// The timing level's generated-ahead sample stream (MODEL.md §10.1): for one pipeline's chunk of a
// work unit, which of the 8 memory units miss their post-cache at each sample and whether a missing
// unit may have moved into another sub-cube. None of it depends on time (only on the pipeline's own
// sample sequence), so it can be produced in blocks ahead of the cycle loop, on the same thread
// (InlineStream) or on another one (replay/ahead_generator.h), with the same bytes either way.
#pragma once
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <vector>

#include "models.h"
#include "render_core.h"
#include "trace_model.h"

namespace volmem::replay {

// Per-axis lookup tables of the frame's grid, built once per frame and read-only afterwards (shared
// by the cycle loop and a generator thread).
struct GridTables {
  std::vector<uint64_t> sc[3];   // voxel coordinate -> its sub-cube's term of the sub-cube id
  std::vector<uint32_t> off[3];  // voxel coordinate -> its term of the offset within the sub-cube
  std::vector<uint64_t> key[3];  // voxel coordinate -> its term of the voxel's linear index
  uint32_t n3 = 0;
  uint32_t subcube_shift = 0;        // log2 n if n is a power of two, else 0
  std::vector<uint32_t> subcube_of;  // b -> b / n (n not a power of two)
  bool narrow = false;               // every fixed-point position fits 31 bits (SampleGenerator::classify)

  explicit GridTables(const GridInfo& g) {
    const uint32_t n = g.n;
    for (int a = 0; a < 3; ++a) {
      const uint32_t d = g.dims[a];
      sc[a].resize(d + 1);
      off[a].resize(d + 1);
      key[a].resize(d + 1);
      const uint64_t sc_mul = a == 0 ? 1 : a == 1 ? g.grid[0] : uint64_t(g.grid[0]) * g.grid[1];
      const uint64_t key_mul = a == 0 ? 1 : a == 1 ? g.dims[0] : uint64_t(g.dims[0]) * g.dims[1];
      const uint32_t off_mul = a == 0 ? 1 : a == 1 ? n : n * n;
      for (uint32_t x = 0; x <= d; ++x) {
        const uint32_t xc = std::min(x, d - 1);  // voxel b+1 never exceeds dim-1 (renderer clip)
        sc[a][x] = (xc / n) * sc_mul;
        off[a][x] = (xc % n) * off_mul;
        key[a][x] = xc * key_mul;
      }
    }
    n3 = n * n * n;
    subcube_shift = std::has_single_bit(n) ? uint32_t(std::countr_zero(n)) : 0;  // n >= 2: 0 = not a power of 2
    const uint32_t max_dim = std::max({g.dims[0], g.dims[1], g.dims[2]});
    subcube_of.resize(size_t(max_dim) + 2);
    for (uint32_t b = 0; b < subcube_of.size(); ++b) subcube_of[b] = b / n;
    narrow = (uint64_t(max_dim) + 1) << kFracBits < (uint64_t{1} << 31);
  }
};

// The sub-cubes of the 8 units' voxels for a sample's base voxel: id of unit u =
// ix[u & 1] + iy[(u >> 1) & 1] + iz[u >> 2] (per axis, unit u's voxel is the even (u bit 0 clear) or odd
// one of {b, b+1}).
struct UnitSubcubes {
  uint64_t ix[2], iy[2], iz[2];
  uint64_t id(uint32_t u) const { return ix[u & 1] + iy[(u >> 1) & 1] + iz[u >> 2]; }
};
inline UnitSubcubes unit_subcubes(const GridTables& t, uint32_t bx, uint32_t by, uint32_t bz) {
  return {{t.sc[0][(bx + 1) & ~1u], t.sc[0][bx | 1u]},
          {t.sc[1][(by + 1) & ~1u], t.sc[1][by | 1u]},
          {t.sc[2][(bz + 1) & ~1u], t.sc[2][bz | 1u]}};
}

// Single-entry post-caches: a unit misses exactly when its voxel coordinate changed on some axis.
// last[a] holds the even and odd candidate of axis a of the previous sample.
inline uint8_t single_entry_misses(const uint32_t cand[3][2], const uint32_t last[3][2]) {
  const auto& m = kUnitsOfCandidate;
  return uint8_t((cand[0][0] != last[0][0] ? m[0][0] : 0) | (cand[0][1] != last[0][1] ? m[0][1] : 0) |
                 (cand[1][0] != last[1][0] ? m[1][0] : 0) | (cand[1][1] != last[1][1] ? m[1][1] : 0) |
                 (cand[2][0] != last[2][0] ? m[2][0] : 0) | (cand[2][1] != last[2][1] ? m[2][1] : 0));
}

// Cursor over one pipeline's chunk of a work unit: row, column run and fixed-point position.
struct SampleCursor {
  uint32_t row = 0, run = 0, col = 0, run_end = 0;
  int64_t x = 0, y = 0, z = 0;
  uint64_t left = 0;  // samples the cursor has not yet passed

  void seek(const FrameTrace& f, const WorkUnit& u, uint64_t ordinal) {
    uint32_t r = u.row_begin;
    while (ordinal >= f.rows[r].sample_count) ordinal -= f.rows[r++].sample_count;
    const RowRecord& row_rec = f.rows[r];
    uint32_t k = 0;
    while (ordinal >= f.runs[row_rec.run_begin + k].length) ordinal -= f.runs[row_rec.run_begin + k++].length;
    set_run(f, r, k, uint32_t(ordinal));
  }
  void set_run(const FrameTrace& f, uint32_t r, uint32_t k, uint32_t within) {
    const RowRecord& row_rec = f.rows[r];
    const ColumnRun& cr = f.runs[row_rec.run_begin + k];
    row = r;
    run = k;
    col = cr.begin + within;
    run_end = cr.begin + cr.length;
    x = row_rec.p0[0] + int64_t(col) * row_rec.step[0];
    y = row_rec.p0[1] + int64_t(col) * row_rec.step[1];
    z = row_rec.p0[2] + int64_t(col) * row_rec.step[2];
  }
  // Moves `count` samples on within the current run (to the next run if it ends there).
  void skip(const FrameTrace& f, uint32_t count) {
    const RowRecord& row_rec = f.rows[row];
    left -= count;
    col += count;
    x += int64_t(count) * row_rec.step[0];
    y += int64_t(count) * row_rec.step[1];
    z += int64_t(count) * row_rec.step[2];
    if (left == 0 || col < run_end) return;
    uint32_t r = row, k = run + 1;
    while (k >= f.rows[r].run_count) {
      ++r;
      k = 0;
    }
    set_run(f, r, k, 0);
  }
};

// Main-cache reads per memory unit without a memory increment per sample: a miss mask spread to one
// 16-bit lane per unit (units 0-3 and 4-7), summed in registers and flushed per generated block.
struct UnitReadCounter {
  static constexpr auto kSpread = [] {
    std::array<std::array<uint64_t, 256>, 2> t{};
    for (uint32_t m = 0; m < 256; ++m)
      for (uint32_t u = 0; u < 8; ++u)
        if (m >> u & 1) t[u >> 2][m] |= uint64_t{1} << (16 * (u & 3));
    return t;
  }();
  uint64_t reads[8] = {};
  void add(uint64_t lo, uint64_t hi) {  // at most 65535 samples' worth per lane
    for (uint32_t u = 0; u < 4; ++u) {
      reads[u] += (lo >> (16 * u)) & 0xFFFF;
      reads[4 + u] += (hi >> (16 * u)) & 0xFFFF;
    }
  }
  void add(const UnitReadCounter& o) {
    for (int u = 0; u < 8; ++u) reads[u] += o.reads[u];
  }
};

enum GenAction : uint8_t { kNothing = 0, kResolve = 1, kMerge = 2 };
// A generated sample's cache work (the base voxel is in GeneratedBlock::base at the same index).
struct Generated {
  uint8_t miss;         // units that miss their post-cache
  uint8_t action;       // kResolve: the missing units `units` may not hit the sub-cube cached for
                        // them (the other missing ones do); kMerge: the units `units` moved into
                        // the sub-cube their sibling (unit ^ merge_xor) holds; nothing else changed
  uint8_t units, merge_xor;
};

inline constexpr uint32_t kGenBlock = 256;
static_assert(kGenBlock < 65536 && kGenBlock / 8 < 256, "UnitReadCounter's 16-bit lanes, count_reads' byte lanes");
// A block of generated samples, one array per field (structure of arrays) so that the generator's
// passes and the cycle loop's quiet-cycle scan run over whole vectors of samples.
struct GeneratedBlock {
  alignas(64) uint8_t miss[kGenBlock];
  alignas(64) uint8_t action[kGenBlock];
  alignas(64) uint8_t units[kGenBlock];
  alignas(64) uint8_t merge_xor[kGenBlock];
  alignas(64) uint32_t base[3][kGenBlock];  // base voxel of each sample, per axis
  uint32_t len = 0;
  Generated at(uint32_t i) const { return {miss[i], action[i], units[i], merge_xor[i]}; }
  void set(uint32_t i, const Generated& g) {
    miss[i] = g.miss;
    action[i] = g.action;
    units[i] = g.units;
    merge_xor[i] = g.merge_xor;
  }
};

// The 8 units' bits of the candidates in the low 6 bits of `c` (bit 2a: axis a's even candidate,
// bit 2a+1: its odd one; unit u holds the even candidate of axis a iff bit a of u is clear): the
// units that hold one of those candidates. Branch-free arithmetic, so that loops over samples vectorise.
[[gnu::always_inline]] constexpr uint32_t units_of_candidates(uint32_t c) {
  const auto& m = kUnitsOfCandidate;
  return ((0u - (c & 1)) & m[0][0]) | ((0u - ((c >> 1) & 1)) & m[0][1]) | ((0u - ((c >> 2) & 1)) & m[1][0]) |
         ((0u - ((c >> 3) & 1)) & m[1][1]) | ((0u - ((c >> 4) & 1)) & m[2][0]) | ((0u - ((c >> 5) & 1)) & m[2][1]);
}

// A sample's cache work from its generated bits (SampleGenerator::axis_bits: 0-5 candidate changed,
// 6-11 candidate's sub-cube changed, 12-14 axis split over two sub-cubes), when every unit is cached
// (prefetch on): the units whose sub-cube changed are resolved (they always miss), or, when a single
// candidate moved into the sub-cube its axis's other candidate holds (that axis not split), merged
// from their siblings (merge_xor = that axis's unit bit). Packed as the bytes of Generated: miss,
// action, units, merge_xor (from the low byte up).
[[gnu::always_inline]] constexpr uint32_t cached_sample_work(uint32_t bits) {
  const uint32_t mc = (bits >> 6) & 63, split = (bits >> 12) & 7;
  const uint32_t split_candidates = ((0u - (split & 1)) & 3u) | ((0u - ((split >> 1) & 1)) & 12u) |
                                    ((0u - ((split >> 2) & 1)) & 48u);
  const uint32_t moved = uint32_t(mc != 0);
  const uint32_t merge = moved & uint32_t((mc & (mc - 1)) == 0) & uint32_t((mc & split_candidates) == 0);
  const uint32_t axis_bit = uint32_t((mc & 3) != 0) | uint32_t((mc & 12) != 0) << 1 | uint32_t((mc & 48) != 0) << 2;
  const uint32_t action = moved + merge;  // kNothing 0, kResolve 1, kMerge 2
  return units_of_candidates(bits & 63) | action << 8 | units_of_candidates(mc) << 16 | (axis_bit & (0u - merge)) << 24;
}
static_assert(kResolve == 1 && kMerge == 2, "cached_sample_work() adds them");

// cached_sample_work() as two small tables (the miss byte from bits 0-5; action, units and
// merge_xor from bits 6-14), since per-lane arithmetic costs more than two loads per sample on the
// baseline vector width.
struct SampleWorkTables {
  uint8_t miss[64];
  uint32_t work[512];  // bytes 1-3 of cached_sample_work()
  constexpr SampleWorkTables() : miss{}, work{} {
    for (uint32_t c = 0; c < 64; ++c) miss[c] = uint8_t(units_of_candidates(c));
    for (uint32_t k = 0; k < 512; ++k) work[k] = cached_sample_work(k << 6) & ~0xFFu;
  }
};
inline constexpr SampleWorkTables kSampleWork{};

// One pipeline's generator. start_unit() places it on the pipeline's chunk of a work unit, fill()
// writes the chunk's next samples (at most kGenBlock, never past the chunk's end). Post-cache state,
// the previous base and the generator's copy of the per-unit cache test persist across work units,
// as they do in the hardware's pipeline.
template <class PostCacheT, bool kSingle>
class SampleGenerator {
 public:
  SampleGenerator(const FrameTrace& f, const GridTables& t, bool prefetch, uint32_t post_entries)
      : f_(&f), t_(&t), prefetch_(prefetch), post_entries_(post_entries),
        avx2_(render::simd_path() != render::SimdPath::kBaseline) {
    for (auto& pc : pc_) pc = PostCacheT(std::max<uint32_t>(1, post_entries));
  }

  void start_unit(const WorkUnit& u, uint64_t first, uint64_t count) {
    cur_.left = count;
    valid_ = 0;  // the copy of the cache test starts afresh with the work unit (engine epoch)
    if (count) cur_.seek(*f_, u, first);
  }
  uint64_t left() const { return cur_.left; }
  const UnitReadCounter& reads() const { return reads_; }

  // Generates the chunk's next samples, a run at a time. The action replays the cache test of the
  // engine's known_reads() (cached sub-cube per unit, valid within the work unit) on the generator's
  // own copy, which sees the same reads in the same order; without a prefetcher that test also
  // depends on time (the valid flag), so every sample with a miss is resolved.
  void fill(GeneratedBlock& b) {
    if (avx2_) fill_avx2(b);
    else fill_body<false>(b);
  }

 private:
  // fill() compiled twice, for the baseline and for AVX2 (its vectorised passes take 8 samples a
  // step instead of 4): the same integer arithmetic, so the same bytes on either path. The path is
  // tracegen's (render::simd_path(): the best the CPU has, VOLMEM_SIMD=baseline forces the baseline).
  [[gnu::target("avx2")]] void fill_avx2(GeneratedBlock& b) { fill_body<true>(b); }
  template <bool kAvx2>
  [[gnu::always_inline]] void fill_body(GeneratedBlock& b) {
    uint32_t k = 0;
    const bool narrow_single = kSingle && t_->narrow;
    while (k < kGenBlock && cur_.left > 0) {
      const RowRecord& row = f_->rows[cur_.row];
      const uint32_t count =
          uint32_t(std::min<uint64_t>({uint64_t(cur_.run_end - cur_.col), cur_.left, uint64_t(kGenBlock - k)}));
      if (narrow_single) bases_of_run(b, row, count, k);
      else run_general(b, row, count, k);
      k += count;
      cur_.skip(*f_, count);
    }
    b.len = k;
    if (narrow_single && k) {
      if constexpr (kAvx2) {  // inlined, so compiled for AVX2
        if (t_->subcube_shift) classify_body<true>(b, k);
        else classify_body<false>(b, k);
      } else {  // a function of its own (inlined into fill() it costs more instructions)
        if (t_->subcube_shift) classify<true>(b, k);
        else classify<false>(b, k);
      }
    }
  }

  // Single-entry post-caches, per axis from the base b and the previous base pb: the even
  // candidate (b+1)&~1 changes iff (b+1)^(pb+1) > 1, the odd one b|1 iff b^pb > 1 (so a unit misses
  // iff one of its coordinates changed); for even n the even candidate lies in sub-cube (b+1)/n and
  // the odd one in b/n, so a unit's sub-cube changed iff one of those changed. kPow2: n = 1 << sub,
  // else q maps b -> b / n. Bits 0-5: candidate changed; 6-11: candidate's sub-cube changed; 12-14:
  // the axis's two candidates lie in two sub-cubes.
  template <bool kPow2, int A>
  [[gnu::always_inline]] static uint32_t axis_bits(uint32_t b, uint32_t pb, uint32_t sub, const uint32_t* q) {
    const uint32_t e = (b + 1) ^ (pb + 1), o = b ^ pb;
    uint32_t v = uint32_t((e & ~1u) != 0) << (2 * A) | uint32_t((o & ~1u) != 0) << (2 * A + 1);
    if constexpr (kPow2) {
      v |= uint32_t((e >> sub) != 0) << (6 + 2 * A) | uint32_t((o >> sub) != 0) << (7 + 2 * A) |
           uint32_t(((b + 1) & ((1u << sub) - 1)) == 0) << (12 + A);
    } else {
      v |= uint32_t(q[b + 1] != q[pb + 1]) << (6 + 2 * A) | uint32_t(q[b] != q[pb]) << (7 + 2 * A) |
           uint32_t(q[b + 1] != q[b]) << (12 + A);
    }
    return v;
  }

  // The base voxels of a run's samples, per axis in 32-bit arithmetic (positions < 2^31:
  // GridTables::narrow; mod 2^32 the products are exact), one vectorised pass per axis.
  [[gnu::always_inline]] void bases_of_run(GeneratedBlock& blk, const RowRecord& row, uint32_t count, uint32_t at) {
    const int64_t pos[3] = {cur_.x, cur_.y, cur_.z};
    for (int a = 0; a < 3; ++a) {
      uint32_t* __restrict base = blk.base[a] + at;
      const uint32_t x0 = uint32_t(pos[a]), dx = uint32_t(row.step[a]);
      for (uint32_t i = 0; i < count; ++i) base[i] = (x0 + i * dx) >> kFracBits;
    }
  }

  // Single-entry post-caches on a narrow grid: a block's misses and actions from its base voxels
  // alone (a sample's predecessor is the previous sample of the block, or of the pipeline's
  // previous block), in whole vectors of samples but for the few at a work unit's start.
  template <bool kPow2>
  void classify(GeneratedBlock& blk, uint32_t count) {
    classify_body<kPow2>(blk, count);
  }
  template <bool kPow2>
  [[gnu::always_inline]] void classify_body(GeneratedBlock& blk, uint32_t count) {
    uint32_t* __restrict bits = scratch_bits_;
    const uint32_t sub = t_->subcube_shift;
    const uint32_t* q = t_->subcube_of.data();
    const uint32_t *bx = blk.base[0], *by = blk.base[1], *bz = blk.base[2];
    bits[0] = axis_bits<kPow2, 0>(bx[0], gen_base_[0], sub, q) | axis_bits<kPow2, 1>(by[0], gen_base_[1], sub, q) |
              axis_bits<kPow2, 2>(bz[0], gen_base_[2], sub, q);
    for (uint32_t i = 1; i < count; ++i)
      bits[i] = axis_bits<kPow2, 0>(bx[i], bx[i - 1], sub, q) | axis_bits<kPow2, 1>(by[i], by[i - 1], sub, q) |
                axis_bits<kPow2, 2>(bz[i], bz[i - 1], sub, q);
    uint8_t first = started_ ? 0 : 0xFF;  // the frame's first sample misses everywhere
    uint8_t valid = valid_;
    const bool prefetch = prefetch_;
    uint32_t i = 0;
    // The frame's first sample, and with a prefetcher the samples until every unit has been
    // resolved in this work unit: the cache test depends on which units are valid.
    for (; i < count && (first || (prefetch && valid != 0xFF)); ++i) {
      const uint32_t work = cached_sample_work(bits[i]);
      const uint8_t miss = uint8_t(work) | first;
      first = 0;
      const uint8_t mu = uint8_t(work >> 16), mx = uint8_t(work >> 24);
      Generated g{miss, kNothing, uint8_t((prefetch ? (mu | uint8_t(~valid)) : 0xFF) & miss), 0};
      if (g.units) g.action = kResolve;
      if (prefetch && uint8_t(work >> 8) == kMerge) {
        // A merge only if the siblings were resolved in this work unit and every other missing
        // unit is cached.
        const bool odd_side = (std::countr_zero(mu) & mx) != 0;
        const uint8_t siblings = odd_side ? uint8_t(mu >> mx) : uint8_t(mu << mx);
        if ((valid & siblings) == siblings && (uint8_t(~valid) & miss & uint8_t(~mu)) == 0) g = {miss, kMerge, mu, mx};
      }
      blk.set(i, g);
      valid |= miss;
    }
    // The rest, the hottest loop of the timing level: without a prefetcher every miss is
    // resolved; with one (every unit cached in this work unit) a sample's work is
    // cached_sample_work() of its bits.
    uint8_t* __restrict miss = blk.miss;
    uint8_t* __restrict action = blk.action;
    uint8_t* __restrict units = blk.units;
    uint8_t* __restrict merge_xor = blk.merge_xor;
    if (!prefetch) {
      for (; i < count; ++i) {
        const uint8_t m = kSampleWork.miss[bits[i] & 63];
        miss[i] = units[i] = m;
        action[i] = uint8_t(m != 0);  // kResolve
        merge_xor[i] = 0;
      }
    } else {
      for (; i < count; ++i) {
        const uint32_t work = kSampleWork.work[bits[i] >> 6];
        miss[i] = kSampleWork.miss[bits[i] & 63];
        action[i] = uint8_t(work >> 8);
        units[i] = uint8_t(work >> 16);
        merge_xor[i] = uint8_t(work >> 24);
      }
    }
    count_reads(blk.miss, count);
    for (int a = 0; a < 3; ++a) gen_base_[a] = blk.base[a][count - 1];
    started_ = true;
    valid_ = valid;
  }

  // Main-cache reads per unit: the samples whose miss mask has the unit's bit, eight samples at a
  // time (one byte lane each; a lane counts at most kGenBlock / 8 = 32, so no carry).
  [[gnu::always_inline]] void count_reads(const uint8_t* miss, uint32_t count) {
    constexpr uint64_t kLaneOnes = 0x0101010101010101ull;
    uint64_t lanes[8] = {};
    uint32_t i = 0;
    for (; i + 8 <= count; i += 8) {
      uint64_t w;
      std::memcpy(&w, miss + i, 8);
      for (uint32_t u = 0; u < 8; ++u) lanes[u] += (w >> u) & kLaneOnes;
    }
    for (uint32_t u = 0; u < 8; ++u) {
      const uint64_t pairs = (lanes[u] & 0x00FF00FF00FF00FFull) + ((lanes[u] >> 8) & 0x00FF00FF00FF00FFull);
      uint64_t n = (pairs * 0x0001000100010001ull) >> 48;
      for (uint32_t j = i; j < count; ++j) n += (miss[j] >> u) & 1u;
      reads_.reads[u] += n;
    }
  }

  // Any post-cache (and single-entry ones on very large grids): per sample, the post-cache misses
  // (inserted at once: the same order per pipeline as the plain path's insert at completion) and
  // the units whose sub-cube differs from the one the generator's cache test holds.
  void run_general(GeneratedBlock& blk, const RowRecord& row, uint32_t count, uint32_t at) {
    int64_t x = cur_.x, y = cur_.y, z = cur_.z;
    for (uint32_t i = 0; i < count; ++i, x += row.step[0], y += row.step[1], z += row.step[2]) {
      Generated g;
      const uint32_t bx = blk.base[0][at + i] = uint32_t(x >> kFracBits);
      const uint32_t by = blk.base[1][at + i] = uint32_t(y >> kFracBits);
      const uint32_t bz = blk.base[2][at + i] = uint32_t(z >> kFracBits);
      g.miss = post_cache_misses(bx, by, bz);
      g.action = kNothing;
      g.units = g.merge_xor = 0;
      reads_.add(UnitReadCounter::kSpread[0][g.miss], UnitReadCounter::kSpread[1][g.miss]);
      if (g.miss && !prefetch_) {
        g.action = kResolve;
        g.units = g.miss;
      }
      if (!g.miss || !prefetch_) {
        blk.set(at + i, g);
        continue;
      }
      const UnitSubcubes sc = unit_subcubes(*t_, bx, by, bz);
      for (uint32_t m = g.miss; m; m &= m - 1) {
        const uint32_t u = uint32_t(std::countr_zero(m));
        const uint64_t id = sc.id(u);
        if (!(valid_ >> u & 1) || gen_id_[u] != id) g.units |= uint8_t(1u << u);
        gen_id_[u] = id;
      }
      if (g.units) g.action = kResolve;
      valid_ |= g.miss;
      blk.set(at + i, g);
    }
  }

  // Which of the 8 units miss their post-cache for the sample with base (bx, by, bz) (MODEL.md §2,
  // §9.1), inserting the misses.
  uint8_t post_cache_misses(uint32_t bx, uint32_t by, uint32_t bz) {
    if (started_ && bx == last_[0] && by == last_[1] && bz == last_[2] && post_entries_ > 0)
      return 0;  // same base: every unit's voxel is its post-cache's newest entry
    last_[0] = bx;
    last_[1] = by;
    last_[2] = bz;
    const uint32_t cand[3][2] = {{(bx + 1) & ~1u, bx | 1u}, {(by + 1) & ~1u, by | 1u}, {(bz + 1) & ~1u, bz | 1u}};
    uint8_t miss = 0;
    if constexpr (kSingle) {
      miss = started_ ? single_entry_misses(cand, last_cand_) : uint8_t(0xFF);
      for (int a = 0; a < 3; ++a) last_cand_[a][0] = cand[a][0], last_cand_[a][1] = cand[a][1];
    } else {
      const uint64_t kx[2] = {cand[0][0], cand[0][1]}, ky[2] = {t_->key[1][cand[1][0]], t_->key[1][cand[1][1]]},
                     kz[2] = {t_->key[2][cand[2][0]], t_->key[2][cand[2][1]]};
      for (uint32_t u = 0; u < 8; ++u) {
        const uint64_t key = kx[u & 1] + ky[(u >> 1) & 1] + kz[u >> 2];
        uint16_t v;
        if (post_entries_ > 0 && pc_[u].lookup(key, &v)) continue;
        miss |= uint8_t(1u << u);
        if (post_entries_ > 0) pc_[u].insert(key, 0);
      }
    }
    started_ = true;
    return miss;
  }

  const FrameTrace* f_;
  const GridTables* t_;
  bool prefetch_;
  uint32_t post_entries_;
  bool avx2_;  // fill() on the AVX2 path
  SampleCursor cur_;
  bool started_ = false;        // the pipeline generated a sample in this frame
  uint8_t valid_ = 0;           // units whose gen_id_ is valid in this work unit
  uint32_t gen_base_[3] = {};   // classify: the base of the last generated sample
  uint64_t gen_id_[8] = {};     // run_general: the sub-cube the engine's cache test holds per unit
  uint32_t last_[3] = {};       // post_cache_misses: the previous base
  uint32_t last_cand_[3][2] = {};
  PostCacheT pc_[8];
  uint32_t scratch_bits_[kGenBlock];
  UnitReadCounter reads_;
};

}  // namespace volmem::replay
