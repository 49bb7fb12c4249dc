// The fast replay engine (replay::run_replay, timing level) against the reference simulator: on small
// volumes and short paths, per frame, cycles, every stall cause, hazards, main-cache reads, post-cache
// hits, sub-cube fills, RDRAM bytes and rotations must be equal — for every preset in configs/memory/
// (bank size scaled to the small volume so that rotations and hazards occur), an undersized case with
// hazards, P = 1, 2, 3, and segments.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "reference_sim.h"
#include "models.h"
#include "replay.h"
#include "synthetic_scene.h"
#include "trace_io.h"

namespace volmem {
namespace {

namespace fs = std::filesystem;

const uint32_t kEdge = 32;

using Scene = testscene::SceneCase;
const std::vector<Scene>& scenes() { return testscene::scene_cases(); }
const Scene& scene_of(testscene::PathKind kind) {
  for (const Scene& s : scenes())
    if (s.kind == kind) return s;
  throw std::logic_error("no scene of this kind");
}

// One trace per scene and sub-cube edge, written once per test binary run.
const std::string& trace_path(const Scene& scene, uint32_t subcube_edge = 4) {
  static std::map<std::string, std::string> paths;
  const std::string key = scene.name + "-n" + std::to_string(subcube_edge);
  auto it = paths.find(key);
  if (it != paths.end()) return it->second;
  const fs::path& dir = volmem::testing::process_temp_dir();
  std::string path = (dir / (key + ".vtr")).string();
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  testscene::write_synthetic_trace(path, "marschner-lobb:size=32", dims, subcube_edge,
                                   testscene::make_path(scene.kind, scene.perspective, kEdge, 2, 20));
  return paths[key] = path;
}

std::vector<std::string> presets() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory")) {
    if (e.path().extension() == ".pbtxt") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// What the compared cases exercised (summed over frames), so each test can show that the effects it
// is about actually occurred — equality of two zeros would prove nothing.
struct Exercised {
  uint64_t stalls[reference::kStallCauses] = {0, 0, 0, 0, 0};
  uint64_t hazards = 0, rotations = 0, fills = 0, hits = 0;
  void add(const reference::FrameResult& r) {
    for (int i = 0; i < reference::kStallCauses; ++i) stalls[i] += r.stalls[i];
    hazards += r.hazards;
    rotations += r.bank_rotations;
    fills += r.subcube_fills;
    hits += r.post_cache_hits;
  }
};

// Compares engine and reference on every frame of the scene's trace under config.
void expect_equal(const std::string& label, const Scene& scene, const pb::MemoryConfig& config,
                  Exercised* exercised = nullptr) {
  SCOPED_TRACE(label + " on " + scene.name);
  TraceReader reader(trace_path(scene, config.subcube_edge()));
  replay::ReplayOptions options;
  options.fidelity = replay::Fidelity::kTiming;
  options.threads = 1;
  options.generate_ahead = replay::ReplayOptions::Ahead::kOff;
  pb::ReplayReport report = replay::run_replay(reader, config, options);
  ASSERT_EQ(uint32_t(report.frames_size()), reader.frame_count());
  // The samples generated on a second thread (MODEL.md §10.2) give the same frames.
  options.generate_ahead = replay::ReplayOptions::Ahead::kOn;
  const pb::ReplayReport ahead = replay::run_replay(reader, config, options);
  ASSERT_EQ(ahead.frames_size(), report.frames_size());
  for (int f = 0; f < report.frames_size(); ++f)
    EXPECT_EQ(ahead.frames(f).SerializeAsString(), report.frames(f).SerializeAsString()) << "generator thread, frame " << f;
  reference::SimSetup setup;
  setup.dims[0] = setup.dims[1] = setup.dims[2] = kEdge;
  setup.bank_size_voxels = replay::effective_bank_size_voxels(config, setup.dims);
  // GEOMETRIC Need is the engine's scan conversion (MODEL §9.7), called per work unit; the
  // reference does everything else itself.
  replay::GridInfo grid;
  for (int a = 0; a < 3; ++a) {
    grid.dims[a] = kEdge;
    grid.grid[a] = (kEdge + config.subcube_edge() - 1) / config.subcube_edge();
  }
  grid.n = config.subcube_edge();
  const uint32_t segment_rows = config.segment_rows();
  setup.geometric_need = [grid, segment_rows](const FrameTrace& frame, const reference::WorkUnit& unit) {
    const uint32_t height = frame.info.geometry().grid_height();
    uint32_t v_begin = segment_rows ? unit.segment * segment_rows : 0;
    uint32_t v_end = segment_rows ? std::min(height, v_begin + segment_rows) : height;
    return replay::geometric_need(grid, frame.info.geometry(), unit.slice, v_begin, v_end);
  };
  for (uint32_t f = 0; f < reader.frame_count(); ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    FrameTrace frame = reader.read_frame(f, StreamSelection{true, true});
    reference::FrameResult ref = reference::simulate_frame(frame, config, setup);
    if (exercised) exercised->add(ref);
    const pb::FrameStats& got = report.frames(int(f));
    EXPECT_EQ(got.samples(), ref.samples);
    EXPECT_EQ(got.cycles(), ref.cycles);
    EXPECT_EQ(got.ideal_cycles(), ref.ideal_cycles);
    EXPECT_EQ(got.stall_cycles().demand_miss(), ref.stalls[reference::kDemandMiss]);
    EXPECT_EQ(got.stall_cycles().bank_wait(), ref.stalls[reference::kBankWait]);
    EXPECT_EQ(got.stall_cycles().write_block(), ref.stalls[reference::kWriteBlock]);
    EXPECT_EQ(got.stall_cycles().bandwidth(), ref.stalls[reference::kBandwidth]);
    EXPECT_EQ(got.stall_cycles().port_contention(), ref.stalls[reference::kPortContention]);
    EXPECT_EQ(got.hazards(), ref.hazards);
    EXPECT_EQ(got.main_cache_reads(), ref.main_cache_reads);
    EXPECT_EQ(got.post_cache_hits(), ref.post_cache_hits);
    EXPECT_EQ(got.subcube_fills(), ref.subcube_fills);
    EXPECT_EQ(got.rdram_bytes(), ref.rdram_bytes);
    EXPECT_EQ(got.bank_rotations(), ref.bank_rotations);
    EXPECT_EQ(got.subcubes_touched(), ref.subcubes_touched);
    EXPECT_EQ(got.max_unit_reads(), ref.max_unit_reads);
  }
}

// Bank sizes for the 32^3 volume (n = 4: 64 voxels per sub-cube). The N^2*4n bound (256 sub-cubes
// per bank) would hold half the volume and never rotate under pressure; these make generations turn
// over every few slices. "Correct" is checked hazard-free by the reference tests; "undersized" is not.
const char* kScaledBank = "cache.bank_size_voxels=6144";     // 96 sub-cubes
const char* kUndersizedBank = "cache.bank_size_voxels=1024"; // 16 sub-cubes

pb::MemoryConfig load(const std::string& preset, const std::vector<std::string>& overrides) {
  return replay::load_memory_config(preset, overrides);
}

TEST(ReferenceVsEngine, EveryPresetScaled) {
  auto list = presets();
  ASSERT_GE(list.size(), 9u);
  Exercised ex;
  for (const std::string& preset : list) {
    pb::MemoryConfig config = load(preset, {kScaledBank});
    for (const Scene& scene : scenes()) expect_equal(fs::path(preset).stem().string(), scene, config, &ex);
  }
  for (int i = 0; i < reference::kStallCauses; ++i) {
    EXPECT_GT(ex.stalls[i], 0u) << reference::stall_cause_name(i) << " never occurred over the presets";
  }
  EXPECT_GT(ex.rotations, 8u * 2 * 4);
  EXPECT_GT(ex.hits, 0u);
  EXPECT_EQ(ex.hazards, 0u) << "the scaled bank size is meant to be hazard-free";
}

TEST(ReferenceVsEngine, EveryPresetUndersizedWithHazards) {
  Exercised ex;
  for (const std::string& preset : presets()) {
    pb::MemoryConfig config = load(preset, {kUndersizedBank});
    for (const Scene& scene : scenes()) {
      expect_equal(fs::path(preset).stem().string() + " undersized", scene, config, &ex);
    }
  }
  EXPECT_GT(ex.hazards, 0u) << "the undersized case must actually produce hazards";
}

TEST(ReferenceVsEngine, PipelinesPortsAndSegments) {
  const std::string paper = (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string();
  for (const char* p : {"pipelines=1", "pipelines=2", "pipelines=3"}) {
    for (const char* ports : {"read_ports_per_unit=1", "read_ports_per_unit=2"}) {
      for (const char* seg : {"segment_rows=0", "segment_rows=6"}) {
        pb::MemoryConfig config = load(paper, {kScaledBank, p, ports, seg});
        Exercised ex;
        for (const Scene& scene : scenes()) {
          expect_equal(std::string(p) + " " + ports + " " + seg, scene, config, &ex);
        }
        if (std::string(p) == "pipelines=3" && std::string(ports) == "read_ports_per_unit=1") {
          EXPECT_GT(ex.stalls[reference::kPortContention], 0u);
        }
      }
    }
  }
}

TEST(ReferenceVsEngine, PostCacheSizesAndReplacement) {
  const std::string paper = (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string();
  for (const char* entries : {"post_cache.entries=0", "post_cache.entries=1", "post_cache.entries=4"}) {
    for (const char* repl : {"post_cache.replacement=LRU", "post_cache.replacement=FIFO"}) {
      pb::MemoryConfig config = load(paper, {kScaledBank, entries, repl, "pipelines=2"});
      expect_equal(std::string(entries) + " " + repl, scene_of(testscene::PathKind::kOrbit), config);
      expect_equal(std::string(entries) + " " + repl, scene_of(testscene::PathKind::kWalkThrough), config);
    }
  }
}

TEST(ReferenceVsEngine, DemandFetchAndBlocking) {
  const std::string paper = (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string();
  for (const char* mode : {"prefetch.mode=NONE", "prefetch.mode=ORACLE"}) {
    for (const char* blocking : {"cache.blocking=false", "cache.blocking=true"}) {
      for (const char* look : {"prefetch.lead=BANK_SPACE", "prefetch.lead=FIXED_UNITS prefetch.lookahead_slices=0",
                               "prefetch.lead=FIXED_UNITS prefetch.lookahead_slices=3",
                               "prefetch.miss_restart_ns=500 cache.sram_write_voxels_per_cycle=0.5"}) {
        std::vector<std::string> sets = {kScaledBank, mode, blocking};
        for (std::string rest = look; !rest.empty();) {
          const size_t sp = rest.find(' ');
          sets.push_back(rest.substr(0, sp));
          rest = sp == std::string::npos ? "" : rest.substr(sp + 1);
        }
        pb::MemoryConfig config = load(paper, sets);
        Exercised ex;
        for (const Scene& scene : scenes()) {
          expect_equal(std::string(mode) + " " + blocking + " " + look, scene, config, &ex);
        }
        if (std::string(mode) == "prefetch.mode=NONE") { EXPECT_GT(ex.stalls[reference::kDemandMiss], 0u); }
        if (std::string(mode) == "prefetch.mode=ORACLE" && std::string(blocking) == "cache.blocking=true") {
          EXPECT_GT(ex.stalls[reference::kWriteBlock], 0u);
        }
      }
    }
  }
}

// The timing engine derives sub-cube changes with shifts when n is a power of two and with a
// table otherwise (sample_generator.h, SampleGenerator::axis_bits): n = 6 takes the table path.
TEST(ReferenceVsEngine, SubcubeEdgeNotAPowerOfTwo) {
  const std::string paper = (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string();
  for (const char* bank : {"cache.bank_size_voxels=20736", "cache.bank_size_voxels=3456"}) {  // 96, 16 slots
    for (const char* entries : {"post_cache.entries=1", "post_cache.entries=3"}) {
      pb::MemoryConfig config = load(paper, {"subcube_edge=6", bank, entries});
      Exercised ex;
      for (const Scene& scene : scenes()) expect_equal(std::string("n=6 ") + bank + " " + entries, scene, config, &ex);
      EXPECT_GT(ex.rotations, 0u);
      EXPECT_GT(ex.hits, 0u);
      if (std::string(bank) == "cache.bank_size_voxels=3456") { EXPECT_GT(ex.hazards, 0u); }
    }
  }
}

}  // namespace
}  // namespace volmem
