// Fidelity levels on small traces: the `timing` level's cycles (and every stall cause, hazards and
// traffic) equal `data`'s exactly — data mode runs the same timing model and only adds the voxel
// values — for every preset, including an undersized bank with hazards; every level reports its own
// speed and which effects it models and drops.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <map>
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

std::string file_bytes(const fs::path& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  if (!f) return {};
  std::string out;
  char buf[65536];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) out.append(buf, n);
  std::fclose(f);
  return out;
}

// Data mode takes its voxels from the run's copy of the volume, or, for a volume too large to copy,
// from sub-cubes read as the frame needs them (MODEL.md §10.3): the same image bytes either way,
// exact with the paper's memory and equally corrupted where undersized banks cause hazards (the
// wrong reads' values come from the sub-cube the slot held). With the copy, a work unit without wrong
// reads takes its values straight from it unless exact_data_values sends every sample through the
// post-cache model: the same bytes again.
TEST_F(FidelityLevels, DataImageIsTheSameWithAndWithoutTheVolumeCopy) {
  const std::string paper = (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string();
  const std::vector<std::vector<std::string>> cases = {
      {}, {"cache.bank_size_voxels=1024"}, {"post_cache.entries=3", "post_cache.replacement=FIFO", "cache.bank_size_voxels=1024"},
      {"post_cache.entries=0"}, {"post_cache.entries=0", "cache.bank_size_voxels=1024"}};  // the last: chunks with
                                                  // wrong reads between ones straight from the volume copy
  int n = 0;
  for (const std::string& trace : {orbit_, walk_}) {
    std::map<std::string, std::string> correct;  // the paper memory's images (first case)
    for (const auto& sets : cases) {
      const pb::MemoryConfig c = replay::load_memory_config(paper, sets);
      pb::ReplayReport rep[3];
      fs::path img[3];
      for (int copy = 0; copy < 3; ++copy) {  // no copy; the copy; the copy, every value through the model
        img[copy] = dir_ / ("copy" + std::to_string(copy) + "_" + std::to_string(n));
        TraceReader reader(trace);
        replay::ReplayOptions o;
        o.fidelity = replay::Fidelity::kData;
        o.threads = 1;
        o.image_dir = img[copy].string();
        o.volume_copy_voxels = copy ? uint64_t{1} << 27 : 0;
        o.exact_data_values = copy == 2;
        rep[copy] = replay::run_replay(reader, c, o);
      }
      const std::string what = trace + " " + (sets.empty() ? "paper" : sets[0]);
      EXPECT_EQ(rep[0].totals().hazards(), rep[1].totals().hazards()) << what;
      EXPECT_EQ(rep[0].image().differing_pixels(), rep[1].image().differing_pixels()) << what;
      EXPECT_EQ(rep[2].totals().hazards(), rep[1].totals().hazards()) << what;
      EXPECT_EQ(rep[2].image().differing_pixels(), rep[1].image().differing_pixels()) << what;
      if (rep[1].totals().hazards() == 0) { EXPECT_EQ(rep[1].image().differing_pixels(), 0u) << what; }
      const bool hazardous = rep[1].totals().hazards() > 0;
      if (sets.size() > 1 || (sets.size() == 1 && sets[0].find("bank_size") != std::string::npos)) {
        EXPECT_TRUE(hazardous) << what << ": undersized banks without hazards";
      }
      bool corrupted = false;
      for (int f = 0; f < rep[1].frames_size(); ++f) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%05u.exact", rep[1].frames(f).frame());
        const std::string a = file_bytes(img[0] / name), b = file_bytes(img[1] / name);
        ASSERT_FALSE(b.empty()) << what << " " << name;
        EXPECT_TRUE(a == b) << what << " " << name << ": the image differs without the volume copy";
        EXPECT_TRUE(file_bytes(img[2] / name) == b) << what << " " << name << ": values straight from the copy differ";
        if (sets.empty()) correct[name] = b;
        else corrupted |= b != correct[name];
      }
      if (hazardous) { EXPECT_TRUE(corrupted) << what << ": hazards must corrupt the image"; }
      ++n;
    }
  }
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
