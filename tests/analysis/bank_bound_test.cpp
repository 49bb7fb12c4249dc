// analysis bank-bound: the fast scan conversion against an explicit voxel enumeration, the binary
// search against trying every bank size, hand-derived bounds, and the assignment simulator on a
// hand-made sequence.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "bank_bound.h"
#include "status.h"
#include "test_util.h"

namespace volmem::analysis {
namespace {

BankBoundOptions small(uint32_t N, uint32_t n) {
  BankBoundOptions o;
  o.volume_edge = N;
  o.subcube_edge = n;
  o.fibonacci_directions = 6;
  return o;
}

TEST(BankBoundTest, ViewsIncludeAxesTheWorstCaseFamilyAndFibonacci) {
  BankBoundOptions o = small(16, 4);
  o.fov_deg = {0, 30};
  o.slice_phases = {0.5};
  o.paper_phase = false;
  std::vector<ViewCase> v = bank_bound_views(o);
  ASSERT_EQ(v.size(), 2u * (3 + 4 + 3 + 6));
  EXPECT_EQ(v[3].name, "diagonal(1,1,-1)+0.5");
  EXPECT_NEAR(v[3].dir.z, -1 / std::sqrt(3.0), 1e-12);
  for (const ViewCase& c : v) EXPECT_NEAR(c.dir.x * c.dir.x + c.dir.y * c.dir.y + c.dir.z * c.dir.z, 1, 1e-12);
  EXPECT_EQ(v.back().fov_deg, 30);
}

// Every direction is tried at every slice phase, plus tracegen's PAPER-framing phase where it is
// not one of them: N slices centred on the centre's depth, so the first lies (N-1)/2 (|d|_1 - 1)
// beyond the nearest corner — 0 on the axes; on the body diagonal of 16^3, 7.5 (sqrt3 - 1) =
// 5.49038..., phase 0.49038.
TEST(BankBoundTest, ViewsCoverEverySlicePhase) {
  BankBoundOptions o = small(16, 4);
  o.fibonacci_directions = 0;
  std::vector<ViewCase> v = bank_bound_views(o);
  ASSERT_EQ(v.size(), 3u * 4 + 7u * 5);  // axes: the PAPER phase is 0, already listed
  EXPECT_EQ(v[0].name, "axis-x+0");
  EXPECT_EQ(v[1].name, "axis-x+0.25");
  EXPECT_EQ(v[12].name, "diagonal(1,1,-1)+0");
  EXPECT_TRUE(v[16].paper_phase);
  EXPECT_NEAR(v[16].phase, 7.5 * (std::sqrt(3.0) - 1) - 5, 1e-12);
  EXPECT_EQ(v[16].name, "diagonal(1,1,-1)+0.4904(paper)");
  EXPECT_EQ(paper_framing_phase(16, {0, 0, 1}), 0);
  // slice depths: from the nearest corner + phase, 1 apart, up to the farthest corner inclusive
  std::vector<double> c = slice_depths(16, {0, 0, -1}, 0.25);
  ASSERT_EQ(c.size(), 15u);
  EXPECT_EQ(c.front(), -15 + 0.25);
  EXPECT_EQ(slice_depths(16, {0, 0, 1}, 0).size(), 16u);
  o.slice_phases = {1.0};
  EXPECT_THROW(validate_bank_bound_options(o), Error);
}

// The bound over all phases is the worst of the single-phase bounds (each phase's search on its own
// finds a bound no larger), and it is attained at some phase's view.
TEST(BankBoundTest, BoundIsTheWorstOverPhases) {
  BankBoundOptions o = small(32, 4);
  BankBoundResult all = find_bank_bound(o);
  uint64_t worst = 0;
  std::vector<double> phases = o.slice_phases;
  phases.push_back(-1);  // the PAPER phases alone
  for (double p : phases) {
    BankBoundOptions one = o;
    one.slice_phases = p < 0 ? std::vector<double>{} : std::vector<double>{p};
    one.paper_phase = p < 0;
    BankBoundResult r = find_bank_bound(one);
    EXPECT_LE(r.bound_voxels, all.bound_voxels) << p;
    worst = std::max(worst, r.bound_voxels);
  }
  EXPECT_EQ(all.bound_voxels, worst);
  std::string json = format_bank_bound_json(all);
  EXPECT_NE(json.find("\"slice_phases\": [0, 0.25, 0.5, 0.75], \"paper_phase\": true"), std::string::npos) << json.substr(0, 600);
  EXPECT_NE(json.find("\"phase\": 0.25"), std::string::npos);
}

// The sub-cube sets of every slice equal those of the brute force, which enumerates every voxel cell
// the plane crosses and the 8 voxels of its interpolation footprint.
TEST(BankBoundTest, ScanConversionMatchesVoxelEnumeration) {
  for (uint32_t N : {16u, 32u}) {
    for (uint32_t n : {2u, 4u}) {
      BankBoundOptions o = small(N, n);
      for (const ViewCase& v : bank_bound_views(o)) {
        WorkUnitSets fast = scan_convert(o, v), brute = enumerate_voxels(o, v);
        ASSERT_EQ(fast.offsets, brute.offsets) << "N=" << N << " n=" << n << " " << v.name;
        ASSERT_EQ(fast.ids, brute.ids) << "N=" << N << " n=" << n << " " << v.name;
      }
    }
  }
}

// The binary search (plus the all-views check) finds the same bound as trying every bank size on
// the brute-force sets.
TEST(BankBoundTest, SearchMatchesExhaustiveBruteForce) {
  for (uint32_t N : {16u, 32u}) {
    BankBoundOptions o = small(N, 4);
    const uint64_t G = N / 4, count = G * G * G;
    uint64_t exhaustive_bound = 0;
    std::vector<WorkUnitSets> all;
    for (const ViewCase& v : bank_bound_views(o)) all.push_back(enumerate_voxels(o, v));
    // smallest size that fits every view, by trying every size from 1 upward
    for (uint64_t s = 1; !exhaustive_bound; ++s) {
      bool every = true;
      for (const WorkUnitSets& w : all) every &= simulate_assignment(w, count, s, 3, -1).fits;
      if (every) exhaustive_bound = s;
    }
    BankBoundResult r = find_bank_bound(o);
    EXPECT_EQ(r.bound_voxels, exhaustive_bound * 64) << "N=" << N;
    EXPECT_EQ(r.analytic_voxels, uint64_t(N) * N * 16);
    EXPECT_LT(r.ratio, 1.0);  // the paper: simulation gives a tighter bound than N^2*4n
    // the reported bound fits every view
    for (const WorkUnitSets& w : all) EXPECT_TRUE(simulate_assignment(w, count, r.bound_voxels / 64, 3, -1).fits);
  }
}

// Axis-aligned view, N=32, n=4 (G=8): a slice plane z=c with c in [4k-1, 4k] meets the widened
// boxes of two sub-cube layers, 2*G^2 = 128 sub-cubes, which two banks can only hold if a bank has
// >= G^2 = 64 slots. With 64 slots each layer fills exactly one bank and the previous layer stays
// readable, so the bound is exactly G^2 * n^3 = 4096 voxels = N^2*4n/4.
// At phase 0.5 the slices are c = 0.5 .. 30.5 (31); at phase 0 (the renderer's) c = 0 .. 31 (32,
// the first and last meeting one layer only).
TEST(BankBoundTest, AxisAlignedBoundIsOneLayer) {
  BankBoundOptions o = small(32, 4);
  ViewCase axis{"axis-z", {0, 0, 1}};
  EXPECT_EQ(axis.phase, 0);
  WorkUnitSets at0 = scan_convert(o, axis);
  EXPECT_EQ(at0.units(), 32u);
  EXPECT_EQ(at0.offsets[1], 64u);  // c = 0: layer 0 only
  EXPECT_EQ(at0.largest(), 128u);
  EXPECT_EQ(bound_for_view(o, at0, axis).min_slots, 64u);
  axis.phase = 0.5;
  WorkUnitSets sets = scan_convert(o, axis);
  EXPECT_EQ(sets.units(), 31u);  // c = 0.5 .. 30.5
  EXPECT_EQ(sets.largest(), 128u);
  ViewBound b = bound_for_view(o, sets, axis);
  EXPECT_EQ(b.min_slots, 64u);
  EXPECT_EQ(b.fills_at_bound, 512u);  // every sub-cube loaded exactly once
  EXPECT_FALSE(simulate_assignment(sets, 512, 63, 3, -1).fits);
}

// A hand-made sequence, banks of 2 slots, 3 banks (2 readable):
//   unit 0 {0,1}: fills gen 0 (full).           unit 1 {1,2}: 1 resident in gen 0, 2 -> gen 1.
//   unit 2 {2,3}: 2 resident (gen 1), 3 -> gen 1 (now full).
//   unit 3 {0,4}: 0 is in gen 0, but the new fill 4 opens gen 2, so the unit reads gens 1..2 and 0
//   is no longer readable: refetched. Fills 0,4 -> gen 2. Total fills 2+1+1+2 = 6, 3 banks opened.
TEST(BankBoundTest, AssignmentFollowsTheResidentRule) {
  WorkUnitSets s;
  s.ids = {0, 1, 1, 2, 2, 3, 0, 4};
  s.offsets = {0, 2, 4, 6, 8};
  AssignmentResult r = simulate_assignment(s, 5, 2, 3, -1);
  EXPECT_TRUE(r.fits);
  EXPECT_EQ(r.fills, 6u);
  EXPECT_EQ(r.generations, 3u);
  // a unit of 5 sub-cubes cannot fit in two banks of 2
  s.ids = {0, 1, 2, 3, 4};
  s.offsets = {0, 5};
  EXPECT_FALSE(simulate_assignment(s, 5, 2, 3, -1).fits);
  EXPECT_TRUE(simulate_assignment(s, 5, 3, 3, -1).fits);
}

// With the renderer closing the open bank (prefetch 0 units ahead) every unit starts a fresh bank.
TEST(BankBoundTest, LookaheadZeroClosesEveryBank) {
  WorkUnitSets s;
  s.ids = {0, 1, 2, 3};
  s.offsets = {0, 1, 2, 3, 4};
  EXPECT_EQ(simulate_assignment(s, 4, 4, 3, -1).generations, 1u);
  EXPECT_EQ(simulate_assignment(s, 4, 4, 3, 0).generations, 4u);
  EXPECT_EQ(simulate_assignment(s, 4, 4, 3, 1).generations, 2u);  // the prefetcher gets 2 units in first
}

TEST(BankBoundTest, SegmentsNeedSmallerBanksThanWholeSlices) {
  BankBoundOptions o = small(64, 4);
  o.fibonacci_directions = 0;
  BankBoundResult whole = find_bank_bound(o);
  o.segment_rows = 8;
  BankBoundResult seg = find_bank_bound(o);
  EXPECT_EQ(seg.analytic_voxels, 3u * 4 * 64 * 8);
  EXPECT_LT(seg.bound_voxels, whole.bound_voxels);
  EXPECT_GT(seg.bound_voxels, 0u);
}

TEST(BankBoundTest, AnalyticSegmentBoundNeverExceedsTheSliceBound) {
  EXPECT_EQ(analytic_bank_voxels(64, 4, 8), 3u * 4 * 64 * 8);
  EXPECT_EQ(analytic_bank_voxels(64, 4, 85), 3u * 4 * 64 * 85);  // 85 <= 4N/3: still the segment form
  EXPECT_EQ(analytic_bank_voxels(64, 4, 86), 4u * 4 * 64 * 64);  // taller: the slice's
  EXPECT_EQ(analytic_bank_voxels(64, 4, 100000), analytic_bank_voxels(64, 4, 0));
}

TEST(BankBoundTest, PerspectiveOnlyRemovesSubcubes) {
  BankBoundOptions o = small(32, 4);
  ViewCase ortho{"d", {0.6, 0.0, 0.8}}, persp = ortho;
  persp.fov_deg = 20;
  persp.eye_distance = 1.5;
  WorkUnitSets a = scan_convert(o, ortho), b = scan_convert(o, persp);
  EXPECT_LT(b.ids.size(), a.ids.size());
  EXPECT_GT(b.ids.size(), 0u);
}

// One-bank criterion (the paper's: a whole slice in one bank): the bound is the largest work unit,
// worst over the views, with no assignment search. An axis-aligned slice meets two sub-cube layers,
// 2*G^2 = 128 sub-cubes at N=32, n=4 = 2 N^2*n voxels; the two-bank assignment at that size loads
// every sub-cube once. Over all views the bound equals the brute force's largest set and exceeds
// the two-banks bound (a slice may straddle two banks).
TEST(BankBoundTest, OneBankBoundIsTheLargestWorkUnit) {
  BankBoundOptions o = small(32, 4);
  o.criterion = BankCriterion::kOneBank;
  ViewCase axis{"axis-z", {0, 0, 1}};
  ViewBound b = bound_for_view(o, scan_convert(o, axis), axis);
  EXPECT_EQ(b.min_slots, 128u);
  EXPECT_EQ(b.fills_at_bound, 512u);
  EXPECT_EQ(double(b.min_slots * 64) / bound_unit_voxels(o), 2.0);
  uint64_t largest = 0;
  std::string largest_view;
  for (const ViewCase& v : bank_bound_views(o)) {
    uint64_t l = enumerate_voxels(o, v).largest();
    if (l > largest) largest = l, largest_view = v.name;
  }
  BankBoundResult one = find_bank_bound(o);
  EXPECT_EQ(one.bound_voxels, largest * 64);
  EXPECT_EQ(one.largest_unit, largest);
  EXPECT_EQ(one.views[one.worst].view.name, largest_view);
  EXPECT_FALSE(one.raised_for_all_views);
  o.criterion = BankCriterion::kTwoBanks;
  BankBoundResult two = find_bank_bound(o);
  EXPECT_GT(one.bound_voxels, two.bound_voxels);
  EXPECT_EQ(two.largest_unit, largest);
  // the one-bank report quotes the bound in N^2*n units; the JSON names the criterion and the rule
  std::string text = format_bank_bound_text(one), json = format_bank_bound_json(one);
  char units[32];
  std::snprintf(units, sizeof units, "%.4g N^2*n", double(one.bound_voxels) / (32 * 32 * 4));
  EXPECT_NE(text.find(units), std::string::npos) << text;
  EXPECT_NE(text.find("criterion one-bank"), std::string::npos);
  EXPECT_NE(json.find("\"criterion\": \"one-bank\""), std::string::npos);
  EXPECT_NE(format_bank_bound_json(two).find("\"criterion\": \"two-banks\""), std::string::npos);
  EXPECT_NE(json.find("\"fill_rule\": \"BANK_SPACE\""), std::string::npos);
  EXPECT_EQ(format_bank_bound_text(two).find("criterion"), std::string::npos);  // two-banks text as before
}

TEST(BankBoundTest, ParsesCriterion) {
  EXPECT_EQ(parse_criterion("one-bank"), BankCriterion::kOneBank);
  EXPECT_EQ(parse_criterion("two-banks"), BankCriterion::kTwoBanks);
  EXPECT_THROW(parse_criterion("three-banks"), Error);
  EXPECT_STREQ(criterion_name(BankCriterion::kOneBank), "one-bank");
}

// The CLI: --criterion one-bank prints the one-bank report; a bad value exits 2 naming the flag.
TEST(BankBoundTest, CliCriterion) {
  testing::TempDir dir;
  auto run = [&](const std::string& args, std::string* out) {
    std::string cmd = std::string(ANALYSIS_BIN) + " bank-bound " + args + " >" + dir.file("out") + " 2>&1";
    int status = std::system(cmd.c_str());
    std::ifstream in(dir.file("out"));
    std::stringstream ss;
    ss << in.rdbuf();
    *out = ss.str();
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  };
  std::string out;
  EXPECT_EQ(run("--volume-edge 16 --n 4 --directions 0 --criterion one-bank --json -", &out), 0) << out;
  EXPECT_NE(out.find("\"criterion\": \"one-bank\""), std::string::npos) << out;
  EXPECT_EQ(run("--volume-edge 16 --n 4 --directions 0 --criterion three-banks", &out), 2) << out;
  EXPECT_NE(out.find("--criterion"), std::string::npos) << out;
  EXPECT_NE(out.find("three-banks"), std::string::npos) << out;
}

TEST(BankBoundTest, RejectsBadOptions) {
  BankBoundOptions o = small(30, 4);
  EXPECT_THROW(validate_bank_bound_options(o), Error);  // 30 is not a multiple of 4
  o = small(32, 3);
  EXPECT_THROW(validate_bank_bound_options(o), Error);  // odd n
  o = small(32, 4);
  o.banks = 1;  // a bank cannot be read while it is filled; two banks are valid (one readable)
  EXPECT_THROW(validate_bank_bound_options(o), Error);
  o.banks = 2;
  EXPECT_NO_THROW(validate_bank_bound_options(o));
}

}  // namespace
}  // namespace volmem::analysis
