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
#include <vector>

#include "recorder.h"
#include "analytic.h"
#include "replay.h"
#include "trace_io.h"

namespace {

uint32_t edge() {
  const char* e = std::getenv("VOLMEM_BENCH_EDGE");
  return e ? uint32_t(std::atoi(e)) : 512;
}

// The trace at $env (default: default_path), recorded once (2 threads) if the file does not exist.
std::string recorded_once(const char* env, const std::string& default_path, const std::string& volume,
                          const std::string& camera_path, uint32_t image_edge,
                          std::vector<uint32_t> segment_summaries = {}) {
  const char* given = std::getenv(env);
  std::string p = given ? given : default_path;
  if (!std::filesystem::exists(p)) {
    volmem::tracegen::RecordRequest req;
    req.volume_spec = volume;
    req.path_spec = camera_path;
    req.width = req.height = image_edge;
    req.threads = 2;
    req.out = p;
    req.quiet = true;
    req.segment_summaries = std::move(segment_summaries);
    volmem::tracegen::run_recording(req);
  }
  return p;
}

const std::string& scene_trace() {
  static const std::string path =
      recorded_once("VOLMEM_BENCH_TRACE", "/tmp/volmem-bench-" + std::to_string(edge()) + "-4f.trace",
                    "shepp-logan:size=" + std::to_string(edge()), "orbit:frames=4", edge());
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

// The analytic level per frame (at most about 1 ms; items/s = frames/s). Two scenes: the bench scene above (512^3
// orbit) and a 256^3 Marschner-Lobb fly-through (perspective slices from inside the volume: a distinct
// sample step per slice, the analytic level's worst case), recorded once and cached at
// $VOLMEM_BENCH_FLY_TRACE (default /tmp/volmem-bench-fly256.trace).
const std::string& fly_trace() {
  static const std::string path = recorded_once("VOLMEM_BENCH_FLY_TRACE", "/tmp/volmem-bench-fly256.trace",
                                                "marschner-lobb:size=256", "flythrough:frames=2", 256);
  return path;
}

const std::string& analytic_scene(int64_t which) { return which == 0 ? scene_trace() : fly_trace(); }

// A cached trace recorded before format 1.1 has no FRAME_INFO summary: the analytic figures would be
// those of the on-the-fly path (or of an empty summary), so the benchmark refuses to run on it.
bool has_recorded_summaries(const volmem::TraceReader& trace, benchmark::State& state) {
  for (uint32_t f = 0; f < trace.frame_count(); ++f) {
    if (!trace.read_frame_info(f).has_summary()) {
      state.SkipWithError((trace.path() + ": no FRAME_INFO summary (recorded before format 1.1): delete it to re-record").c_str());
      return false;
    }
  }
  return true;
}

// The estimate alone, from each frame's recorded FRAME_INFO summary (read before timing), with a fresh
// port-contention memo per frame as a frame replayed alone has: time per frame in ms.
void BM_AnalyticEstimate(benchmark::State& state) {
  volmem::TraceReader trace(analytic_scene(state.range(0)));
  const volmem::pb::MemoryConfig config = volmem::replay::load_memory_config(preset("paper"), {});
  const volmem::pb::TraceHeader& h = trace.header();
  const uint32_t dims[3] = {h.volume().dim_x(), h.volume().dim_y(), h.volume().dim_z()};
  if (!has_recorded_summaries(trace, state)) return;
  std::vector<volmem::pb::FrameInfo> infos;
  for (uint32_t f = 0; f < trace.frame_count(); ++f) infos.push_back(trace.read_frame_info(f));
  for (auto _ : state) {
    for (const volmem::pb::FrameInfo& info : infos) {
      const volmem::pb::FrameStats st = volmem::replay::estimate_analytic_summary(info, info.summary(), config, dims);
      benchmark::DoNotOptimize(st.cycles());
    }
  }
  state.SetItemsProcessed(int64_t(infos.size()) * int64_t(state.iterations()));  // frames/s from wall time
}
// The whole level as `replay run --fidelity analytic` runs it: read and check each frame's chunks, estimate.
void BM_AnalyticReplay(benchmark::State& state) {
  volmem::TraceReader trace(analytic_scene(state.range(0)));
  const volmem::pb::MemoryConfig config = volmem::replay::load_memory_config(preset("paper"), {});
  volmem::replay::ReplayOptions o;
  o.fidelity = volmem::replay::Fidelity::kAnalytic;
  if (!has_recorded_summaries(trace, state)) return;
  for (auto _ : state) benchmark::DoNotOptimize(volmem::replay::run_replay(trace, config, o).totals().cycles());
  state.SetItemsProcessed(int64_t(trace.frame_count()) * int64_t(state.iterations()));  // frames/s from wall time
}
// The paper's segmented sweep (paper-segments-128, S_z = 128) on the 512^3 paper scene recorded with that
// cut (--segment-summaries 128): 4 segments per slice, the largest FRAME_INFO summary a shipped preset
// reads (2,048 units per frame). Cached at $VOLMEM_BENCH_SEG_TRACE (default /tmp/volmem-bench-paper512-seg128.trace).
void BM_AnalyticReplaySegments(benchmark::State& state) {
  static const std::string path =
      recorded_once("VOLMEM_BENCH_SEG_TRACE", "/tmp/volmem-bench-paper512-seg128.trace", "shepp-logan:size=512",
                    "paper", 512, {128});
  volmem::TraceReader trace(path);
  const volmem::pb::MemoryConfig config = volmem::replay::load_memory_config(preset("paper-segments-128"), {});
  volmem::replay::ReplayOptions o;
  o.fidelity = volmem::replay::Fidelity::kAnalytic;
  if (!has_recorded_summaries(trace, state)) return;
  for (uint32_t f = 0; f < trace.frame_count(); ++f)
    if (trace.read_frame_info(f).segment_summaries_size() == 0) {
      state.SkipWithError((path + ": no recorded segment cut (record it with --segment-summaries 128)").c_str());
      return;
    }
  for (auto _ : state) benchmark::DoNotOptimize(volmem::replay::run_replay(trace, config, o).totals().cycles());
  state.SetItemsProcessed(int64_t(trace.frame_count()) * int64_t(state.iterations()));  // frames/s from wall time
}
BENCHMARK(BM_AnalyticEstimate)->Arg(0)->Arg(1)->ArgName("fly")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AnalyticReplay)->Arg(0)->Arg(1)->ArgName("fly")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AnalyticReplaySegments)->Unit(benchmark::kMillisecond)->UseRealTime();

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
