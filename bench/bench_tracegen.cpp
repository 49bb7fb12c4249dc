// tracegen benchmarks: record speed (samples/s) for 256^3 and 512^3 procedural volumes at 512x512 with 1
// and 2 threads; trace bytes per sample per stream after compression; decode speed (samples/s).
// Run: build/bin/bench_tracegen [--benchmark_filter=...]
// The issue's whole-recording scenes (BM_RecordScene: paper 512^3, a 1024x1024 perspective 512^3 frame,
// brainsmall's 8-frame orbit) take tens of seconds each and are registered only with
// VOLMEM_BENCH_SCENES=1 (brainsmall only where libvolpack1-dev's example is installed):
//   VOLMEM_BENCH_SCENES=1 build/bin/bench_tracegen --benchmark_filter=RecordScene
// items_per_second is samples per wall second of the whole `tracegen record` run (volume, render,
// trace file), the figure the issue's >= 5e7 target is stated in.
#include <benchmark/benchmark.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "bricked_volume.h"
#include "recorder.h"
#include "render_core.h"
#include "renderer.h"
#include "scene.h"
#include "trace_info.h"
#include "trace_io.h"

namespace vt = volmem::tracegen;

namespace {

// One orbit frame (30 deg azimuth, 20 deg elevation), parallel projection framing the volume: the
// rear-slice spacing stays <= 1 voxel without supersampling, so a 512^3 volume gives about the paper's
// 512x512x512-ish sample count.
vt::RecordRequest scene(uint32_t size, uint32_t threads) {
  vt::RecordRequest r;
  r.volume_spec = "marschner-lobb:size=" + std::to_string(size);
  r.path_spec = "orbit:frames=1,start=30,elevation=20,parallel=1,height=2";
  r.width = r.height = 512;
  r.threads = threads;
  r.quiet = true;
  return r;
}

struct Fixture {
  std::unique_ptr<volmem::VolumeSource> source;
  std::unique_ptr<vt::BrickedVolume> volume;
  volmem::pb::TraceHeader header;
  std::vector<volmem::pb::Camera> cameras;
};

Fixture& fixture(uint32_t size) {
  static std::map<uint32_t, std::unique_ptr<Fixture>> cache;
  auto& f = cache[size];
  if (!f) {
    f = std::make_unique<Fixture>();
    const vt::RecordRequest r = scene(size, 1);
    f->source = volmem::open_volume(r.volume_spec);
    f->header = vt::make_header(r, f->source->info());
    f->cameras = vt::resolve_cameras(f->header.path(), r.path_spec);
    f->volume = std::make_unique<vt::BrickedVolume>(*f->source, 4);
  }
  return *f;
}

// Process CPU seconds (all threads): under a loaded machine wall-clock rates mislead, so the benchmarks
// also report samples per CPU-second; on an idle 2-core machine, 2 threads reach about twice that per
// wall second.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

std::string temp_trace(const std::string& tag) {
  return (std::filesystem::temp_directory_path() / ("bench_tracegen_" + tag + "_" + std::to_string(getpid()) + ".trace")).string();
}

// Render only (the renderer and its access recording, no container).
void BM_Render(benchmark::State& state) {
  const uint32_t size = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  Fixture& f = fixture(size);
  vt::FrameRenderer renderer(*f.volume, f.header);
  vt::RenderOptions opt;
  opt.threads = threads;
  renderer.render(0, f.cameras[0], opt);  // warm: bricks built
  uint64_t samples = 0;
  const double cpu0 = cpu_seconds();
  for (auto _ : state) {
    vt::RenderedFrame rf = renderer.render(0, f.cameras[0], opt);
    samples += rf.trace.info.sample_count();
    benchmark::DoNotOptimize(rf.image.rgba.data());
  }
  state.counters["samples/s"] = benchmark::Counter(double(samples), benchmark::Counter::kIsRate);
  state.counters["samples/cpu-s"] = double(samples) / (cpu_seconds() - cpu0);
  state.counters["samples/frame"] = double(samples) / double(state.iterations());
}

// Access streams only (RenderOptions::shade = false, what `record --no-image` does): no voxel read, no
// shading; the streams are those of BM_Render.
void BM_RenderStreamsOnly(benchmark::State& state) {
  const uint32_t size = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  Fixture& f = fixture(size);
  vt::FrameRenderer renderer(*f.volume, f.header);
  vt::RenderOptions opt;
  opt.threads = threads;
  renderer.render(0, f.cameras[0], opt);
  opt.shade = false;
  uint64_t samples = 0;
  const double cpu0 = cpu_seconds();
  for (auto _ : state) {
    vt::RenderedFrame rf = renderer.render(0, f.cameras[0], opt);
    samples += rf.trace.info.sample_count();
    benchmark::DoNotOptimize(rf.trace.rows.data());
  }
  state.counters["samples/s"] = benchmark::Counter(double(samples), benchmark::Counter::kIsRate);
  state.counters["samples/cpu-s"] = double(samples) / (cpu_seconds() - cpu0);
}

// Render with the batch shader forced to one SIMD path (0 baseline, 1 AVX2, 2 AVX-512; skipped when the
// CPU lacks it). The images are bit-identical (tests/tracegen/simd_test.cpp); only the speed differs.
void BM_RenderSimdPath(benchmark::State& state) {
  const uint32_t size = uint32_t(state.range(0));
  const auto path = volmem::render::SimdPath(state.range(1));
  if (!volmem::render::simd_path_supported(path)) {
    state.SkipWithError("CPU lacks this SIMD path");
    return;
  }
  const volmem::render::SimdPath saved = volmem::render::simd_path();
  volmem::render::set_simd_path(path);
  Fixture& f = fixture(size);
  vt::FrameRenderer renderer(*f.volume, f.header);
  vt::RenderOptions opt;
  opt.threads = 1;
  renderer.render(0, f.cameras[0], opt);
  uint64_t samples = 0;
  const double cpu0 = cpu_seconds();
  for (auto _ : state) {
    vt::RenderedFrame rf = renderer.render(0, f.cameras[0], opt);
    samples += rf.trace.info.sample_count();
    benchmark::DoNotOptimize(rf.image.rgba.data());
  }
  state.counters["samples/s"] = benchmark::Counter(double(samples), benchmark::Counter::kIsRate);
  state.counters["samples/cpu-s"] = double(samples) / (cpu_seconds() - cpu0);
  state.SetLabel(volmem::render::simd_path_name(path));
  volmem::render::set_simd_path(saved);
}

// Full record: render, hash the streams, encode and compress through TraceWriter, finish the file.
void BM_Record(benchmark::State& state) {
  const uint32_t size = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  Fixture& f = fixture(size);
  vt::FrameRenderer renderer(*f.volume, f.header);
  vt::RenderOptions opt;
  opt.threads = threads;
  renderer.render(0, f.cameras[0], opt);
  const std::string path = temp_trace("record");
  uint64_t samples = 0;
  const double cpu0 = cpu_seconds();
  for (auto _ : state) {
    volmem::TraceWriter w(path, f.header);
    vt::RenderedFrame rf = renderer.render(0, f.cameras[0], opt);
    vt::fill_hashes(&rf.trace);
    w.add_frame(rf.trace, &rf.image);
    w.finish();
    samples += rf.trace.info.sample_count();
  }
  state.counters["samples/cpu-s"] = double(samples) / (cpu_seconds() - cpu0);
  // Bytes per sample per stream, from the file just written.
  volmem::TraceReader reader(path);
  const volmem::TraceSummary s = volmem::summarize_trace(reader);
  for (const auto& k : s.kinds)
    state.counters[std::string(volmem::chunk_kind_name(k.kind)) + " B/sample"] = k.stored_bytes_per_sample;
  std::filesystem::remove(path);
  state.counters["samples/s"] = benchmark::Counter(double(samples), benchmark::Counter::kIsRate);
}

// Decode: read the frame's voxel stream back and walk every sample position (for_each_sample).
void BM_Decode(benchmark::State& state) {
  const uint32_t size = uint32_t(state.range(0));
  Fixture& f = fixture(size);
  const std::string path = temp_trace("decode");
  {
    vt::FrameRenderer renderer(*f.volume, f.header);
    vt::RenderOptions opt;
    opt.threads = 2;
    volmem::TraceWriter w(path, f.header);
    vt::RenderedFrame rf = renderer.render(0, f.cameras[0], opt);
    vt::fill_hashes(&rf.trace);
    w.add_frame(rf.trace, &rf.image);
    w.finish();
  }
  volmem::TraceReader reader(path);
  uint64_t samples = 0;
  const bool walk = state.range(1) != 0;
  const double cpu0 = cpu_seconds();
  for (auto _ : state) {
    const volmem::FrameTrace t = reader.read_frame(0, volmem::StreamSelection{false, true});
    int64_t acc = 0;
    if (walk)
      for (const volmem::RowRecord& r : t.rows)
        volmem::for_each_sample(t, r, [&](uint32_t, int64_t x, int64_t y, int64_t z) { acc += x ^ y ^ z; });
    benchmark::DoNotOptimize(acc);
    samples += t.sample_count();
  }
  state.counters["samples/cpu-s"] = double(samples) / (cpu_seconds() - cpu0);
  std::filesystem::remove(path);
  state.counters["samples/s"] = benchmark::Counter(double(samples), benchmark::Counter::kIsRate);
}


// One whole recording as `tracegen record` runs it (run_recording: volume, bricks, frames, trace file).
struct IssueScene {
  const char* name;
  const char* volume;
  const char* path;
  uint32_t width, height;  // 0: the paper framing's own N x N
};
constexpr IssueScene kIssueScenes[] = {
    {"paper512", "shepp-logan:size=512", "paper", 0, 0},
    {"persp512_1024", "shepp-logan:size=512", "orbit:frames=1", 1024, 1024},
    {"brainsmall", "file:/usr/share/doc/libvolpack1-dev/examples/brainsmall.den", "orbit:frames=8", 256, 256},
};

void BM_RecordScene(benchmark::State& state, const IssueScene& scene, uint32_t threads) {
  vt::RecordRequest r;
  r.volume_spec = scene.volume;
  r.path_spec = scene.path;
  if (scene.width) {
    r.width = scene.width;
    r.height = scene.height;
  } else {
    r.image_from_framing = true;
  }
  r.threads = threads;
  r.quiet = true;
  r.out = temp_trace(std::string("scene_") + scene.name);
  uint64_t samples = 0, frames = 0;
  const double cpu0 = cpu_seconds();
  for (auto _ : state) {
    const vt::RecordSummary sum = vt::run_recording(r);
    samples += sum.samples;
    frames += sum.frames;
  }
  std::filesystem::remove(r.out);
  state.SetItemsProcessed(int64_t(samples));
  state.counters["samples/cpu-s"] = double(samples) / (cpu_seconds() - cpu0);
  state.counters["frames"] = double(frames) / double(state.iterations());
}

void register_issue_scenes() {
  const char* env = getenv("VOLMEM_BENCH_SCENES");
  if (!env || std::string(env) != "1") return;
  for (const IssueScene& scene : kIssueScenes) {
    const std::string volume = scene.volume;
    if (volume.rfind("file:", 0) == 0 && !std::filesystem::exists(volume.substr(5))) continue;
    for (uint32_t threads : {1u, 2u})
      benchmark::RegisterBenchmark(("BM_RecordScene/" + std::string(scene.name) + "/threads:" + std::to_string(threads)).c_str(),
                                   [&scene, threads](benchmark::State& st) { BM_RecordScene(st, scene, threads); })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime()
          ->Iterations(1);
  }
}

}  // namespace

BENCHMARK(BM_Render)->ArgsProduct({{256, 512}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_RenderStreamsOnly)->ArgsProduct({{256, 512}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_RenderSimdPath)->ArgsProduct({{256}, {0, 1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_Record)->ArgsProduct({{256, 512}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
// second argument: 0 = decode the stream only, 1 = decode and walk every sample position
BENCHMARK(BM_Decode)->ArgsProduct({{256, 512}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
int main(int argc, char** argv) {
  register_issue_scenes();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
