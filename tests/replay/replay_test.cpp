// Replay engine tests: every preset loads; config errors name file, line and field; DESIGN §4
// invariants; hazards for an undersized bank (and a damaged image in data mode, an identical one
// with a correct bank); determinism across thread counts; mismatched traces are refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>

#include <google/protobuf/util/message_differencer.h>

#include "stall_causes.h"
#include "temp_dir.h"
#include "models.h"
#include "recorder.h"
#include "replay.h"
#include "status.h"
#include "trace_builder.h"
#include "trace_io.h"
#include "volume.h"

namespace volmem {
namespace {

namespace fs = std::filesystem;
using replay::Fidelity;

const fs::path& temp_dir() { return volmem::testing::process_temp_dir(); }

std::string preset(const std::string& name) {
  return (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / (name + ".pbtxt")).string();
}

std::vector<std::string> preset_names() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory"))
    if (e.path().extension() == ".pbtxt") out.push_back(e.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

// A small recorded scene, made once per test binary: Shepp-Logan 48^3, 2-frame orbit, 96x96.
const std::string& small_trace() {
  static const std::string path = [] {
    tracegen::RecordRequest req;
    req.volume_spec = "shepp-logan:size=48";
    req.path_spec = "orbit:frames=2";
    req.width = req.height = 96;
    req.out = (temp_dir() / "small.trace").string();
    req.quiet = true;
    tracegen::run_recording(req);
    return req.out;
  }();
  return path;
}

pb::ReplayReport run(const std::string& cfg, std::vector<std::string> sets = {},
                     Fidelity f = Fidelity::kTiming, unsigned threads = 1, const std::string& trace = small_trace()) {
  TraceReader reader(trace);
  replay::ReplayOptions o;
  o.fidelity = f;
  o.threads = threads;
  return replay::run_replay(reader, replay::load_memory_config(preset(cfg), sets), o);
}

uint64_t stall_sum(const pb::FrameStats& s) {
  const pb::StallCycles& c = s.stall_cycles();
  return c.demand_miss() + c.bank_wait() + c.write_block() + c.bandwidth() + c.port_contention();
}

void write_file(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ReplayConfig, EveryPresetLoadsAndValidates) {
  const std::vector<std::string> names = preset_names();
  for (const char* must : {"paper", "paper-no-prefetch", "paper-blocking", "paper-no-postcache", "paper-1-pipeline",
                           "paper-segments-128", "conventional-dram", "ddr4-3200", "hbm2"})
    EXPECT_NE(std::find(names.begin(), names.end(), must), names.end()) << must;
  for (const std::string& n : names) {
    pb::MemoryConfig c = replay::load_memory_config(preset(n), {});
    EXPECT_EQ(c.name(), n) << "preset name field should match its file";
    EXPECT_EQ(c.unit_count(), 8u);
  }
  const pb::MemoryConfig paper = replay::load_memory_config(preset("paper"), {});
  EXPECT_EQ(paper.pipelines(), 2u);
  EXPECT_EQ(paper.cache().banks(), 3u);
  EXPECT_EQ(paper.subcube_edge(), 4u);
  EXPECT_EQ(paper.prefetch().mode(), pb::PrefetchConfig::GEOMETRIC);
  // the paper's bound for a 512^3 volume, n = 4: N^2 * 4n voxels per bank
  const uint32_t d512[3] = {512, 512, 512};
  EXPECT_EQ(replay::effective_bank_size_voxels(paper, d512), 512ull * 512 * 16);
  const uint32_t d128[3] = {128, 128, 128};
  EXPECT_EQ(replay::effective_bank_size_voxels(paper, d128), 128ull * 128 * 16);
  const pb::MemoryConfig seg = replay::load_memory_config(preset("paper-segments-128"), {});
  EXPECT_EQ(replay::effective_bank_size_voxels(seg, d512), 3ull * 4 * 512 * 128);
  // A segment at least as tall as the tallest slice is the slice (MODEL.md §4): the slice rule, however
  // tall the segment; one row shorter it is a segment; an unknown slice height keeps the segment rule.
  EXPECT_EQ(replay::effective_bank_size_voxels(seg, d128, 128), 128ull * 128 * 16);
  EXPECT_EQ(replay::effective_bank_size_voxels(seg, d128, 129), 3ull * 4 * 128 * 128);
  EXPECT_EQ(replay::effective_bank_size_voxels(seg, d128, 0), 3ull * 4 * 128 * 128);
  pb::MemoryConfig tall = seg;
  tall.set_segment_rows(100000);
  EXPECT_EQ(replay::effective_bank_size_voxels(tall, d128, 128), 128ull * 128 * 16);
  EXPECT_EQ(replay::sram_cost(tall, d128, 128).bank_voxels_total(), 128ull * 128 * 16);
  EXPECT_EQ(replay::effective_segment_rows(128, 128), 0u);
  EXPECT_EQ(replay::effective_segment_rows(127, 128), 127u);
  EXPECT_EQ(replay::effective_segment_rows(128, 0), 128u);
}

TEST(ReplayConfig, ErrorsNameFileLineAndField) {
  const fs::path bad = temp_dir() / "bad.pbtxt";
  write_file(bad, "clock_mhz: 200\ncache {\n  bankz: 3\n}\n");
  std::string e = error_of([&] { replay::load_memory_config(bad.string(), {}); });
  EXPECT_NE(e.find("bad.pbtxt"), std::string::npos) << e;
  EXPECT_NE(e.find("line 3"), std::string::npos) << e;
  EXPECT_NE(e.find("bankz"), std::string::npos) << e;

  write_file(bad, "clock_mhz: fast\n");
  e = error_of([&] { replay::load_memory_config(bad.string(), {}); });
  EXPECT_NE(e.find("line 1"), std::string::npos) << e;

  write_file(bad, "cache { banks: 1 }\n");
  e = error_of([&] { replay::load_memory_config(bad.string(), {}); });
  EXPECT_NE(e.find("bad.pbtxt"), std::string::npos) << e;
  EXPECT_NE(e.find("cache.banks"), std::string::npos) << e;

  for (const char* s : {"subcube_edge=3", "unit_count=4", "clock_mhz=0", "pipelines=0", "read_ports_per_unit=0",
                        "rdram.sustained_bandwidth_mbs=0", "cache.bank_size_voxels=10"}) {
    e = error_of([&] { replay::load_memory_config(preset("paper"), {s}); });
    const std::string field = std::string(s).substr(0, std::string(s).find('='));
    EXPECT_NE(e.find(field), std::string::npos) << s << ": " << e;
  }
  e = error_of([&] { replay::load_memory_config(preset("paper"), {"cache.nosuch=1"}); });
  EXPECT_NE(e.find("nosuch"), std::string::npos) << e;
  // a valid override takes effect
  EXPECT_EQ(replay::load_memory_config(preset("paper"), {"pipelines=3"}).pipelines(), 3u);
}

TEST(ReplayConfig, SramCostFollowsTheFormula) {
  pb::MemoryConfig c = replay::load_memory_config(preset("paper"), {"cache.bank_size_voxels=4194304"});
  const uint32_t d[3] = {512, 512, 512};
  const pb::SramCost s = replay::sram_cost(c, d);
  EXPECT_EQ(s.cache_bits(), 3ull * 4194304 * 16);
  EXPECT_EQ(s.mapper_entries(), 128ull * 128 * 128);
  // bank id (2 bits for 3 banks) + slot (16 bits for 65536 slots) + valid
  EXPECT_EQ(s.mapper_entry_bits(), 2u + 16u + 1u);
  EXPECT_EQ(s.total_bits(), s.cache_bits() + s.mapper_bits());
  EXPECT_EQ(s.bank_voxels_per_unit() * 8, s.bank_voxels_total());
}

TEST(ReplayInvariants, EveryPresetHoldsThem) {
  for (const std::string& n : preset_names()) {
    const pb::ReplayReport r = run(n);
    const pb::MemoryConfig c = replay::load_memory_config(preset(n), {});
    ASSERT_EQ(r.frames_size(), 2) << n;
    for (const pb::FrameStats& f : r.frames()) {
      EXPECT_GT(f.samples(), 0u) << n;
      EXPECT_LE(stall_sum(f), f.cycles()) << n;
      EXPECT_GE(f.cycles(), f.ideal_cycles()) << n;
      EXPECT_EQ(f.ideal_cycles() >= (f.samples() + c.pipelines() - 1) / c.pipelines(), true) << n;
      // one read per unit per cycle per port
      EXPECT_GE(f.cycles() * c.read_ports_per_unit(), f.max_unit_reads()) << n;
      // every sub-cube read was filled at least once
      EXPECT_GE(f.subcube_fills(), f.subcubes_touched()) << n;
      EXPECT_EQ(f.main_cache_reads() + f.post_cache_hits(), 8 * f.samples()) << n;
      EXPECT_EQ(f.rdram_bytes(), f.subcube_fills() * 8 * 32u * (n == "ddr4-3200" ? 2 : 1)) << n;
      EXPECT_EQ(f.hazards(), 0u) << n << ": correctly sized presets are hazard-free";
      if (c.pipelines() == 1) {
        EXPECT_EQ(f.cycles(), f.samples() + stall_sum(f)) << n;
      }
    }
    EXPECT_GT(r.totals().fps(), 0) << n;
    EXPECT_EQ(r.totals().samples(), r.frames(0).samples() + r.frames(1).samples());
  }
}

TEST(ReplayInvariants, NothingAbleToStallGivesIdealCycles) {
  // Oracle prefetch with the whole volume in one bank, ports for every pipeline, instant memory: the
  // only stall left is the unavoidable wait for the very first fills at time 0.
  for (uint32_t P : {1u, 2u, 3u}) {
    const pb::ReplayReport r =
        run("paper", {"pipelines=" + std::to_string(P), "read_ports_per_unit=" + std::to_string(P),
                      "prefetch.mode=ORACLE", "cache.bank_size_voxels=1000000", "rdram.request_latency_ns=0",
                      "rdram.sram_write_ns=0", "rdram.peak_bandwidth_mbs=1e9", "rdram.sustained_bandwidth_mbs=1e9",
                      "rdram.outstanding_requests=64"});
    for (const pb::FrameStats& f : r.frames()) {
      EXPECT_EQ(f.stall_cycles().port_contention(), 0u);
      EXPECT_EQ(f.stall_cycles().demand_miss(), 0u);
      EXPECT_EQ(f.stall_cycles().write_block(), 0u);
      EXPECT_EQ(f.cycles(), f.ideal_cycles() + stall_sum(f));
      EXPECT_LT(stall_sum(f) * 20, f.cycles()) << "only the fills issued at time 0 can be waited for";
      EXPECT_EQ(f.stall_cycles().bandwidth() + f.stall_cycles().bank_wait(), stall_sum(f));
    }
  }
}

TEST(ReplayInvariants, MechanismsMoveTheNumbersTheRightWay) {
  const double paper = run("paper").totals().fps();
  EXPECT_GT(paper, run("paper-no-prefetch").totals().fps());
  EXPECT_GT(paper, run("paper-blocking").totals().fps());
  EXPECT_GT(paper, run("paper-1-pipeline").totals().fps());
  EXPECT_GT(run("paper-no-postcache").totals().main_cache_reads(), run("paper").totals().main_cache_reads());
  EXPECT_GT(run("paper-no-prefetch").totals().stall_cycles().demand_miss(), 0u);
  EXPECT_GT(run("paper-blocking").totals().stall_cycles().write_block(), 0u);
  EXPECT_EQ(run("paper").totals().stall_cycles().demand_miss(), 0u) << "geometric prefetch covers every need";
  EXPECT_GT(run("paper-no-postcache").totals().stall_cycles().port_contention(),
            run("paper").totals().stall_cycles().port_contention());
}

TEST(ReplayHazards, UndersizedBanksAreDetected) {
  const pb::ReplayReport r = run("paper", {"cache.bank_size_percent_of_bound=12"});
  EXPECT_GT(r.totals().hazards(), 0u);
  ASSERT_GT(r.hazard_log_size(), 0);
  EXPECT_LE(r.hazard_log_size(), 16);
  EXPECT_NE(r.hazard_log(0).found(), r.hazard_log(0).subcube());
  // the same with oracle prefetch and the sub-cube level
  EXPECT_GT(run("paper", {"cache.bank_size_percent_of_bound=12", "prefetch.mode=ORACLE"}).totals().hazards(), 0u);
  EXPECT_GT(run("paper", {"cache.bank_size_percent_of_bound=12"}, Fidelity::kSubcube).totals().hazards(), 0u);
}

TEST(ReplayData, ImageIdenticalWhenCorrectDamagedWhenUndersized) {
  const pb::ReplayReport good = run("paper", {}, Fidelity::kData);
  ASSERT_TRUE(good.has_image());
  EXPECT_EQ(good.image().differing_pixels(), 0u);
  EXPECT_GT(good.image().pixels(), 0u);
  EXPECT_EQ(good.image().frames_size(), 2);
  const pb::ReplayReport timing = run("paper");
  EXPECT_EQ(good.totals().cycles(), timing.totals().cycles()) << "data and timing levels share the timing";
  const pb::ReplayReport bad = run("paper", {"cache.bank_size_percent_of_bound=12"}, Fidelity::kData);
  EXPECT_GT(bad.totals().hazards(), 0u);
  EXPECT_GT(bad.image().differing_pixels(), 0u) << "a hazard must really corrupt the image";
  ASSERT_TRUE(bad.image().has_psnr_db()) << "differing images have a finite PSNR";
  EXPECT_LT(bad.image().psnr_db(), 200);
  EXPECT_FALSE(bad.image().identical());
  EXPECT_TRUE(good.image().identical());
  EXPECT_FALSE(good.image().has_psnr_db()) << "identical images: psnr_db absent (infinite)";
  EXPECT_EQ(bad.hazards_not_logged(), bad.totals().hazards() - uint64_t(bad.hazard_log_size()));  // post-cache variants deliver the same data
  for (const char* pc : {"post_cache.entries=0", "post_cache.entries=4", "post_cache.replacement=FIFO"}) {
    std::vector<std::string> sets = {pc};
    if (std::string(pc).find("FIFO") != std::string::npos) sets.push_back("post_cache.entries=3");
    EXPECT_EQ(run("paper", sets, Fidelity::kData).image().differing_pixels(), 0u) << pc;
  }
}

TEST(ReplayDeterminism, SameReportForAnyThreadCountAndMapper) {
  pb::ReplayReport a = run("paper", {}, Fidelity::kTiming, 1);
  pb::ReplayReport b = run("paper", {}, Fidelity::kTiming, 2);
  pb::ReplayReport c = run("paper", {"cache.mapper=SPARSE"}, Fidelity::kTiming, 2);
  for (pb::ReplayReport* r : {&a, &b, &c}) {
    r->clear_replay_speed();
    r->clear_config();
    r->clear_sram();
    r->clear_models();
  }
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(a, b));
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(a, c)) << "sparse and dense mappers agree";
}

TEST(ReplayFrames, RangeGivesTheSameFrameNumbers) {
  const pb::ReplayReport all = run("paper");
  TraceReader reader(small_trace());
  replay::ReplayOptions o;
  o.frames = {1, 2};
  const pb::ReplayReport one = replay::run_replay(reader, replay::load_memory_config(preset("paper"), {}), o);
  ASSERT_EQ(one.frames_size(), 1);
  EXPECT_EQ(one.frames(0).frame(), 1u);
  EXPECT_EQ(one.frames(0).cycles(), all.frames(1).cycles());
}

TEST(ReplaySubcube, LevelRunsWithoutVoxelsAndReportsWhatItDrops) {
  const pb::ReplayReport r = run("paper", {}, Fidelity::kSubcube);
  EXPECT_EQ(r.fidelity(), "subcube");
  // post-cache hits are estimated (MODEL.md §8 S2), close to the voxel level's exact count
  const pb::ReplayReport t = run("paper");
  EXPECT_EQ(r.totals().main_cache_reads() + r.totals().post_cache_hits(), 8 * r.totals().samples());
  EXPECT_GT(r.totals().post_cache_hits(), 0u);
  EXPECT_NEAR(double(r.totals().main_cache_reads()), double(t.totals().main_cache_reads()),
              0.05 * double(t.totals().main_cache_reads()));
  // without post-caches every sample reads all 8 units
  const pb::ReplayReport none = run("paper", {"post_cache.entries=0"}, Fidelity::kSubcube);
  EXPECT_EQ(none.totals().main_cache_reads(), 8 * none.totals().samples());
  EXPECT_EQ(none.totals().post_cache_hits(), 0u);
  EXPECT_GT(r.dropped_size(), 0);
  EXPECT_EQ(r.totals().samples(), run("paper").totals().samples());
  EXPECT_EQ(r.totals().hazards(), 0u);
}

TEST(ReplayTraceChecks, MismatchedSubcubeEdgeAndVolumeAreRefused) {
  std::string e = error_of([] { run("paper", {"subcube_edge=8"}); });
  EXPECT_NE(e.find("sub-cube edge"), std::string::npos) << e;
  TraceReader reader(small_trace());
  std::unique_ptr<VolumeSource> other = open_volume("shepp-logan:size=40");
  replay::ReplayOptions o;
  o.fidelity = Fidelity::kData;
  o.volume = other.get();
  e = error_of([&] { replay::run_replay(reader, replay::load_memory_config(preset("paper"), {}), o); });
  EXPECT_NE(e.find("40x40x40"), std::string::npos) << e;
}

TEST(ReplayTraceChecks, HashMismatchIsRefused) {
  // A hand-built frame whose recorded voxel-stream hash is wrong.
  const uint32_t dims[3] = {16, 16, 16};
  FrameBuilder fb(0, dims, 4);
  for (uint32_t v = 0; v < 4; ++v)
    for (uint32_t c = 0; c < 8; ++c)
      fb.add_sample(0, v, c, int64_t(c + 2) * kFixedOne, int64_t(v + 3) * kFixedOne, 5 * kFixedOne);
  FrameTrace f = fb.finish();
  f.info.set_voxel_hash(f.info.voxel_hash() ^ 1);
  pb::TraceHeader h;
  h.mutable_volume()->set_spec("spheres:size=16");
  h.mutable_volume()->set_dim_x(16);
  h.mutable_volume()->set_dim_y(16);
  h.mutable_volume()->set_dim_z(16);
  h.mutable_renderer()->set_subcube_edge(4);
  h.set_frame_count(1);
  h.add_levels("subcube");
  h.add_levels("voxel");
  const std::string path = (temp_dir() / "badhash.trace").string();
  // Refused wherever it is first noticed: by the writer, or by replay's decode of the frame.
  const std::string e = error_of([&] {
    {
      TraceWriter w(path, h);
      w.add_frame(f, nullptr);
      w.finish();
    }
    TraceReader reader(path);
    replay::ReplayOptions o;
    o.fidelity = Fidelity::kTiming;
    replay::run_replay(reader, replay::load_memory_config(preset("paper"), {"prefetch.mode=ORACLE"}), o);
  });
  EXPECT_NE(e.find("hash"), std::string::npos) << e;
}

TEST(ReplayModels, OnlyEnabledModelsAreChosen) {
  replay::GridInfo g;
  g.n = 4;
  g.grid[0] = g.grid[1] = g.grid[2] = 16;
  auto names = [&](const pb::MemoryConfig& c, bool reads_voxels = true) {
    std::string s;
    for (const replay::ModelRow* m : replay::choose_models(c, g, reads_voxels).rows) s += std::string(m->name) + ",";
    return s;
  };
  EXPECT_EQ(names(replay::load_memory_config(preset("paper"), {})), "fixed,dense,geometric,lru,");
  EXPECT_EQ(names(replay::load_memory_config(preset("paper"), {}), false), "fixed,dense,geometric,")
      << "the sub-cube level has no post-caches";
  EXPECT_EQ(names(replay::load_memory_config(preset("paper-no-prefetch"), {"post_cache.entries=0"})), "fixed,dense,");
  EXPECT_EQ(names(replay::load_memory_config(preset("ddr4-3200"), {"cache.mapper=SPARSE"})), "rowbuffer,sparse,geometric,lru,");
  EXPECT_EQ(names(replay::load_memory_config(preset("paper"), {"prefetch.mode=ORACLE", "post_cache.replacement=FIFO"})),
            "fixed,dense,oracle,fifo,");
  g.grid[0] = g.grid[1] = g.grid[2] = 512;  // 2^27 sub-cubes: AUTO picks the sparse table
  EXPECT_EQ(names(replay::load_memory_config(preset("paper"), {})), "fixed,sparse,geometric,lru,");
}

TEST(ReplayModels, EveryRowBuildsItsKind) {
  for (const replay::ModelRow& m : replay::model_registry()) {
    SCOPED_TRACE(m.name);
    EXPECT_NE(m.chosen, nullptr);
    EXPECT_EQ(m.make_rdram != nullptr, m.kind == replay::ModelKind::kRdram);
    EXPECT_EQ(m.make_prefetcher != nullptr, m.kind == replay::ModelKind::kPrefetcher);
    if (m.kind == replay::ModelKind::kPostCache) { EXPECT_NE(m.post_cache, replay::PostCacheKind::kNone); }
  }
}

TEST(ReplayGeometric, NeedCoversEveryTouchedSubcube) {
  TraceReader reader(small_trace());
  const pb::TraceHeader& h = reader.header();
  replay::GridInfo g;
  g.n = 4;
  g.dims[0] = h.volume().dim_x();
  g.dims[1] = h.volume().dim_y();
  g.dims[2] = h.volume().dim_z();
  for (int a = 0; a < 3; ++a) g.grid[a] = (g.dims[a] + 3) / 4;
  for (uint32_t fi = 0; fi < reader.frame_count(); ++fi) {
    const FrameTrace f = reader.read_frame(fi, StreamSelection{true, false});
    std::map<uint32_t, std::vector<uint64_t>> per_slice;
    for (const RowRecord& r : f.rows)
      for (uint32_t t = r.touch_begin; t < r.touch_begin + r.touch_count; ++t) per_slice[r.slice].push_back(f.touches[t].id);
    uint64_t need_total = 0, touched_total = 0;
    for (auto& [slice, ids] : per_slice) {
      std::vector<uint64_t> need =
          replay::geometric_need(g, f.info.geometry(), slice, 0, f.info.geometry().grid_height());
      std::sort(need.begin(), need.end());
      EXPECT_TRUE(std::adjacent_find(need.begin(), need.end()) == need.end()) << "no repeats";
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      for (uint64_t id : ids) EXPECT_TRUE(std::binary_search(need.begin(), need.end(), id)) << "slice " << slice;
      need_total += need.size();
      touched_total += ids.size();
    }
    EXPECT_LT(need_total, 3 * touched_total) << "the scan conversion should stay close to the real need";
  }
}

// geometric_need() scans only the sub-cube columns near the work unit's rectangle; it must give
// exactly the list of the scan over the whole column grid, for cameras outside and inside the volume,
// axis-aligned and grazing, perspective and parallel, whole slices and segments.
TEST(ReplayGeometric, RestrictedScanEqualsTheWholeGridScan) {
  replay::GridInfo g;
  g.n = 4;
  g.dims[0] = 40, g.dims[1] = 36, g.dims[2] = 44;
  for (int a = 0; a < 3; ++a) g.grid[a] = (g.dims[a] + g.n - 1) / g.n;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  auto normalise = [](double* v) {
    const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; ++i) v[i] /= l;
  };
  uint64_t compared = 0, cut = 0, restricted_total = 0;
  for (int cam = 0; cam < 60; ++cam) {
    double dir[3], up[3] = {0, 0, 1};
    if (cam < 6) {  // axis-aligned views
      for (double& x : dir) x = 0;
      dir[cam % 3] = cam < 3 ? 1 : -1;
      if (cam % 3 == 2) up[0] = 1, up[2] = 0;
    } else if (cam < 12) {  // grazing: nearly along a body diagonal or an edge
      dir[0] = 1, dir[1] = 1, dir[2] = cam % 2 ? 1 : 1e-3;
    } else {
      for (double& x : dir) x = unit(rng);
    }
    normalise(dir);
    double u[3] = {dir[1] * up[2] - dir[2] * up[1], dir[2] * up[0] - dir[0] * up[2], dir[0] * up[1] - dir[1] * up[0]};
    normalise(u);
    double v[3] = {u[1] * dir[2] - u[2] * dir[1], u[2] * dir[0] - u[0] * dir[2], u[0] * dir[1] - u[1] * dir[0]};
    normalise(v);
    const bool inside = cam % 3 == 1;
    const double centre[3] = {20, 18, 22}, radius = inside ? 5 : 70;
    pb::SliceGeometry geo;
    for (int i = 0; i < 3; ++i) {
      geo.add_eye(centre[i] - radius * dir[i]);
      geo.add_view_dir(dir[i]);
      geo.add_u_axis(u[i]);
      geo.add_v_axis(v[i]);
    }
    geo.set_grid_width(48 + cam % 5);
    geo.set_grid_height(40 + cam % 7);
    geo.set_perspective(cam % 2 == 0);
    geo.set_tan_half_fov(0.2 + 0.02 * (cam % 20));
    geo.set_parallel_half_width(15 + cam % 11);
    geo.set_first_slice_depth(inside ? 0.5 : radius - 35);
    geo.set_slice_spacing(1);
    // the prefetcher itself: in parallel projection it orders each list through the frame's rank
    // order of all sub-cubes (RankOrder) instead of the keyed scan's per-list sort
    const std::unique_ptr<replay::IPrefetcher> prefetcher = replay::make_prefetch_geometric(g, geo);
    const FrameTrace no_frame;
    for (uint32_t slice = 0; slice < 70; slice += 3) {
      for (uint32_t seg : {0u, 8u}) {
        const uint32_t H = geo.grid_height();
        for (uint32_t v0 = 0; v0 < H; v0 += seg ? seg : H) {
          const uint32_t v1 = seg ? std::min(H, v0 + seg) : H;
          const std::vector<uint64_t> fast = replay::geometric_need(g, geo, slice, v0, v1);
          const std::vector<uint64_t> whole = replay::geometric_need_whole_grid(g, geo, slice, v0, v1);
          ASSERT_EQ(fast, whole) << "camera " << cam << " slice " << slice << " rows " << v0 << ".." << v1;
          replay::WorkUnit unit;
          unit.slice = slice, unit.v_begin = v0, unit.v_end = v1;
          std::vector<uint64_t> listed{12345};  // need() appends
          prefetcher->need(no_frame, unit, &listed);
          ASSERT_EQ(listed.front(), 12345u);
          listed.erase(listed.begin());
          ASSERT_EQ(listed, whole) << "prefetcher, camera " << cam << " slice " << slice << " rows " << v0 << ".." << v1;
          ++compared;
          restricted_total += fast.size();
          cut += fast.empty();
        }
      }
    }
  }
  EXPECT_GT(compared, 1000u);
  EXPECT_GT(restricted_total, 10000u) << "the cameras must actually see the volume";
  EXPECT_GT(cut, 0u) << "some work units lie outside the volume";
}

// A geometry looking at the centre of a volume of dims from `distance` voxels away along dir, its
// field of view just covering the volume's bounding sphere.
pb::SliceGeometry looking_at(const uint32_t dims[3], const double dir_in[3], double distance, uint32_t grid_edge) {
  double dir[3] = {dir_in[0], dir_in[1], dir_in[2]}, up[3] = {0, 0, 1};
  auto normalise = [](double* v) {
    const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; ++i) v[i] /= l;
  };
  normalise(dir);
  double u[3] = {dir[1] * up[2] - dir[2] * up[1], dir[2] * up[0] - dir[0] * up[2], dir[0] * up[1] - dir[1] * up[0]};
  normalise(u);
  double v[3] = {u[1] * dir[2] - u[2] * dir[1], u[2] * dir[0] - u[0] * dir[2], u[0] * dir[1] - u[1] * dir[0]};
  normalise(v);
  const double radius = 0.5 * std::sqrt(double(dims[0]) * dims[0] + double(dims[1]) * dims[1] + double(dims[2]) * dims[2]);
  pb::SliceGeometry geo;
  for (int i = 0; i < 3; ++i) {
    geo.add_eye(0.5 * dims[i] - distance * dir[i]);
    geo.add_view_dir(dir[i]);
    geo.add_u_axis(u[i]);
    geo.add_v_axis(v[i]);
  }
  geo.set_grid_width(grid_edge);
  geo.set_grid_height(grid_edge);
  geo.set_perspective(true);
  geo.set_tan_half_fov(radius / distance);
  geo.set_first_slice_depth(distance - radius);
  geo.set_slice_spacing(1);
  return geo;
}

// The fast path is the one that runs: geometric_need() takes its decisions from the affine values for
// almost every column and sub-cube centre, on ordinary views and on a large grid seen from far away
// (where the tolerances, scaled by the coordinates' magnitudes, are largest), and still gives the
// whole-grid scan's list. RestrictedScanEqualsTheWholeGridScan alone would pass with no fast path.
TEST(ReplayGeometric, TheAffinePathTakesMostDecisions) {
  struct Case {
    const char* name;
    uint32_t dims[3];
    double distance;
    uint32_t grid_edge, slice_step;
  };
  const Case cases[] = {{"64^3 at 2 volume edges", {64, 64, 64}, 128, 64, 5},
                        {"256^3 at 1e5 voxels", {256, 256, 256}, 1e5, 128, 37},
                        {"256^3 at 1e6 voxels", {256, 256, 256}, 1e6, 128, 37},
                        {"2048^3 at 2 volume edges", {2048, 2048, 2048}, 4096, 256, 1100},
                        {"2048^3 at 1e6 voxels", {2048, 2048, 2048}, 1e6, 256, 1100}};
  const double dirs[3][3] = {{0.3, 0.4, 0.866}, {1, 0.2, 0.1}, {-0.5, 0.7, -0.5}};
  for (const Case& c : cases) {
    replay::GridInfo g;
    g.n = 4;
    for (int a = 0; a < 3; ++a) g.dims[a] = c.dims[a], g.grid[a] = (g.dims[a] + g.n - 1) / g.n;
    replay::GeometricScanCounts counts;
    uint64_t listed = 0;
    for (const double* dir : dirs) {
      const pb::SliceGeometry geo = looking_at(c.dims, dir, c.distance, c.grid_edge);
      const uint32_t slices = uint32_t(std::sqrt(3.0) * c.dims[0]);
      for (uint32_t slice = c.slice_step / 2; slice < slices; slice += c.slice_step) {
        const std::vector<uint64_t> fast = replay::geometric_need(g, geo, slice, 0, c.grid_edge, &counts);
        EXPECT_TRUE(counts.scan_usable) << c.name << " slice " << slice;
        if (g.grid[0] <= 64) {  // the whole-grid scan of a 512^2-column grid is too slow to run per slice
          ASSERT_EQ(fast, replay::geometric_need_whole_grid(g, geo, slice, 0, c.grid_edge)) << c.name << " slice " << slice;
        }
        listed += fast.size();
      }
    }
    const double columns = double(counts.columns_affine + counts.columns_exact),
                 keys = double(counts.keys_affine + counts.keys_exact);
    std::printf("%s: %llu of %.0f columns and %llu of %.0f centres decided affinely, %llu listed\n", c.name,
                (unsigned long long)counts.columns_affine, columns, (unsigned long long)counts.keys_affine, keys,
                (unsigned long long)listed);
    EXPECT_GT(listed, 1000u) << c.name << ": the views must see the volume";
    EXPECT_GE(double(counts.columns_affine), 0.95 * columns) << c.name;
    EXPECT_GE(double(counts.keys_affine), 0.95 * keys) << c.name;
  }
}

// The geometric prefetcher orders a parallel view's lists through one rank order of all sub-cubes per
// frame (prefetch_geometric.cpp, RankOrder). Its lists must be the scan's, also where a column is too
// close to a decision's threshold for the affine values and goes to the definition (exact_column):
// here an axis-aligned parallel view whose slice planes lie 1e-3 voxel past integer positions (the
// scan's footprint epsilon), so that every column's a-range floor is too close to call (the test
// fails if those columns are left out of the ranked lists); and a view tilted by 45 degrees, whose
// slices cross several sub-cubes per column.
TEST(ReplayGeometric, RankedParallelListsEqualTheScanAtExactColumns) {
  replay::GridInfo g;
  g.n = 4;
  g.dims[0] = 40, g.dims[1] = 36, g.dims[2] = 44;
  for (int a = 0; a < 3; ++a) g.grid[a] = (g.dims[a] + g.n - 1) / g.n;
  struct View {
    double dir[3], u[3], v[3], depth;
  };
  const double s = std::sqrt(0.5);
  const View views[] = {{{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, 50.001}, {{0, s, s}, {1, 0, 0}, {0, s, -s}, 50.001}};
  const FrameTrace no_frame;
  for (const View& view : views) {
    pb::SliceGeometry geo;
    for (int i = 0; i < 3; ++i) {
      geo.add_eye(20 + 0 * i - 50 * view.dir[i]);
      geo.add_view_dir(view.dir[i]);
      geo.add_u_axis(view.u[i]);
      geo.add_v_axis(view.v[i]);
    }
    geo.set_grid_width(48);
    geo.set_grid_height(48);
    geo.set_perspective(false);
    geo.set_parallel_half_width(24);
    geo.set_first_slice_depth(view.depth);
    geo.set_slice_spacing(1);
    const std::unique_ptr<replay::IPrefetcher> prefetcher = replay::make_prefetch_geometric(g, geo);
    replay::GeometricScanCounts counts;
    uint64_t listed = 0;
    for (uint32_t slice = 0; slice < 60; ++slice) {
      for (uint32_t seg : {0u, 8u}) {
        for (uint32_t v0 = 0; v0 < 48; v0 += seg ? seg : 48) {
          const uint32_t v1 = seg ? std::min(48u, v0 + seg) : 48;
          const std::vector<uint64_t> scan = replay::geometric_need(g, geo, slice, v0, v1, &counts);
          ASSERT_EQ(scan, replay::geometric_need_whole_grid(g, geo, slice, v0, v1)) << "slice " << slice;
          replay::WorkUnit unit;
          unit.slice = slice, unit.v_begin = v0, unit.v_end = v1;
          std::vector<uint64_t> ranked;
          prefetcher->need(no_frame, unit, &ranked);
          ASSERT_EQ(ranked, scan) << "view " << (&view - views) << " slice " << slice << " rows " << v0 << ".." << v1;
          listed += ranked.size();
        }
      }
    }
    if (&view == views) EXPECT_GT(counts.columns_exact, 100u) << "columns must reach the definition";
    EXPECT_GT(listed, 1000u);
  }
}

}  // namespace
}  // namespace volmem

namespace volmem {
namespace {

// replay/stall_causes.h lists every StallCycles field once, in field-number order, with its own accessor.
TEST(StallCauses, TableMatchesTheProtoFieldByField) {
  const google::protobuf::Descriptor* d = pb::StallCycles::descriptor();
  ASSERT_EQ(size_t(d->field_count()), replay::kStallCauses.size());
  pb::StallCycles s;
  for (size_t i = 0; i < replay::kStallCauses.size(); ++i) {
    const replay::StallCause& c = replay::kStallCauses[i];
    EXPECT_EQ(d->field(int(i))->name(), c.name);
    EXPECT_EQ(d->field(int(i))->number(), int(i + 1));
    (s.*c.set)(100 + i);
    EXPECT_EQ(s.GetReflection()->GetUInt64(s, d->field(int(i))), 100 + i) << c.name;
  }
  for (size_t i = 0; i < replay::kStallCauses.size(); ++i) EXPECT_EQ(replay::kStallCauses[i].of(s), 100 + i);
  pb::StallCycles sum = s;
  replay::add_stalls(&sum, s);
  for (const replay::StallCause& c : replay::kStallCauses) EXPECT_EQ(c.of(sum), 2 * c.of(s)) << c.name;
  EXPECT_EQ(replay::total_stalls(s), 100u + 101 + 102 + 103 + 104);
}

}  // namespace
}  // namespace volmem
