#include "renderer.h"

#include <algorithm>
#include <array>
#include <bit>
#include <atomic>
#include <barrier>
#include <exception>
#include <memory>
#include <mutex>

#include "parallel_for.h"
#include "status.h"

namespace volmem::tracegen {
namespace {

// An append-only buffer in fixed 256 KiB blocks, kept from frame to frame. Unlike a growing vector it
// never copies what it holds into a bigger buffer: a vector doubling from empty to a chunk's ~7 MB of
// touches copies all of it once more on the way, and a chunk that outgrows last frame's capacity would
// move to fresh memory twice the size; here it takes one more block.
template <class T>
class BlockBuffer {
 public:
  static constexpr size_t kBlock = (size_t{256} << 10) / sizeof(T);

  void push_back(const T& x) {
    if (cur_ == end_) [[unlikely]] next_block();
    *cur_++ = x;
  }
  size_t size() const { return used_ ? (used_ - 1) * kBlock + size_t(cur_ - blocks_[used_ - 1].get()) : 0; }
  const T& operator[](size_t i) const { return blocks_[i / kBlock][i % kBlock]; }  // i < size()
  void clear() {  // keeps the blocks
    used_ = 0;
    cur_ = end_ = nullptr;
  }
  void truncate(size_t n) {  // n <= size()
    if (n == 0) return clear();
    used_ = (n - 1) / kBlock + 1;
    T* b = blocks_[used_ - 1].get();
    cur_ = b + (n - (used_ - 1) * kBlock);
    end_ = b + kBlock;
  }
  // f(pointer, count) for the contiguous pieces of elements [begin, begin + count).
  template <class F>
  void for_each_span(size_t begin, size_t count, F&& f) const {
    while (count) {
      const size_t i = begin % kBlock, n = std::min(count, kBlock - i);
      f(blocks_[begin / kBlock].get() + i, n);
      begin += n;
      count -= n;
    }
  }

 private:
  void next_block() {
    if (used_ == blocks_.size()) blocks_.push_back(std::make_unique_for_overwrite<T[]>(kBlock));
    cur_ = blocks_[used_++].get();
    end_ = cur_ + kBlock;
  }
  std::vector<std::unique_ptr<T[]>> blocks_;
  size_t used_ = 0;  // blocks in use; the last one is filled up to cur_
  T* cur_ = nullptr;
  T* end_ = nullptr;
};

// A chunk's first touches, packed while they wait for the merge: one 32-bit word per touch, the steps of
// its id and ordinal from the row's previous touch ((id step + 2^15) << 16 | ordinal step), when the id
// step lies in -2^15..2^15-1 and the ordinal step below 0xffff; else the escape word (low half 0xffff)
// and then the id and the ordinal in full (a row's first touch, a jump across the grid). Along a row the
// touches move by a sub-cube or a footprint at a time, so nearly every touch takes one word: half the
// 8 bytes of a SubcubeTouch, i.e. ~220 MB less fresh memory per 512^3 paper frame (54 M touches), which
// the chunks hold besides the merged frame's own copy.
class PackedTouches {
 public:
  // prev_id / prev_ordinal: the row's previous touch (0, 0 at the row's start), kept by the caller (in
  // registers: members would be reloaded after every store of a word, which may alias them)
  [[gnu::always_inline]] void push(uint32_t id, uint32_t ordinal, uint32_t& prev_id, uint32_t& prev_ordinal) {
    const int64_t step = int64_t(id) - int64_t(prev_id);
    const uint32_t ordinal_step = ordinal - prev_ordinal;  // ordinals never decrease along a row
    if (step >= -32768 && step <= 32767 && ordinal_step < 0xffff) {
      words_.push_back(uint32_t(step + 32768) << 16 | ordinal_step);
    } else {
      words_.push_back(0xffff);
      words_.push_back(id);
      words_.push_back(ordinal);
    }
    prev_id = id;
    prev_ordinal = ordinal;
  }
  size_t words() const { return words_.size(); }
  void truncate(size_t words) { words_.truncate(words); }
  void clear() { words_.clear(); }
  // The n touches of the row whose words start at `word`, into out.
  void decode(size_t word, uint32_t n, SubcubeTouch* out) const {
    uint32_t id = 0, ordinal = 0;
    for (uint32_t k = 0; k < n; ++k) {
      const uint32_t x = words_[word++];
      if ((x & 0xffff) != 0xffff) {
        id += (x >> 16) - 32768u;  // modulo 2^32: the signed step
        ordinal += x & 0xffff;
      } else {
        id = words_[word];
        ordinal = words_[word + 1];
        word += 2;
      }
      out[k] = SubcubeTouch{id, ordinal};
    }
  }

 private:
  BlockBuffer<uint32_t> words_;
};

// What one row chunk (kRowChunk consecutive rows) produces over the frame, in the order the chunk renders
// its rows (slice by slice, v ascending within a slice); merged into render order at the end of the frame.
struct ChunkState {
  std::vector<RowRecord> rows;           // run_begin indexes runs; touch_begin is the row's first word in touches
  PackedTouches touches;
  uint64_t touch_total = 0;              // touches (not words) in `touches`
  BlockBuffer<ColumnRun> runs;
  std::vector<size_t> slice_rows_end;    // rows.size() at the end of each slice
  uint64_t sample_total = 0;
};

// One render thread's scratch: the row's samples waiting for the batch shader, and its output.
struct ThreadScratch {
  std::unique_ptr<render::SampleBatch> batch = std::make_unique<render::SampleBatch>();
  std::unique_ptr<render::BatchOut> shaded = std::make_unique<render::BatchOut>();
};

}  // namespace

// Where a merged row's touches and runs come from.
struct ChunkSource {
  uint32_t chunk, touch_begin, run_begin;
};

struct RenderScratch {
  std::vector<ChunkState> chunks;
  std::vector<ThreadScratch> threads;
  std::vector<ChunkSource> sources;  // the merge's per-row source positions
  FrameTrace spare;  // a recycled frame's vectors (capacity only)
};

namespace {

struct Footprint {
  uint32_t x0 = ~0u, x1 = 0, y0 = 0, y1 = 0, z0 = 0, z1 = 0;
};

// kDistinctCorners[d]: the corners (bit i = corner i) of a footprint whose axes with two distinct
// sub-cubes are the set bits of d (bit 0 x, 1 y, 2 z): those that take the upper sub-cube only on such axes.
constexpr std::array<uint8_t, 8> kDistinctCorners = [] {
  std::array<uint8_t, 8> t{};
  for (uint32_t d = 0; d < 8; ++d)
    for (uint32_t i = 0; i < 8; ++i)
      if ((i & ~d) == 0) t[d] |= uint8_t(1u << i);
  return t;
}();

}  // namespace

FrameRenderer::FrameRenderer(const BrickedVolume& volume, const pb::TraceHeader& header)
    : volume_(volume), header_(header) {
  const uint32_t n = volume.subcube_edge();
  for (int a = 0; a < 3; ++a) {
    const uint32_t dim = volume.info().dims[a];
    subcube_grid_[a] = (dim + n - 1) / n;
    subcube_of_[a].resize(dim);
    for (uint32_t i = 0; i < dim; ++i) subcube_of_[a][i] = i / n;
  }
  if (uint64_t(subcube_grid_[0]) * subcube_grid_[1] * subcube_grid_[2] > kMaxSubcubeIds)
    throw Error(volume.info().spec, "--subcube-edge " + std::to_string(n),
                "the sub-cube grid " + std::to_string(subcube_grid_[0]) + "x" + std::to_string(subcube_grid_[1]) + "x" +
                    std::to_string(subcube_grid_[2]) + " has more than 2^32 sub-cubes (the most a trace's "
                    "sub-cube ids hold in memory); use a larger --subcube-edge");
}

FrameRenderer::~FrameRenderer() = default;

RenderedFrame FrameRenderer::render(uint32_t frame, const pb::Camera& camera, const RenderOptions& opt) const {
  RenderedFrame out;
  const pb::RendererSettings& rs = header_.renderer();
  out.geometry = compute_geometry(volume_.info(), camera, rs);
  const FrameGeometry& g = out.geometry;
  const render::RenderSetup setup = render::RenderSetup::from_parts(header_.transfer(), header_.shading(), rs,
                                                                    header_.volume(), g.slice);
  render::Compositor comp(setup);

  if (!scratch_) scratch_ = std::make_unique<RenderScratch>();
  FrameTrace& ft = out.trace;
  ft.subcube_edge = volume_.subcube_edge();
  ft.has_subcubes = opt.record_subcubes;
  ft.has_voxels = opt.record_voxels;
  ft.info.set_frame(frame);
  *ft.info.mutable_camera() = camera;
  *ft.info.mutable_geometry() = g.slice;

  const uint32_t threads = std::max<uint32_t>(1, opt.threads);
  const uint32_t chunks = (g.grid_h + kRowChunk - 1) / kRowChunk;
  // Reuse the previous frame's buffers (their capacity): fresh ones cost a page fault per 4 KiB.
  std::vector<ChunkState>& chunk_states = scratch_->chunks;
  if (chunk_states.size() < chunks) chunk_states.resize(chunks);
  for (ChunkState& cs : chunk_states) {
    cs.rows.clear();
    cs.touches.clear();
    cs.touch_total = 0;
    cs.runs.clear();
    cs.slice_rows_end.clear();
    cs.sample_total = 0;
  }
  if (scratch_->threads.size() < threads) scratch_->threads.resize(threads);
  const bool early = rs.early_termination();
  const float term_alpha = float(rs.termination_alpha());
  const bool leap = rs.space_leaping();
  const bool shade = opt.shade || early;  // early termination needs the opacities
  const bool want_footprint = leap || opt.record_subcubes;
  const uint32_t gx = subcube_grid_[0], gy = subcube_grid_[1];
  const uint32_t* scx = subcube_of_[0].data();
  const uint32_t* scy = subcube_of_[1].data();
  const uint32_t* scz = subcube_of_[2].data();
  uint64_t frame_samples = 0;

  // Is every sample whose neighbourhood lies in footprint fp transparent? The trilinear value lies between
  // the smallest and largest voxel of the 8, hence within the hull of the sub-cubes' ranges.
  auto footprint_transparent = [&](const Footprint& fp) {
    uint32_t lo = 0xffff, hi = 0;
    for (int i = 0; i < 8; ++i) {
      uint16_t l, h;
      volume_.subcube_range(i & 1 ? fp.x1 : fp.x0, i & 2 ? fp.y1 : fp.y0, i & 4 ? fp.z1 : fp.z0, &l, &h);
      lo = std::min<uint32_t>(lo, l);
      hi = std::max<uint32_t>(hi, h);
    }
    return setup.lut.transparent_range(lo, hi);
  };

  // The row's first touches need no set of the sub-cubes seen so far: along a row every coordinate of
  // the base voxel is monotonic (a linear DDA), so on each axis the samples whose footprint reaches a
  // given sub-cube are consecutive, and a sub-cube of a recorded footprint was recorded before iff it
  // lies in the row's last recorded footprint (every sample between its first recording and this one
  // reaches it too). Skipped samples (terminated, leapt) do not break this: the last recorded footprint
  // lies between.
  auto render_row = [&](uint32_t s, uint32_t v, ChunkState& st, ThreadScratch& ts) {
    int64_t p0[3], step[3];
    g.row_dda(s, v, p0, step);
    uint32_t lo, hi;
    if (!active_columns(p0, step, g.dims, g.grid_w, &lo, &hi)) return;
    RowRecord row;
    row.slice = s;
    row.v = v;
    for (int i = 0; i < 3; ++i) {
      row.p0[i] = p0[i];
      row.step[i] = step[i];
    }
    row.run_begin = uint32_t(st.runs.size());
    row.touch_begin = uint32_t(st.touches.words());
    uint32_t row_touches = 0, prev_id = 0, prev_ordinal = 0;  // the row's touches so far, its last
    // fp_last: the row's last footprint whose sub-cubes were recorded (at first the default, an empty
    // box: x0 > x1)
    Footprint fp_cur, fp_last;
    bool fp_transparent = false, fp_inserted = false, in_run = false;
    uint32_t last_b[3] = {~0u, ~0u, ~0u};
    uint32_t ordinal = 0;
    ColumnRun run{0, 0};  // the run being extended; pushed when the next one starts or the row ends
    int64_t x = p0[0] + int64_t(lo) * step[0], y = p0[1] + int64_t(lo) * step[1], z = p0[2] + int64_t(lo) * step[2];
    render::SampleBatch& batch = *ts.batch;
    uint32_t k = 0;  // samples in the batch (batch.n is set when it is shaded)
    const BrickedVolume::Tables vt = volume_.tables();
    const uint32_t sy_ = vt.stride_y, sz_ = vt.stride_z;
    uint32_t brick = ~0u;           // the last sample's brick and its voxels
    const uint16_t* brick_voxels = nullptr;
    for (uint32_t c = lo; c < hi; ++c, x += step[0], y += step[1], z += step[2]) {
      if (early && comp.opacity(c, v) >= term_alpha) {
        in_run = false;
        continue;
      }
      const uint32_t bx = uint32_t(x >> kFracBits), by = uint32_t(y >> kFracBits), bz = uint32_t(z >> kFracBits);
      if (want_footprint) {
        if (bx != last_b[0] || by != last_b[1] || bz != last_b[2]) {  // same base, same footprint
          // Per axis whose base moved (along a row mostly one): its two sub-cubes, and whether they changed
          bool moved = false;
          auto follow = [&moved](uint32_t b, uint32_t& last, const uint32_t* of, uint32_t& lo, uint32_t& hi) {
            if (b == last) return;
            last = b;
            const uint32_t new_lo = of[b], new_hi = of[b + 1];
            moved |= new_lo != lo || new_hi != hi;
            lo = new_lo;
            hi = new_hi;
          };
          follow(bx, last_b[0], scx, fp_cur.x0, fp_cur.x1);
          follow(by, last_b[1], scy, fp_cur.y0, fp_cur.y1);
          follow(bz, last_b[2], scz, fp_cur.z0, fp_cur.z1);
          if (moved) {
            fp_transparent = leap && footprint_transparent(fp_cur);
            fp_inserted = false;
          }
        }
        const Footprint& fp = fp_cur;
        if (fp_transparent) {
          in_run = false;
          continue;
        }
        if (opt.record_subcubes && !fp_inserted) {
          // The footprint's distinct sub-cubes in corner order, except those of the last recorded one, as
          // bit masks over the 8 corners (corner i takes x1 if i & 1, y1 if i & 2, z1 if i & 4): a corner
          // is a copy of a lower one where its axis's two sub-cubes coincide, and was recorded before iff
          // each of its coordinates lies in the last recorded footprint.
          const uint32_t distinct = kDistinctCorners[uint32_t(fp.x1 != fp.x0) | uint32_t(fp.y1 != fp.y0) << 1 |
                                                     uint32_t(fp.z1 != fp.z0) << 2];
          auto in = [](uint32_t v, uint32_t lo, uint32_t hi) { return v >= lo && v <= hi; };
          const uint32_t recorded =
              ((in(fp.x0, fp_last.x0, fp_last.x1) ? 0x55u : 0u) | (in(fp.x1, fp_last.x0, fp_last.x1) ? 0xAAu : 0u)) &
              ((in(fp.y0, fp_last.y0, fp_last.y1) ? 0x33u : 0u) | (in(fp.y1, fp_last.y0, fp_last.y1) ? 0xCCu : 0u)) &
              ((in(fp.z0, fp_last.z0, fp_last.z1) ? 0x0Fu : 0u) | (in(fp.z1, fp_last.z0, fp_last.z1) ? 0xF0u : 0u));
          for (uint32_t m = distinct & ~recorded; m; m &= m - 1) {
            const uint32_t i = uint32_t(std::countr_zero(m));
            const uint32_t sx = i & 1 ? fp.x1 : fp.x0, sy = i & 2 ? fp.y1 : fp.y0, sz = i & 4 ? fp.z1 : fp.z0;
            const uint32_t id = sx + gx * (sy + gy * sz);  // below 2^32 (the constructor checked the grid)
            st.touches.push(id, ordinal, prev_id, prev_ordinal);
            ++row_touches;
          }
          fp_inserted = true;
          fp_last = fp;
        }
      }
      if (!in_run) {
        if (run.length) st.runs.push_back(run);
        run = ColumnRun{c, 0};
        in_run = true;
      }
      ++run.length;
      if (shade) {
        // The sample joins the row's batch; the batch shader gives what comp.add_sample_at would.
        constexpr float kInvOne = 1.f / float(kFixedOne);
        const uint32_t b = vt.brick[0][bx] + vt.brick[1][by] + vt.brick[2][bz];
        if (b != brick) {
          brick = b;
          brick_voxels = volume_.brick_voxels(b);
        }
        const uint16_t* p = brick_voxels + vt.local[0][bx] + vt.local[1][by] + vt.local[2][bz];
        batch.vox[0][k] = p[0];
        batch.vox[1][k] = p[1];
        batch.vox[2][k] = p[sy_];
        batch.vox[3][k] = p[sy_ + 1];
        batch.vox[4][k] = p[sz_];
        batch.vox[5][k] = p[sz_ + 1];
        batch.vox[6][k] = p[sz_ + sy_];
        batch.vox[7][k] = p[sz_ + sy_ + 1];
        batch.fx[k] = float(x & (kFixedOne - 1)) * kInvOne;
        batch.fy[k] = float(y & (kFixedOne - 1)) * kInvOne;
        batch.fz[k] = float(z & (kFixedOne - 1)) * kInvOne;
        batch.col[k] = c;
        if (++k == render::kBatch) {
          batch.n = k;
          comp.add_batch(batch, *ts.shaded, v);
          k = 0;
        }
      }
      ++ordinal;
    }
    if (k) {
      batch.n = k;
      comp.add_batch(batch, *ts.shaded, v);
    }
    if (run.length) st.runs.push_back(run);
    if (ordinal == 0) {  // every column terminated or leapt: the row takes no samples and is not recorded
      st.runs.truncate(row.run_begin);
      st.touches.truncate(row.touch_begin);
      return;
    }
    row.sample_count = ordinal;
    st.sample_total += ordinal;
    row.run_count = uint32_t(st.runs.size()) - row.run_begin;
    row.touch_count = row_touches;
    st.touch_total += row_touches;
    st.rows.push_back(row);
  };
  auto render_chunk_slice = [&](uint32_t j, uint32_t s, ThreadScratch& ts) {
    ChunkState& cs = chunk_states[j];
    for (uint32_t v = j * kRowChunk; v < std::min(g.grid_h, (j + 1) * kRowChunk); ++v) render_row(s, v, cs, ts);
    cs.slice_rows_end.push_back(cs.rows.size());
  };

  // Merges the chunks' rows into render order: slice by slice, and within a slice in v order (chunk j
  // holds rows j*kRowChunk.., in slice order). The row records are placed serially (prefix sums); the
  // bulk of the data, the touches and runs, is copied by all threads.
  // The frame's vectors are a recycled frame's when there is one (their pages are mapped already).
  auto merge_frame = [&]() {
    size_t rows = 0, touches = 0, runs = 0;
    for (uint32_t j = 0; j < chunks; ++j) {
      rows += chunk_states[j].rows.size();
      touches += chunk_states[j].touch_total;
      runs += chunk_states[j].runs.size();
    }
    ft.rows = std::move(scratch_->spare.rows);
    ft.touches = std::move(scratch_->spare.touches);
    ft.runs = std::move(scratch_->spare.runs);
    // Empty, with a recycled frame's capacity for the writer's compute_need_lists (need_lists.h).
    ft.need_units = std::move(scratch_->spare.need_units);
    ft.need = std::move(scratch_->spare.need);
    ft.need_units.clear();
    ft.need.clear();
    // Sized to n, with room for half as much again when it must grow: the next frame often takes a few %
    // more (the paper scene's second frame 11 % more touches) and would otherwise move to fresh memory;
    // the spare room costs nothing until written (a large allocation is its own mapping, untouched pages
    // are never faulted in). A recycled vector keeps its stale elements: the merge overwrites every one
    // below n, and resize() then writes only those beyond the old size (not 870 MB of zeros per frame).
    auto size_with_room = [](auto& v, size_t n) {
      if (v.capacity() < n) {
        v.clear();
        v.reserve(n + n / 2);
      }
      v.resize(n);
    };
    ft.rows.clear();
    if (ft.rows.capacity() < rows) ft.rows.reserve(rows + rows / 2);
    size_with_room(ft.touches, touches);
    size_with_room(ft.runs, runs);
    std::vector<ChunkSource>& sources = scratch_->sources;
    sources.clear();
    sources.reserve(rows);
    uint32_t touch_end = 0, run_end = 0;
    for (uint32_t s = 0; s < g.slices; ++s) {
      for (uint32_t j = 0; j < chunks; ++j) {
        const ChunkState& cs = chunk_states[j];
        for (size_t i = s ? cs.slice_rows_end[s - 1] : 0; i < cs.slice_rows_end[s]; ++i) {
          RowRecord r = cs.rows[i];
          sources.push_back(ChunkSource{j, r.touch_begin, r.run_begin});
          r.sample_begin = frame_samples;
          frame_samples += r.sample_count;
          r.touch_begin = touch_end;
          r.run_begin = run_end;
          touch_end += r.touch_count;
          run_end += r.run_count;
          ft.rows.push_back(r);
        }
      }
    }
    constexpr size_t kRowsPerPart = 4096;
    const size_t parts = (ft.rows.size() + kRowsPerPart - 1) / kRowsPerPart;
    parallel_for(parts, threads, [&](size_t part) {
      const size_t end = std::min(ft.rows.size(), (part + 1) * kRowsPerPart);
      for (size_t i = part * kRowsPerPart; i < end; ++i) {
        const RowRecord& r = ft.rows[i];
        const ChunkState& cs = chunk_states[sources[i].chunk];
        cs.touches.decode(sources[i].touch_begin, r.touch_count, ft.touches.data() + r.touch_begin);
        ColumnRun* run_to = ft.runs.data() + r.run_begin;
        cs.runs.for_each_span(sources[i].run_begin, r.run_count, [&](const ColumnRun* from, size_t n) {
          run_to = std::copy_n(from, n, run_to);
        });
      }
    });
  };

  std::exception_ptr failure;
  std::mutex failure_lock;
  auto record_failure = [&]() {
    std::lock_guard<std::mutex> lock(failure_lock);
    if (!failure) failure = std::current_exception();
  };
  auto failed = [&]() {
    std::lock_guard<std::mutex> lock(failure_lock);
    return bool(failure);
  };
  if (!setup.shadows) {
    // Without shadows a pixel's samples depend only on that pixel's earlier samples, so each chunk of
    // rows goes through all the slices at once (in slice order): its rows sweep one band of the volume,
    // whose bricks stay in the cache from slice to slice, and no thread waits for another. Chunks are
    // handed out by an atomic counter; the merge puts the rows into render order whoever rendered them.
    std::atomic<uint32_t> next_chunk{0};
    std::mutex progress_lock;
    uint32_t chunks_done = 0;
    parallel_for(threads, threads, [&](size_t t) {
      for (uint32_t j; !failed() && (j = next_chunk.fetch_add(1)) < chunks;) {
        try {
          for (uint32_t s = 0; s < g.slices; ++s) render_chunk_slice(j, s, scratch_->threads[t]);
          if (opt.progress) {
            std::lock_guard<std::mutex> lock(progress_lock);
            uint64_t samples = 0;
            for (const ChunkState& cs : chunk_states) samples += cs.sample_total;  // a progress estimate
            opt.progress(++chunks_done, chunks, samples);
          }
        } catch (...) {
          record_failure();
        }
      }
    });
  } else {
    // Shadows: the light buffer couples neighbouring pixels from slice to slice, so the frame goes slice
    // by slice; thread t renders row chunks t, t+threads, ... of each slice, then all meet at a barrier
    // whose completion advances the light buffer.
    uint32_t slice_done = 0;
    auto on_slice_end = [&]() noexcept {
      try {
        ++slice_done;
        if (slice_done < g.slices) comp.advance_light_to(slice_done);
        uint64_t samples = 0;
        for (const ChunkState& cs : chunk_states) samples += cs.sample_total;
        if (opt.progress) opt.progress(slice_done, g.slices, samples);
      } catch (...) {
        record_failure();
      }
    };
    std::barrier sync(std::ptrdiff_t(threads), on_slice_end);
    // One body per thread, all at once (they meet at the barrier after every slice); a body never
    // throws, its failure goes into `failure`.
    parallel_for(threads, threads, [&](size_t t) {
      for (uint32_t s = 0; s < g.slices; ++s) {
        try {
          if (!failed())
            for (uint32_t j = uint32_t(t); j < chunks; j += threads) render_chunk_slice(j, s, scratch_->threads[t]);
        } catch (...) {
          record_failure();
        }
        sync.arrive_and_wait();
      }
    });
  }
  if (failure) std::rethrow_exception(failure);
  if (opt.before_merge) opt.before_merge();
  merge_frame();

  ft.info.set_sample_count(frame_samples);
  ft.info.set_row_count(uint32_t(ft.rows.size()));
  ft.info.set_subcube_touch_count(ft.touches.size());
  if (shade) out.image = comp.finish();
  return out;
}

void FrameRenderer::recycle(RenderedFrame&& frame) const {
  if (!scratch_) scratch_ = std::make_unique<RenderScratch>();
  scratch_->spare.rows = std::move(frame.trace.rows);
  scratch_->spare.touches = std::move(frame.trace.touches);
  scratch_->spare.runs = std::move(frame.trace.runs);
  scratch_->spare.need_units = std::move(frame.trace.need_units);
  scratch_->spare.need = std::move(frame.trace.need);
}

void fill_hashes(FrameTrace* t) {
  if (t->has_subcubes) t->info.set_subcube_hash(hash_subcube_stream(*t));
  if (t->has_voxels) t->info.set_voxel_hash(hash_voxel_stream(*t));
}

}  // namespace volmem::tracegen
