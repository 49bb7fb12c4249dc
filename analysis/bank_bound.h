// `analysis bank-bound`: the smallest cache bank (DESIGN §2.4) for which every slice — or every
// segment of S_z rows — finds all its sub-cubes in at most two banks, found by simulating the bank
// assignment (MODEL.md §4-5: new sub-cubes of each work unit into the open bank in order, round
// robin, the resident-reuse rule) over many view directions, instead of taking N^2*4n as given.
// That is the "two-banks" criterion. The paper's own criterion ("one-bank", its Appendix I: one
// whole slice fits in one bank) needs no assignment simulation: a bank of S sub-cubes holds any
// slice's whole Need set iff S >= the largest set, so its bound is the largest work unit's distinct
// sub-cubes, worst over the views (the analytic worst case z = x + y - N/2 gives 4n layers, the
// paper's simulation 3n). At that size the two-bank assignment is simulated too, as a check.
//
// Geometry. A slice is the plane d.p = c (spacing 1 voxel along the unit view direction d) clipped
// to the volume (sample positions p in [0, N-1]^3) and, with perspective, to the view frustum. The
// slices sit at c = c0 + phase + k (k = 0, 1, ... while c <= c1), c0 and c1 the depths of the
// volume's nearest and farthest corners along d. The bound depends on that phase (a slice stack
// half a voxel off meets other sub-cubes), so every view is tried at several phases: by default
// 0, 0.25, 0.5 and 0.75 of a voxel — 0 is where tracegen's FIT framing and tests/reference's
// synthetic scene put the first slice (on the nearest corner) — plus the phase of tracegen's PAPER
// framing for that direction (its N slices are centred on the volume centre: phase
// frac((N-1)/2 * (|d_x|+|d_y|+|d_z| - 1))). A
// sample at p reads the 2x2x2 voxels floor(p)..floor(p)+1, so it touches sub-cube k along an axis
// iff p lies in [k*n - 1, (k+1)*n): the sub-cube's box widened by the interpolation footprint.
// A slice needs exactly the sub-cubes whose widened box the clipped plane intersects.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace volmem::analysis {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};

// One view to test: a unit direction and a perspective setting.
struct ViewCase {
  std::string name;       // "axis-z", "worst(1,1,-1)", "fibonacci-3", ...
  Vec3 dir;               // unit length, front-to-back
  double fov_deg = 0;     // full field of view of a square frustum; 0 = orthographic
  double eye_distance = 2;  // eye distance from the volume centre, in volume edges (perspective only)
  double phase = 0;       // slice phase: the first slice lies this far (voxels, [0, 1)) beyond the
                          // volume's nearest corner along dir
  bool paper_phase = false;  // the phase is tracegen's PAPER-framing phase for dir (for reports)
};

// Which bank size is sought (DESIGN §2.4).
enum class BankCriterion {
  kTwoBanks,  // every work unit finds its sub-cubes in at most banks-1 banks under the assignment
  kOneBank,   // every work unit's whole Need set fits in one bank (the paper's criterion)
};
const char* criterion_name(BankCriterion c);          // "two-banks", "one-bank"
BankCriterion parse_criterion(const std::string& s);  // throws volmem::Error naming --criterion

struct BankBoundOptions {
  BankCriterion criterion = BankCriterion::kTwoBanks;
  uint32_t volume_edge = 64;    // N
  uint32_t subcube_edge = 4;    // n (object voxels, even, divides N)
  uint32_t fibonacci_directions = 16;   // K quasi-random directions on the hemisphere
  std::vector<double> fov_deg = {0};    // perspective settings to try (0 = orthographic)
  double eye_distance = 2;      // in volume edges from the centre
  std::vector<double> slice_phases = {0, 0.25, 0.5, 0.75};  // slice phases to try per direction
                                // (voxels beyond the nearest corner, each in [0, 1))
  bool paper_phase = true;      // also each direction's PAPER-framing phase (skipped when it
                                // coincides with a listed one)
  uint32_t segment_rows = 0;    // S_z; 0 = whole slices
  uint32_t banks = 3;           // B; a work unit must fit in B-1 banks (two, with the paper's three)
  int lookahead = -1;           // >= 0: the renderer closes the open bank when it reaches it (MODEL §5)
                                // with the prefetcher this many work units ahead; -1: banks close
                                // only when full (the pure rule of DESIGN §2.4)
  bool exhaustive = false;      // scan every bank size instead of a binary search (small volumes)
  unsigned threads = 0;         // 0 = all cores
};

// The deterministic set of views: the 3 axes, the worst-case family of DESIGN §2.4 (the normal
// (1,1,-1)/sqrt3 of z = x + y - N/2 and its symmetric variants), the 3 face diagonals and K
// Fibonacci directions on the hemisphere, each for every perspective setting and every slice
// phase (o.slice_phases, then the PAPER phase when o.paper_phase). Names: direction, "@fov<F>"
// with perspective, "+<phase>" ("+<phase>(paper)" for the PAPER one).
std::vector<ViewCase> bank_bound_views(const BankBoundOptions& o);

// The phase of tracegen's PAPER framing (tracegen/geometry.cpp: N slices 1 voxel apart centred on the
// centre's depth) for direction d on an N^3 volume, in [0, 1).
double paper_framing_phase(uint32_t volume_edge, Vec3 d);
// The slice depths c of a view (see Geometry above).
std::vector<double> slice_depths(uint32_t volume_edge, Vec3 d, double phase);

// Per work unit (slice, or segment of a slice in segment-major order) the sub-cube ids it needs, in
// the prefetcher's order (by row, then column). id = (z*G + y)*G + x with G = N/n.
struct WorkUnitSets {
  std::vector<uint64_t> offsets = {0};  // unit w owns ids[offsets[w], offsets[w+1])
  std::vector<uint32_t> ids;
  size_t units() const { return offsets.size() - 1; }
  uint64_t largest() const;
};

// Fast scan conversion on the sub-cube grid (column by column along the dominant axis).
WorkUnitSets scan_convert(const BankBoundOptions& o, const ViewCase& view);
// Brute force for tests: every unit voxel cell the plane crosses, its 8 footprint voxels' sub-cubes.
// Whole slices, orthographic only.
WorkUnitSets enumerate_voxels(const BankBoundOptions& o, const ViewCase& view);

struct AssignmentResult {
  bool fits = true;
  uint64_t first_failing_unit = 0;
  uint64_t fills = 0;          // sub-cube fills issued (reloads included)
  uint64_t generations = 0;    // banks opened
};

// Simulates the bank assignment with banks of `slots` sub-cubes each.
AssignmentResult simulate_assignment(const WorkUnitSets& sets, uint64_t subcube_count, uint64_t slots,
                                     uint32_t banks, int lookahead);

struct ViewBound {
  ViewCase view;
  uint64_t work_units = 0;
  uint64_t largest_unit = 0;   // sub-cubes of the largest slice/segment
  uint64_t min_slots = 0;      // smallest bank (in sub-cubes) that fits every work unit under the
                               // criterion (one-bank: = largest_unit)
  uint64_t fills_at_bound = 0;
  bool monotone_near_bound = true;  // sizes just below the bound all fail (checked window)
};

struct BankBoundResult {
  BankBoundOptions options;
  std::vector<ViewBound> views;
  size_t worst = 0;                 // index into views
  uint64_t bound_voxels = 0;        // smallest size >= every view's bound that fits all views,
                                    // in object voxels over all 8 units
  uint64_t analytic_voxels = 0;     // N^2*4n, or 3n*N*S_z with segments
  double ratio = 0;                 // bound / analytic
  bool raised_for_all_views = false;  // the largest per-view bound had to grow to fit every view
  uint64_t largest_unit = 0;        // sub-cubes of the largest work unit over all views
};

// The size unit the bounds are quoted in: N^2*n voxels for whole slices (the paper's 4n layers are
// 4 units), N*S_z*n with segments (the analytic 3n*N*S_z is 3 units).
uint64_t bound_unit_voxels(const BankBoundOptions& o);
const char* bound_unit_name(const BankBoundOptions& o);  // "N^2*n" or "N*S_z*n"
// The bank-filling rule the assignment ran with, in replay's terms (prefetch.lead).
std::string fill_rule_name(const BankBoundOptions& o);

// Smallest passing bank size for one view under o.criterion (two-banks: binary search, or a scan
// when exhaustive; one-bank: the largest work unit).
ViewBound bound_for_view(const BankBoundOptions& o, const WorkUnitSets& sets, const ViewCase& view);
BankBoundResult find_bank_bound(const BankBoundOptions& o);

// The closed form: 4 n N^2 for slices (DESIGN §2.4), 3 n N S_z for segments of S_z rows (at most the slice's).
uint64_t analytic_bank_voxels(uint32_t volume_edge, uint32_t subcube_edge, uint32_t segment_rows);

// The result as the command's table and as JSON (bank_bound_format.cpp).
std::string format_bank_bound_text(const BankBoundResult& r);
std::string format_bank_bound_json(const BankBoundResult& r);

void validate_bank_bound_options(const BankBoundOptions& o);  // throws volmem::Error

}  // namespace volmem::analysis
