// analysis bank-bound against replay: a trace whose camera looks along the worst view direction that
// bank-bound found (64^3, n = 4, parallel projection, the slice stack of tests/reference's synthetic
// scene: first slice on the volume's nearest corner, i.e. slice phase 0) replays hazard-free with
// banks of exactly the bound, under both criteria (two-banks and one-bank), with replay's default
// bank-filling rule and the paper's preset otherwise; with half the two-banks bound replay counts
// hazards on the body-diagonal view (it does not refuse the size: any bank holding one sub-cube is
// accepted, MODEL §4). The trace's slices are bank-bound's phase-0 slices: replay's geometric
// prefetcher computes the same Need sets, and the bound (worst over all phases) fits them.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "temp_dir.h"
#include "bank_bound.h"
#include "models.h"
#include "replay.h"
#include "synthetic_scene.h"
#include "trace_io.h"

namespace volmem::analysis {
namespace {

namespace fs = std::filesystem;

constexpr uint32_t kEdge = 64, kN = 4;

struct Fixture {
  BankBoundResult two, one;
  std::string two_trace, one_trace;  // along each criterion's worst view
};

BankBoundOptions options(BankCriterion c) {
  BankBoundOptions o;
  o.volume_edge = kEdge;
  o.subcube_edge = kN;
  o.criterion = c;
  o.threads = 2;
  return o;  // default views (16 Fibonacci directions), default rule: banks close only when full
}

// One frame, parallel projection along d (bank-bound's front-to-back direction), through the centre.
std::string write_view_trace(const Vec3& d, const std::string& name) {
  testscene::SyntheticCamera cam;
  cam.perspective = false;
  const double c = (kEdge - 1) / 2.0;
  const double dir[3] = {d.x, d.y, d.z};
  for (int a = 0; a < 3; ++a) {
    cam.eye[a] = c - 2.0 * kEdge * dir[a];  // outside the volume, looking through its centre along d
    cam.look_at[a] = c;
  }
  const bool z_like = std::fabs(d.z) > 0.9;  // any up vector not parallel to d
  cam.up[0] = 0;
  cam.up[1] = z_like ? 1 : 0;
  cam.up[2] = z_like ? 0 : 1;
  cam.half_width = 0.9 * kEdge;  // the image covers the whole volume (its half diagonal is 0.87 N)
  cam.width = cam.height = 128;  // 0.9 voxel sample spacing: every sub-cube the plane crosses is read
  const fs::path& dir_path = volmem::testing::process_temp_dir();
  const std::string path = (dir_path / (name + ".vtr")).string();
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  testscene::write_synthetic_trace(path, "marschner-lobb:size=64", dims, kN, {cam});
  return path;
}

// bank-bound under both criteria and a trace along each one's worst view (computed once).
const Fixture& fixture() {
  static Fixture* f = [] {
    auto* x = new Fixture;
    x->two = find_bank_bound(options(BankCriterion::kTwoBanks));
    x->one = find_bank_bound(options(BankCriterion::kOneBank));
    x->two_trace = write_view_trace(x->two.views[x->two.worst].view.dir, "two-banks-worst");
    x->one_trace = write_view_trace(x->one.views[x->one.worst].view.dir, "one-bank-worst");
    return x;
  }();
  return *f;
}

pb::FrameStats replay_with_bank(const std::string& trace, uint64_t bank_voxels) {
  const std::string preset = (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string();
  // only the bank size is set: the bank-filling rule is the preset's, i.e. replay's default
  pb::MemoryConfig config =
      replay::load_memory_config(preset, {"cache.bank_size_voxels=" + std::to_string(bank_voxels)});
  TraceReader reader(trace);
  replay::ReplayOptions ro;
  ro.fidelity = replay::Fidelity::kTiming;
  ro.threads = 1;
  pb::ReplayReport report = replay::run_replay(reader, config, ro);
  EXPECT_EQ(report.frames_size(), 1);
  return report.totals();
}

TEST(BankBoundReplayTest, BoundsComeFromTheSimulationAndOrderAsExpected) {
  const Fixture& f = fixture();
  // the worst view is one of the tested views, and the bounds are whole sub-cubes
  ASSERT_FALSE(f.two.views.empty());
  EXPECT_EQ(f.two.bound_voxels % (kN * kN * kN), 0u);
  // one-bank (whole slice in one bank) is the stricter criterion: never smaller than two-banks
  EXPECT_GE(f.one.bound_voxels, f.two.bound_voxels);
  // and it is the largest work unit over all views
  EXPECT_EQ(f.one.bound_voxels, f.one.largest_unit * kN * kN * kN);
  EXPECT_EQ(f.one.largest_unit, f.two.largest_unit);
  // both stay below the analytic N^2*4n
  EXPECT_LE(f.one.bound_voxels, f.one.analytic_voxels);
  std::printf("N=%u n=%u: two-banks %.3f N^2*n (worst %s), one-bank %.3f N^2*n (worst %s)\n", kEdge, kN,
              double(f.two.bound_voxels) / (kEdge * kEdge * kN), f.two.views[f.two.worst].view.name.c_str(),
              double(f.one.bound_voxels) / (kEdge * kEdge * kN), f.one.views[f.one.worst].view.name.c_str());
}

// replay's geometric prefetcher's Need sets for every slice of a trace (whole slices), in its order.
WorkUnitSets replay_need_sets(const std::string& trace) {
  TraceReader reader(trace);
  const pb::SliceGeometry g = reader.read_frame_info(0).geometry();
  replay::GridInfo grid;
  for (int a = 0; a < 3; ++a) grid.dims[a] = kEdge, grid.grid[a] = kEdge / kN;
  grid.n = kN;
  WorkUnitSets sets;
  for (uint32_t s = 0; s < g.slice_count(); ++s) {
    std::vector<uint64_t> ids = replay::geometric_need(grid, g, s, 0, g.grid_height());
    if (ids.empty()) continue;
    for (uint64_t id : ids) sets.ids.push_back(uint32_t(id));
    sets.offsets.push_back(sets.ids.size());
  }
  return sets;
}

// The synthetic scene places slices as tracegen's FIT framing does, from the nearest corner: bank-
// bound's phase-0 view of that direction has replay's slices, and each slice's exact Need set lies
// within the geometric prefetcher's (which does not clip the plane to the volume before widening
// by the footprint, so it adds a few sub-cubes at the volume's faces; and it orders a slice by the
// trace camera's image rows). Both criteria's bounds fit replay's own sets under bank-bound's
// assignment.
TEST(BankBoundReplayTest, PhaseZeroIsTheTracesSliceStack) {
  const Fixture& f = fixture();
  const uint64_t n3 = kN * kN * kN, count = uint64_t(kEdge / kN) * (kEdge / kN) * (kEdge / kN);
  for (const auto& [trace, result] : {std::pair{f.two_trace, &f.two}, std::pair{f.one_trace, &f.one}}) {
    const ViewCase& worst = result->views[result->worst].view;
    ViewCase phase0 = worst;
    phase0.phase = 0;
    phase0.paper_phase = false;
    bool listed = false;
    for (const ViewBound& v : result->views)
      listed |= v.view.dir.x == worst.dir.x && v.view.dir.y == worst.dir.y && v.view.dir.z == worst.dir.z &&
                v.view.phase == 0;
    EXPECT_TRUE(listed) << "phase 0 of " << worst.name << " was not searched";
    WorkUnitSets mine = scan_convert(options(BankCriterion::kTwoBanks), phase0), theirs = replay_need_sets(trace);
    ASSERT_EQ(mine.units(), theirs.units()) << trace;
    size_t extra = 0;
    for (size_t w = 0; w < mine.units(); ++w) {
      std::vector<uint32_t> a(mine.ids.begin() + mine.offsets[w], mine.ids.begin() + mine.offsets[w + 1]);
      std::vector<uint32_t> b(theirs.ids.begin() + theirs.offsets[w], theirs.ids.begin() + theirs.offsets[w + 1]);
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      ASSERT_TRUE(std::includes(b.begin(), b.end(), a.begin(), a.end())) << trace << " slice " << w;
      extra += b.size() - a.size();
    }
    EXPECT_LT(extra, mine.ids.size() / 20) << trace;  // the prefetcher's superset is a few faces' worth
    std::printf("%s (%s at phase 0): %zu slices, %zu sub-cube needs exact, %zu more in the prefetcher's sets\n",
                trace.c_str(), worst.name.c_str(), mine.units(), mine.ids.size(), extra);
    for (const BankBoundResult* r : {&f.two, &f.one})
      EXPECT_TRUE(simulate_assignment(theirs, count, r->bound_voxels / n3, 3, -1).fits)
          << criterion_name(r->options.criterion) << " bound " << r->bound_voxels / n3 << " sub-cubes on " << trace;
  }
}

// on both worst views (the two-banks bound holds for every view bank-bound tried)
TEST(BankBoundReplayTest, HazardFreeAtTheTwoBanksBound) {
  const Fixture& f = fixture();
  for (const std::string* trace : {&f.two_trace, &f.one_trace}) {
    pb::FrameStats t = replay_with_bank(*trace, f.two.bound_voxels);
    EXPECT_GT(t.samples(), 0u);
    EXPECT_GT(t.bank_rotations(), 2u);  // the banks really rotate: the bound is exercised
    EXPECT_EQ(t.hazards(), 0u) << "bank " << f.two.bound_voxels << " voxels (two-banks bound), worst view "
                               << f.two.views[f.two.worst].view.name << ", " << *trace;
  }
}

// on the one-bank worst view (and, being larger than the two-banks bound, on that one's too)
TEST(BankBoundReplayTest, HazardFreeAtTheOneBankBound) {
  const Fixture& f = fixture();
  for (const std::string* trace : {&f.one_trace, &f.two_trace}) {
    pb::FrameStats t = replay_with_bank(*trace, f.one.bound_voxels);
    EXPECT_GT(t.bank_rotations(), 2u);
    EXPECT_EQ(t.hazards(), 0u) << "bank " << f.one.bound_voxels << " voxels (one-bank bound), " << *trace;
  }
}

// Half the two-banks bound: a slice can no longer find its sub-cubes in the two readable banks, and
// replay (which accepts any bank holding at least one sub-cube) reads overwritten slots — on the
// body diagonal, the one-bank worst view. (Along a face diagonal, the two-banks worst view at
// N = 64, replay's timing at half the bound happens to refill before any read: many more fills,
// no hazard; the count is therefore checked on the diagonal.)
TEST(BankBoundReplayTest, HalfTheTwoBanksBoundHasHazards) {
  const Fixture& f = fixture();
  const uint64_t n3 = kN * kN * kN;
  const uint64_t half = f.two.bound_voxels / n3 / 2 * n3;
  ASSERT_NE(f.one.views[f.one.worst].view.name.find("diagonal"), std::string::npos);
  pb::FrameStats t = replay_with_bank(f.one_trace, half);
  EXPECT_GT(t.hazards(), 0u) << "bank " << half << " voxels";
  EXPECT_GT(replay_with_bank(f.two_trace, half).subcube_fills(), replay_with_bank(f.two_trace, f.two.bound_voxels).subcube_fills());
}

}  // namespace
}  // namespace volmem::analysis
