// Replay speed (timing level, post-caches on) on a 512^3 volume, 512x512 image, 1 and 2 threads (all
// frames, and one frame alone: its samples generated on the second thread, MODEL.md §10.2), and
// the frame rate each memory preset yields on that scene with its stall breakdown (as counters).
// The scene is recorded once (4-frame orbit of a 512^3 Shepp-Logan phantom, 1.6e9 samples) and cached
// at $VOLMEM_BENCH_TRACE (default /tmp/volmem-bench-512-4f.trace); set VOLMEM_BENCH_EDGE to bench a
// smaller edge (the image is then edge x edge). Frames replay in parallel, one per thread at a time,
// so 4 frames let two threads balance when one core runs slower than the other.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "recorder.h"
#include "replay.h"
#include "trace_io.h"

namespace {

uint32_t edge() {
  const char* e = std::getenv("VOLMEM_BENCH_EDGE");
  return e ? uint32_t(std::atoi(e)) : 512;
}

const std::string& scene_trace() {
  static const std::string path = [] {
    const char* env = std::getenv("VOLMEM_BENCH_TRACE");
    std::string p = env ? env : "/tmp/volmem-bench-" + std::to_string(edge()) + "-4f.trace";
    if (!std::filesystem::exists(p)) {
      volmem::tracegen::RecordRequest req;
      req.volume_spec = "shepp-logan:size=" + std::to_string(edge());
      req.path_spec = "orbit:frames=4";
      req.width = req.height = edge();
      req.threads = 2;
      req.out = p;
      req.quiet = true;
      volmem::tracegen::run_recording(req);
    }
    return p;
  }();
  return path;
}

std::string preset(const std::string& name) {
  return std::string(VOLMEM_SOURCE_DIR) + "/configs/memory/" + name + ".pbtxt";
}

void replay_speed(benchmark::State& state, volmem::replay::Fidelity fidelity, uint32_t frames = UINT32_MAX) {
  volmem::TraceReader trace(scene_trace());
  const volmem::pb::MemoryConfig config = volmem::replay::load_memory_config(preset("paper"), {});
  volmem::replay::ReplayOptions o;
  o.fidelity = fidelity;
  o.threads = unsigned(state.range(0));
  o.frames.end = frames;
  uint64_t samples = 0;
  for (auto _ : state) {
    const volmem::pb::ReplayReport r = volmem::replay::run_replay(trace, config, o);
    samples += r.totals().samples();
    benchmark::DoNotOptimize(r.totals().cycles());
  }
  state.SetItemsProcessed(int64_t(samples));
}

void BM_ReplayTiming(benchmark::State& state) { replay_speed(state, volmem::replay::Fidelity::kTiming); }
void BM_ReplaySubcube(benchmark::State& state) { replay_speed(state, volmem::replay::Fidelity::kSubcube); }
// One frame: with 2 threads the frame's samples are generated on the second one (MODEL.md §10.2).
void BM_ReplayTimingOneFrame(benchmark::State& state) { replay_speed(state, volmem::replay::Fidelity::kTiming, 1); }
BENCHMARK(BM_ReplayTiming)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.1);
BENCHMARK(BM_ReplayTimingOneFrame)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.1);
BENCHMARK(BM_ReplaySubcube)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.1);

// One run per preset: fps and the share of cycles of each stall cause.
void BM_Preset(benchmark::State& state, const std::string& name) {
  volmem::TraceReader trace(scene_trace());
  const volmem::pb::MemoryConfig config = volmem::replay::load_memory_config(preset(name), {});
  volmem::replay::ReplayOptions o;
  o.threads = 2;
  volmem::pb::ReplayReport r;
  for (auto _ : state) r = volmem::replay::run_replay(trace, config, o);
  const volmem::pb::FrameStats& t = r.totals();
  state.SetItemsProcessed(int64_t(t.samples()) * int64_t(state.iterations()));  // samples/s from wall time
  const double cyc = double(t.cycles());
  state.counters["fps"] = t.fps();
  state.counters["ideal_fps"] = t.ideal_cycles() ? config.clock_mhz() * 1e6 * r.frame_count() / double(t.ideal_cycles()) : 0;
  state.counters["demand%"] = 100 * double(t.stall_cycles().demand_miss()) / cyc;
  state.counters["bank_wait%"] = 100 * double(t.stall_cycles().bank_wait()) / cyc;
  state.counters["write_block%"] = 100 * double(t.stall_cycles().write_block()) / cyc;
  state.counters["bandwidth%"] = 100 * double(t.stall_cycles().bandwidth()) / cyc;
  state.counters["ports%"] = 100 * double(t.stall_cycles().port_contention()) / cyc;
  state.counters["hazards"] = double(t.hazards());
  state.counters["MB_per_frame"] = double(t.rdram_bytes()) / 1e6 / r.frame_count();
}

const int registered = [] {
  for (const char* p : {"paper", "paper-no-prefetch", "paper-blocking", "paper-no-postcache", "paper-1-pipeline",
                        "paper-segments-128", "conventional-dram", "ddr4-3200", "hbm2"})
    benchmark::RegisterBenchmark((std::string("BM_Preset/") + p).c_str(), BM_Preset, std::string(p))
        ->Iterations(1)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  return 0;
}();

}  // namespace

BENCHMARK_MAIN();
