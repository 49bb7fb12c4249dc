#include "renderer.h"

#include <algorithm>
#include <barrier>
#include <exception>
#include <mutex>

#include "parallel_for.h"
#include "status.h"

namespace volmem::tracegen {
namespace {

// Set of sub-cube ids touched by the current row: open addressing with a generation stamp, so clearing
// for the next row is O(1). Grows (rarely, never per sample) when half full.
class RowSubcubeSet {
 public:
  RowSubcubeSet() { resize(1024); }
  void clear() {
    if (++stamp_ == 0) {  // wrapped: really clear
      std::fill(stamps_.begin(), stamps_.end(), 0u);
      stamp_ = 1;
    }
    count_ = 0;
  }
  // True if id was not in the set (and inserts it).
  bool insert(uint64_t id) {
    if (2 * (count_ + 1) > keys_.size()) grow();
    size_t h = size_t((id * 0x9E3779B97F4A7C15ull) >> 20) & mask_;
    while (stamps_[h] == stamp_) {
      if (keys_[h] == id) return false;
      h = (h + 1) & mask_;
    }
    stamps_[h] = stamp_;
    keys_[h] = id;
    ++count_;
    return true;
  }

 private:
  void resize(size_t cap) {
    keys_.assign(cap, 0);
    stamps_.assign(cap, 0);
    mask_ = cap - 1;
    stamp_ = 1;
    count_ = 0;
  }
  void grow() {
    std::vector<uint64_t> old_keys;
    std::vector<uint32_t> old_stamps;
    old_keys.swap(keys_);
    old_stamps.swap(stamps_);
    const uint32_t live = stamp_;
    resize(old_keys.size() * 2);
    for (size_t i = 0; i < old_keys.size(); ++i)
      if (old_stamps[i] == live) insert(old_keys[i]);
  }
  std::vector<uint64_t> keys_;
  std::vector<uint32_t> stamps_;
  size_t mask_ = 0, count_ = 0;
  uint32_t stamp_ = 1;
};

// What one thread produces over the frame; merged into render order once, at the end of the frame.
struct ThreadState {
  RowSubcubeSet set;
  std::vector<RowRecord> rows;           // touch_begin/run_begin index the vectors below
  std::vector<SubcubeTouch> touches;
  std::vector<ColumnRun> runs;
  std::vector<size_t> slice_rows_end;    // rows.size() at the end of each slice
  uint64_t sample_total = 0;
  // The row's samples waiting for the batch shader, and its output.
  std::unique_ptr<render::SampleBatch> batch = std::make_unique<render::SampleBatch>();
  std::unique_ptr<render::BatchOut> shaded = std::make_unique<render::BatchOut>();
};

}  // namespace

struct RenderScratch {
  std::vector<ThreadState> states;
  FrameTrace spare;  // a recycled frame's vectors (capacity only)
};

namespace {

struct Footprint {
  uint32_t x0 = ~0u, x1 = 0, y0 = 0, y1 = 0, z0 = 0, z1 = 0;
  bool operator==(const Footprint&) const = default;
};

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
  ft.rows = std::move(scratch_->spare.rows);
  ft.touches = std::move(scratch_->spare.touches);
  ft.runs = std::move(scratch_->spare.runs);
  ft.rows.clear();
  ft.touches.clear();
  ft.runs.clear();
  ft.subcube_edge = volume_.subcube_edge();
  ft.has_subcubes = opt.record_subcubes;
  ft.has_voxels = opt.record_voxels;
  ft.info.set_frame(frame);
  *ft.info.mutable_camera() = camera;
  *ft.info.mutable_geometry() = g.slice;

  const uint32_t threads = std::max<uint32_t>(1, opt.threads);
  // Reuse the previous frame's buffers (their capacity): fresh ones cost a page fault per 4 KiB.
  if (!scratch_) scratch_ = std::make_unique<RenderScratch>();
  std::vector<ThreadState>& states = scratch_->states;
  states.resize(threads);
  for (ThreadState& st : states) {
    st.rows.clear();
    st.touches.clear();
    st.runs.clear();
    st.slice_rows_end.clear();
    st.sample_total = 0;
  }
  const bool early = rs.early_termination();
  const float term_alpha = float(rs.termination_alpha());
  const bool leap = rs.space_leaping();
  const bool shade = opt.shade || early;  // early termination needs the opacities
  const bool want_footprint = leap || opt.record_subcubes;
  const uint32_t gx = subcube_grid_[0], gy = subcube_grid_[1];
  const uint32_t* scx = subcube_of_[0].data();
  const uint32_t* scy = subcube_of_[1].data();
  const uint32_t* scz = subcube_of_[2].data();
  const uint32_t chunks = (g.grid_h + kRowChunk - 1) / kRowChunk;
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

  auto render_row = [&](uint32_t s, uint32_t v, ThreadState& st) {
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
    row.touch_begin = uint32_t(st.touches.size());
    st.set.clear();
    // fp_last: the row's last footprint whose sub-cubes went into the set (at first the default,
    // an empty box: x0 > x1)
    Footprint fp_cur, fp_last;
    bool fp_transparent = false, fp_inserted = false, in_run = false;
    uint32_t last_b[3] = {~0u, ~0u, ~0u};
    uint32_t ordinal = 0;
    ColumnRun run{0, 0};  // the run being extended; pushed when the next one starts or the row ends
    int64_t x = p0[0] + int64_t(lo) * step[0], y = p0[1] + int64_t(lo) * step[1], z = p0[2] + int64_t(lo) * step[2];
    render::SampleBatch& batch = *st.batch;
    batch.n = 0;
    for (uint32_t c = lo; c < hi; ++c, x += step[0], y += step[1], z += step[2]) {
      if (early && comp.opacity(c, v) >= term_alpha) {
        in_run = false;
        continue;
      }
      const uint32_t bx = uint32_t(x >> kFracBits), by = uint32_t(y >> kFracBits), bz = uint32_t(z >> kFracBits);
      if (want_footprint) {
        if (bx != last_b[0] || by != last_b[1] || bz != last_b[2]) {  // same base, same footprint
          last_b[0] = bx, last_b[1] = by, last_b[2] = bz;
          const Footprint fp{scx[bx], scx[bx + 1], scy[by], scy[by + 1], scz[bz], scz[bz + 1]};
          if (!(fp == fp_cur)) {
            fp_cur = fp;
            fp_transparent = leap && footprint_transparent(fp);
            fp_inserted = false;
          }
        }
        const Footprint& fp = fp_cur;
        if (fp_transparent) {
          in_run = false;
          continue;
        }
        if (opt.record_subcubes && !fp_inserted) {
          // The footprint's distinct sub-cubes in corner order; those of the row's last inserted
          // footprint are in the set already, so only the others are looked up (same touches).
          for (int i = 0; i < 8; ++i) {
            if (((i & 1) && fp.x1 == fp.x0) || ((i & 2) && fp.y1 == fp.y0) || ((i & 4) && fp.z1 == fp.z0)) continue;
            const uint32_t sx = i & 1 ? fp.x1 : fp.x0, sy = i & 2 ? fp.y1 : fp.y0, sz = i & 4 ? fp.z1 : fp.z0;
            if (sx >= fp_last.x0 && sx <= fp_last.x1 && sy >= fp_last.y0 && sy <= fp_last.y1 &&
                sz >= fp_last.z0 && sz <= fp_last.z1)
              continue;
            const uint64_t id = uint64_t(sx) + uint64_t(gx) * (uint64_t(sy) + uint64_t(gy) * sz);
            if (st.set.insert(id)) st.touches.push_back(SubcubeTouch{id, ordinal});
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
        uint16_t vox[8];
        volume_.neighbourhood(bx, by, bz, vox);
        const uint32_t k = batch.n;
        for (int j = 0; j < 8; ++j) batch.vox[j][k] = vox[j];
        batch.fx[k] = float(x & (kFixedOne - 1)) * kInvOne;
        batch.fy[k] = float(y & (kFixedOne - 1)) * kInvOne;
        batch.fz[k] = float(z & (kFixedOne - 1)) * kInvOne;
        batch.col[k] = c;
        if (++batch.n == render::kBatch) {
          comp.add_batch(batch, *st.shaded, v);
          batch.n = 0;
        }
      }
      ++ordinal;
    }
    if (batch.n) {
      comp.add_batch(batch, *st.shaded, v);
      batch.n = 0;
    }
    if (run.length) st.runs.push_back(run);
    if (ordinal == 0) {  // every column terminated or leapt: the row takes no samples and is not recorded
      st.runs.resize(row.run_begin);
      st.touches.resize(row.touch_begin);
      return;
    }
    row.sample_count = ordinal;
    st.sample_total += ordinal;
    row.run_count = uint32_t(st.runs.size()) - row.run_begin;
    row.touch_count = uint32_t(st.touches.size()) - row.touch_begin;
    st.rows.push_back(row);
  };

  // Merges all threads' rows into render order: slice by slice, and within a slice in v order (row chunk j
  // was rendered by thread j % threads, so each thread's rows of a slice are already in v order).
  auto merge_frame = [&]() {
    size_t rows = 0, touches = 0, runs = 0;
    for (const ThreadState& st : states) {
      rows += st.rows.size();
      touches += st.touches.size();
      runs += st.runs.size();
    }
    ft.rows.reserve(rows);
    ft.touches.reserve(touches);
    ft.runs.reserve(runs);
    std::vector<size_t> cursor(threads, 0);
    for (uint32_t s = 0; s < g.slices; ++s) {
      for (uint32_t j = 0; j < chunks; ++j) {
        ThreadState& st = states[j % threads];
        size_t& i = cursor[j % threads];
        const uint32_t v_end = (j + 1) * kRowChunk;
        for (; i < st.slice_rows_end[s] && st.rows[i].v < v_end; ++i) {
          RowRecord r = st.rows[i];
          r.sample_begin = frame_samples;
          frame_samples += r.sample_count;
          const uint32_t tb = r.touch_begin, rb = r.run_begin;
          r.touch_begin = uint32_t(ft.touches.size());
          r.run_begin = uint32_t(ft.runs.size());
          ft.touches.insert(ft.touches.end(), st.touches.begin() + tb, st.touches.begin() + tb + r.touch_count);
          ft.runs.insert(ft.runs.end(), st.runs.begin() + rb, st.runs.begin() + rb + r.run_count);
          ft.rows.push_back(r);
        }
      }
    }
  };

  std::exception_ptr failure;
  std::mutex failure_lock;
  uint32_t slice_done = 0;
  auto on_slice_end = [&]() noexcept {
    try {
      uint64_t samples = 0;
      for (ThreadState& st : states) {
        st.slice_rows_end.push_back(st.rows.size());
        samples += st.sample_total;
      }
      ++slice_done;
      if (slice_done < g.slices) comp.advance_light_to(slice_done);
      if (opt.progress) opt.progress(slice_done, g.slices, samples);
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_lock);
      if (!failure) failure = std::current_exception();
    }
  };
  std::barrier sync(std::ptrdiff_t(threads), on_slice_end);
  auto worker = [&](uint32_t t) {
    for (uint32_t s = 0; s < g.slices; ++s) {
      try {
        bool failed;
        {
          std::lock_guard<std::mutex> lock(failure_lock);
          failed = bool(failure);
        }
        if (!failed)
          for (uint32_t j = t; j < chunks; j += threads)
            for (uint32_t v = j * kRowChunk; v < std::min(g.grid_h, (j + 1) * kRowChunk); ++v) render_row(s, v, states[t]);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_lock);
        if (!failure) failure = std::current_exception();
      }
      sync.arrive_and_wait();
    }
  };
  // One body per thread, all at once (they meet at the barrier after every slice); a body never
  // throws, its failure goes into `failure`.
  parallel_for(threads, threads, [&](size_t t) { worker(uint32_t(t)); });
  if (failure) std::rethrow_exception(failure);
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
}

void fill_hashes(FrameTrace* t) {
  if (t->has_subcubes) t->info.set_subcube_hash(hash_subcube_stream(*t));
  if (t->has_voxels) t->info.set_voxel_hash(hash_voxel_stream(*t));
}

}  // namespace volmem::tracegen
