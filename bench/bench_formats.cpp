// Container benchmarks: encode (validate + hash + encode + zstd + write) and decode (read + zstd +
// decode + validate + hash) speed in samples per second, and stored/raw bytes per sample per stream,
// on a synthetic perspective frame of a 512^3-like scene: S slices x 512 scanlines x 512 columns
// (S = 512 is the paper's full frame, 1.3e8 samples). The sub-cube stream is per touch, so its runs
// use fewer slices to keep memory modest; every figure is reported per sample.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <vector>
#include <filesystem>
#include <string>

#include "frame_summary.h"
#include "need_lists.h"
#include "trace_io.h"
#include "trace_model.h"
#include "volume.h"

namespace {

using namespace volmem;

constexpr uint32_t kDim = 600;   // volume edge (the frame's samples stay inside)
constexpr uint32_t kEdge = 4;    // sub-cube edge n
constexpr uint32_t kRows = 512, kCols = 512;

pb::TraceHeader bench_header() {
  pb::TraceHeader h;
  h.set_tool_version("bench");
  h.mutable_volume()->set_spec("synthetic:bench");
  h.mutable_volume()->set_dim_x(kDim);
  h.mutable_volume()->set_dim_y(kDim);
  h.mutable_volume()->set_dim_z(kDim);
  h.mutable_renderer()->set_subcube_edge(kEdge);
  return h;
}

// Perspective slice stack: slice s at depth 20+s; sample spacing grows with depth (0.9..1.0 voxel);
// row start positions come from double arithmetic rounded to fixed point, as a renderer's setup would
// (so the p0 residuals are small but not all zero). One row in 16 has an early-termination hole.
FrameTrace bench_frame(uint32_t slices, bool subcubes) {
  FrameTrace t;
  t.info.set_frame(0);
  t.subcube_edge = kEdge;
  t.has_voxels = true;
  t.has_subcubes = subcubes;
  t.rows.reserve(size_t(slices) * kRows);
  const uint64_t gx = (kDim + kEdge - 1) / kEdge, gy = gx;
  uint64_t samples = 0;
  for (uint32_t s = 0; s < slices; ++s) {
    const double spacing = 0.9 + 0.1 * s / 512.0;
    const double cx = 300.0 - spacing * kCols / 2, cy = 300.0 - spacing * kRows / 2;
    for (uint32_t v = 0; v < kRows; ++v) {
      RowRecord r;
      r.slice = s;
      r.v = v;
      r.p0[0] = std::llround(cx * kFixedOne);
      r.p0[1] = std::llround((cy + v * spacing) * kFixedOne);
      r.p0[2] = std::llround((20.0 + s + 0.013 * v) * kFixedOne);
      r.step[0] = std::llround(spacing * kFixedOne);
      r.step[1] = std::llround(0.002 * kFixedOne);
      r.step[2] = std::llround(0.031 * kFixedOne);
      r.run_begin = uint32_t(t.runs.size());
      if (v % 16 == 5) {
        t.runs.push_back(ColumnRun{0, 200});
        t.runs.push_back(ColumnRun{260, kCols - 260});
      } else {
        t.runs.push_back(ColumnRun{0, kCols});
      }
      r.run_count = uint32_t(t.runs.size()) - r.run_begin;
      r.sample_begin = samples;
      r.touch_begin = uint32_t(t.touches.size());
      uint32_t ordinal = 0;
      if (subcubes) {
        // first touches along the row: a small set, since a row meets each sub-cube once in a run
        uint64_t recent[16];
        int n_recent = 0, next_slot = 0;
        int64_t last_base[3] = {-1, -1, -1};
        for_each_sample(t, r, [&](uint32_t, int64_t x, int64_t y, int64_t z) {
          const int64_t b[3] = {x >> kFracBits, y >> kFracBits, z >> kFracBits};
          if (b[0] != last_base[0] || b[1] != last_base[1] || b[2] != last_base[2]) {
            for (int c = 0; c < 8; ++c) {
              const uint64_t id = uint64_t((b[0] + (c & 1)) / kEdge) +
                                  gx * (uint64_t((b[1] + ((c >> 1) & 1)) / kEdge) + gy * uint64_t((b[2] + (c >> 2)) / kEdge));
              bool seen = false;
              for (int k = 0; k < n_recent && !seen; ++k) seen = recent[k] == id;
              if (seen) continue;
              recent[next_slot] = id;  // ring of the 16 latest first touches
              next_slot = (next_slot + 1) % 16;
              n_recent = std::min(n_recent + 1, 16);
              t.touches.push_back(SubcubeTouch{uint32_t(id), ordinal});
            }
            std::copy(b, b + 3, last_base);
          }
          ++ordinal;
        });
      } else {
        for (uint32_t k = 0; k < r.run_count; ++k) ordinal += t.runs[r.run_begin + k].length;
      }
      r.sample_count = ordinal;
      r.touch_count = uint32_t(t.touches.size()) - r.touch_begin;
      samples += ordinal;
      t.rows.push_back(r);
    }
  }
  t.info.set_sample_count(samples);
  return t;
}

std::string bench_path() {
  const char* base = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
  return std::string(base) + "/volmem-bench-" + std::to_string(::getpid()) + ".trace";
}

void report_bytes(benchmark::State& state, const std::string& path, uint64_t samples) {
  TraceReader r(path);
  double stored[kChunkKinds] = {}, raw[kChunkKinds] = {};
  for (const ChunkLocation& c : r.chunks()) {
    stored[size_t(c.kind)] += double(c.stored_bytes);
    raw[size_t(c.kind)] += double(c.raw_bytes);
  }
  const double n = double(samples);
  state.counters["voxel_B/sample"] = stored[size_t(ChunkKind::kVoxel)] / n;
  state.counters["voxel_raw_B/sample"] = raw[size_t(ChunkKind::kVoxel)] / n;
  state.counters["subcube_B/sample"] = stored[size_t(ChunkKind::kSubcube)] / n;
  state.counters["subcube_raw_B/sample"] = raw[size_t(ChunkKind::kSubcube)] / n;
  state.counters["samples"] = n;
  state.counters["touches/row"] = double(r.read_frame_info(0).subcube_touch_count()) / double(r.read_frame_info(0).row_count());
}

// args: slices, with sub-cube stream (0/1)
void BM_Encode(benchmark::State& state) {
  const FrameTrace frame = bench_frame(uint32_t(state.range(0)), state.range(1) != 0);
  const std::string path = bench_path();
  for (auto _ : state) {
    TraceWriter w(path, bench_header());
    w.add_frame(frame, nullptr);
    w.finish();
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(frame.sample_count()));
  report_bytes(state, path, frame.sample_count());
  std::filesystem::remove(path);
}

// args: slices, with sub-cube stream (0/1), decode sub-cubes (0/1), decode voxels (0/1)
void BM_Decode(benchmark::State& state) {
  const FrameTrace frame = bench_frame(uint32_t(state.range(0)), state.range(1) != 0);
  const std::string path = bench_path();
  {
    TraceWriter w(path, bench_header());
    w.add_frame(frame, nullptr);
    w.finish();
  }
  TraceReader r(path);
  const StreamSelection sel{state.range(2) != 0, state.range(3) != 0};
  FrameTrace t;  // reused, as a replay loop would (read_frame_into keeps the arrays' memory)
  for (auto _ : state) {
    r.read_frame_into(0, sel, t);
    benchmark::DoNotOptimize(t.rows.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(frame.sample_count()));
  report_bytes(state, path, frame.sample_count());
  std::filesystem::remove(path);
}

void BM_HashVoxel(benchmark::State& state) {
  const FrameTrace frame = bench_frame(uint32_t(state.range(0)), false);
  for (auto _ : state) benchmark::DoNotOptimize(hash_voxel_stream(frame));
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(frame.sample_count()));
}

void BM_HashSubcube(benchmark::State& state) {
  const FrameTrace frame = bench_frame(uint32_t(state.range(0)), true);
  for (auto _ : state) benchmark::DoNotOptimize(hash_subcube_stream(frame));
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(frame.sample_count()));
}

// The record path's Need lists (need_lists.h) of one frame: the summary's counts, compute_need_lists
// with a scratch kept across frames (as the recorder keeps it) and the NeedLists encoding. arg: slices.
void BM_NeedLists(benchmark::State& state) {
  FrameTrace frame = bench_frame(uint32_t(state.range(0)), true);
  *frame.info.mutable_summary() = compute_frame_summary(frame, 0);
  NeedListsScratch scratch;
  std::string bytes;
  for (auto _ : state) {
    compute_need_lists(frame, &scratch);
    trace_detail::encode_need_lists(frame, bytes);
    benchmark::DoNotOptimize(bytes.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(frame.touches.size()));
  state.counters["entries"] = double(frame.need.size());
}

// A file volume as open_volume holds it (quantised 16-bit voxels in memory), for volume_content_hash.
class BenchVolume final : public VolumeSource {
 public:
  explicit BenchVolume(uint32_t n) : voxels_(size_t(n) * n * n) {
    info_.dims[0] = info_.dims[1] = info_.dims[2] = n;
    info_.spec = "bench";
    for (size_t i = 0; i < voxels_.size(); ++i) voxels_[i] = uint16_t(i * 2654435761u >> 16);
  }
  const VolumeInfo& info() const override { return info_; }
  void read_box(uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy, uint32_t sz,
                uint16_t* out) const override {
    const size_t n = info_.dims[0];
    for (uint32_t z = 0; z < sz; ++z)
      for (uint32_t y = 0; y < sy; ++y)
        std::copy_n(&voxels_[((z0 + z) * n + y0 + y) * n + x0], sx, out + (size_t(z) * sy + y) * sx);
  }

 private:
  VolumeInfo info_;
  std::vector<uint16_t> voxels_;
};

// VolumeRef.content_hash of a 512^3 file volume: done once per recording and per data-mode replay
void BM_VolumeContentHash(benchmark::State& state) {
  const BenchVolume v(uint32_t(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(volume_content_hash(v));
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(v.info().dims[0]) * v.info().dims[1] * v.info().dims[2] * 2);
}
BENCHMARK(BM_VolumeContentHash)->Arg(512)->Unit(benchmark::kMillisecond)->UseRealTime();

// voxel stream only, the paper's full 512 x 512 x 512 frame
BENCHMARK(BM_Encode)->Args({512, 0})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Decode)->Args({512, 0, 0, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_HashVoxel)->Arg(512)->Unit(benchmark::kMillisecond);
// both streams on a 64-slice stack (1/8 of the frame), reported per sample
BENCHMARK(BM_Encode)->Args({64, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Decode)->Args({64, 1, 1, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Decode)->Args({64, 1, 1, 0})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_HashSubcube)->Arg(64)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NeedLists)->Arg(64)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
