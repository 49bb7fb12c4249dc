// Documented error bounds of the fast levels (MODEL.md §8): for every preset in configs/memory/ and
// every scene of the set (orbit, fly-through, walk-through; perspective and parallel), the `subcube`
// and `analytic` levels' total cycles stay within the bound of `timing`'s, and so does each stall
// cause (as a share of timing's cycles). A bound is exceeded -> the test fails and names the case.
// Set VOLMEM_FIDELITY_PRINT=1 to print every measured error (how the bounds were chosen).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "replay.h"
#include "synthetic_scene.h"
#include "trace_io.h"

namespace volmem {
namespace {

namespace fs = std::filesystem;

const uint32_t kEdge = 48;

using Scene = testscene::SceneCase;

// Bounds, in percent of timing's total cycles (MODEL.md §8.1 lists the same numbers and how they were
// measured). `cycles` bounds |level - timing| / timing of the total; `stall` bounds the same difference
// for each stall cause; `min_ratio` bounds level / timing from below.
struct Bound {
  double cycles, stall, min_ratio;
};

Bound bound_for(replay::Fidelity level, const pb::MemoryConfig& c) {
  if (level == replay::Fidelity::kSubcube) {
    // Post-cache reads and port contention are estimated per work unit (MODEL.md §8 S2-S3): measured
    // worst 2.97 % cycles and per cause with a prefetcher (walk-through on hbm2, port contention).
    // Demand fetch (no prefetcher) adds the first-touch approximation of the demand-miss groups:
    // measured worst 5.58 % cycles, 3.72 % demand_miss (walk-through).
    return c.prefetch().mode() == pb::PrefetchConfig::NONE ? Bound{6.5, 4.5, 0} : Bound{3.5, 3.5, 0};
  }
  // Analytic (from the FRAME_INFO summary, MODEL §8): measured worst 3.46 % cycles and per cause
  // (bandwidth, paper-segments-128 walk-through); blocking 2.68 % cycles, 1.8 % per cause.
  return Bound{5, 5, 0};
}

// The scene as tracegen records it: streams, FRAME_INFO summary and Need lists (format 1.2), so the
// subcube level runs on the recorded Need lists wherever it can (tests/fidelity/subcube_need_test.cpp
// holds the stream path to them).
std::string write_trace(const Scene& s, const fs::path& dir) {
  const std::string plain = (dir / (s.name + ".plain.vtr")).string(), path = (dir / (s.name + ".vtr")).string();
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  testscene::write_synthetic_trace(plain, "marschner-lobb:size=48", dims, 4,
                                   testscene::make_path(s.kind, s.perspective, kEdge, 2, 40));
  testscene::copy_as_recorded(plain, path);
  return path;
}

struct Errors {
  double cycles = 0;
  double stall[5] = {0, 0, 0, 0, 0};
};

Errors errors(const pb::FrameStats& level, const pb::FrameStats& timing) {
  Errors e;
  const double c = double(timing.cycles());
  e.cycles = std::fabs(double(level.cycles()) - c) / c * 100;
  const pb::StallCycles& a = level.stall_cycles();
  const pb::StallCycles& b = timing.stall_cycles();
  const uint64_t av[5] = {a.demand_miss(), a.bank_wait(), a.write_block(), a.bandwidth(), a.port_contention()};
  const uint64_t bv[5] = {b.demand_miss(), b.bank_wait(), b.write_block(), b.bandwidth(), b.port_contention()};
  for (int i = 0; i < 5; ++i) e.stall[i] = std::fabs(double(av[i]) - double(bv[i])) / c * 100;
  return e;
}

const char* const kCause[5] = {"demand_miss", "bank_wait", "write_block", "bandwidth", "port_contention"};

TEST(FidelityBounds, SubcubeAndAnalyticWithinDocumentedBoundsForEveryPresetAndScene) {
  volmem::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const bool print = std::getenv("VOLMEM_FIDELITY_PRINT") != nullptr;
  std::vector<std::string> presets;
  for (const auto& e : fs::directory_iterator(fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory")) {
    if (e.path().extension() == ".pbtxt") presets.push_back(e.path().string());
  }
  std::sort(presets.begin(), presets.end());
  ASSERT_FALSE(presets.empty());
  std::map<std::string, double> worst;
  for (const Scene& scene : testscene::scene_cases()) {
    TraceReader reader(write_trace(scene, dir));
    for (const std::string& preset : presets) {
      pb::MemoryConfig config = replay::load_memory_config(preset, {});
      replay::ReplayOptions o;
      o.threads = 1;
      o.fidelity = replay::Fidelity::kTiming;
      pb::ReplayReport timing = replay::run_replay(reader, config, o);
      for (replay::Fidelity level : {replay::Fidelity::kSubcube, replay::Fidelity::kAnalytic}) {
        const Bound bound = bound_for(level, config);
        o.fidelity = level;
        pb::ReplayReport r = replay::run_replay(reader, config, o);
        Errors e = errors(r.totals(), timing.totals());
        const std::string where = std::string(replay::fidelity_name(level)) + " " + fs::path(preset).stem().string() +
                                  " on " + scene.name;
        if (print) {
          std::printf("%-50s cycles %7.2f%%", where.c_str(), e.cycles);
          for (int i = 0; i < 5; ++i) std::printf("  %s %6.2f%%", kCause[i], e.stall[i]);
          std::printf("   (timing %llu, level %llu)\n", (unsigned long long)timing.totals().cycles(),
                      (unsigned long long)r.totals().cycles());
        }
        EXPECT_LE(e.cycles, bound.cycles) << where << ": cycles error above the documented bound";
        EXPECT_GE(double(r.totals().cycles()), bound.min_ratio * double(timing.totals().cycles())) << where;
        EXPECT_EQ(r.totals().samples(), timing.totals().samples()) << where;
        for (int i = 0; i < 5; ++i) EXPECT_LE(e.stall[i], bound.stall) << where << ": " << kCause[i] << " error";
        std::string key = replay::fidelity_name(level);
        worst[key] = std::max(worst[key], e.cycles);
      }
    }
  }
  if (print) {
    for (auto& [k, v] : worst) std::printf("worst %s cycles error %.2f%%\n", k.c_str(), v);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace volmem
