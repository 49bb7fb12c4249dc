// Fidelity levels on small traces: the `timing` level's cycles (and every stall cause, hazards and
// traffic) equal `data`'s exactly — data mode runs the same timing model and only adds the voxel
// values — for every preset, including an undersized bank with hazards; every level reports its own
// speed and which effects it models and drops.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "replay.h"
#include "synthetic_scene.h"
#include "trace_io.h"

namespace volmem {
namespace {

namespace fs = std::filesystem;

class FidelityLevels : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = volmem::testing::process_temp_dir();
    const uint32_t dims[3] = {32, 32, 32};
    orbit_ = (dir_ / "orbit.vtr").string();
    walk_ = (dir_ / "walk.vtr").string();
    testscene::write_synthetic_trace(orbit_, "marschner-lobb:size=32", dims, 4,
                                     testscene::make_path(testscene::PathKind::kOrbit, true, 32, 2, 24));
    testscene::write_synthetic_trace(walk_, "marschner-lobb:size=32", dims, 4,
                                     testscene::make_path(testscene::PathKind::kWalkThrough, true, 32, 2, 24));
  }

  static std::vector<std::string> presets() {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory")) {
      if (e.path().extension() == ".pbtxt") out.push_back(e.path().string());
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  static pb::ReplayReport run(const std::string& trace, const pb::MemoryConfig& c, replay::Fidelity f) {
    TraceReader reader(trace);
    replay::ReplayOptions o;
    o.fidelity = f;
    o.threads = 1;
    return replay::run_replay(reader, c, o);
  }

  static inline fs::path dir_;
  static inline std::string orbit_, walk_;
};

void expect_same_timing(const pb::FrameStats& d, const pb::FrameStats& t) {
  EXPECT_EQ(d.cycles(), t.cycles());
  EXPECT_EQ(d.samples(), t.samples());
  EXPECT_EQ(d.stall_cycles().demand_miss(), t.stall_cycles().demand_miss());
  EXPECT_EQ(d.stall_cycles().bank_wait(), t.stall_cycles().bank_wait());
  EXPECT_EQ(d.stall_cycles().write_block(), t.stall_cycles().write_block());
  EXPECT_EQ(d.stall_cycles().bandwidth(), t.stall_cycles().bandwidth());
  EXPECT_EQ(d.stall_cycles().port_contention(), t.stall_cycles().port_contention());
  EXPECT_EQ(d.hazards(), t.hazards());
  EXPECT_EQ(d.main_cache_reads(), t.main_cache_reads());
  EXPECT_EQ(d.subcube_fills(), t.subcube_fills());
  EXPECT_EQ(d.rdram_bytes(), t.rdram_bytes());
}

TEST_F(FidelityLevels, TimingCyclesEqualDataForEveryPreset) {
  for (const std::string& preset : presets()) {
    for (const char* bank : {"", "cache.bank_size_voxels=1024"}) {  // preset size, and undersized
      std::vector<std::string> ov;
      if (*bank) ov.push_back(bank);
      pb::MemoryConfig c = replay::load_memory_config(preset, ov);
      for (const std::string& trace : {orbit_, walk_}) {
        SCOPED_TRACE(preset + " " + bank + " " + trace);
        pb::ReplayReport data = run(trace, c, replay::Fidelity::kData);
        pb::ReplayReport timing = run(trace, c, replay::Fidelity::kTiming);
        ASSERT_EQ(data.frames_size(), timing.frames_size());
        for (int f = 0; f < data.frames_size(); ++f) expect_same_timing(data.frames(f), timing.frames(f));
        expect_same_timing(data.totals(), timing.totals());
      }
    }
  }
}

TEST_F(FidelityLevels, UndersizedBanksHazardsAppearInEveryTimedLevel) {
  pb::MemoryConfig c = replay::load_memory_config(
      (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string(), {"cache.bank_size_voxels=1024"});
  pb::ReplayReport data = run(orbit_, c, replay::Fidelity::kData);
  pb::ReplayReport timing = run(orbit_, c, replay::Fidelity::kTiming);
  EXPECT_GT(timing.totals().hazards(), 0u);
  EXPECT_EQ(data.totals().hazards(), timing.totals().hazards());
}

TEST_F(FidelityLevels, EveryLevelReportsItsSpeedAndWhatItModels) {
  pb::MemoryConfig c = replay::load_memory_config(
      (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string(), {});
  for (replay::Fidelity f : {replay::Fidelity::kData, replay::Fidelity::kTiming, replay::Fidelity::kSubcube,
                             replay::Fidelity::kAnalytic}) {
    SCOPED_TRACE(replay::fidelity_name(f));
    pb::ReplayReport r = run(orbit_, c, f);
    EXPECT_EQ(r.fidelity(), replay::fidelity_name(f));
    EXPECT_GT(r.replay_speed().wall_seconds(), 0);
    EXPECT_GT(r.replay_speed().samples_per_second(), 0);
    EXPECT_GT(r.models_size(), 0);
    EXPECT_EQ(r.totals().samples(), run(orbit_, c, replay::Fidelity::kTiming).totals().samples());
    if (f != replay::Fidelity::kData && f != replay::Fidelity::kTiming) { EXPECT_GT(r.dropped_size(), 0); }
  }
}

}  // namespace
}  // namespace volmem
