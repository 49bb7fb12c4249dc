// analysis bank-bound against replay: a trace whose camera looks along the worst view direction that
// bank-bound found (64^3, n = 4, parallel projection, the slice stack of tests/reference's synthetic
// scene) replays hazard-free with banks of exactly the bound, under both criteria (two-banks and
// one-bank), with replay's default bank-filling rule and the paper's preset otherwise; with half
// the two-banks bound replay counts hazards (it does not refuse the size: any bank holding one
// sub-cube is accepted, MODEL §4).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "bank_bound.h"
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
  fs::path dir_path = fs::temp_directory_path() / ("volmem-bb-replay-" + std::to_string(::getpid()));
  fs::create_directories(dir_path);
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

TEST(BankBoundReplayTest, HazardFreeAtTheTwoBanksBound) {
  const Fixture& f = fixture();
  pb::FrameStats t = replay_with_bank(f.two_trace, f.two.bound_voxels);
  EXPECT_GT(t.samples(), 0u);
  EXPECT_GT(t.bank_rotations(), 2u);  // the banks really rotate: the bound is exercised
  EXPECT_EQ(t.hazards(), 0u) << "bank " << f.two.bound_voxels << " voxels (two-banks bound), worst view "
                             << f.two.views[f.two.worst].view.name;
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
// replay (which accepts any bank holding at least one sub-cube) reads overwritten slots.
TEST(BankBoundReplayTest, HalfTheTwoBanksBoundHasHazards) {
  const Fixture& f = fixture();
  const uint64_t n3 = kN * kN * kN;
  const uint64_t half = f.two.bound_voxels / n3 / 2 * n3;
  pb::FrameStats t = replay_with_bank(f.two_trace, half);
  EXPECT_GT(t.hazards(), 0u) << "bank " << half << " voxels";
}

}  // namespace
}  // namespace volmem::analysis
