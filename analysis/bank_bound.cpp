#include "bank_bound.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <thread>

#include "format_util.h"
#include "parallel_for.h"
#include "status.h"

namespace volmem::analysis {
namespace {

Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
Vec3 normalized(Vec3 a) { return (1.0 / std::sqrt(dot(a, a))) * a; }
double comp(Vec3 a, int axis) { return axis == 0 ? a.x : axis == 1 ? a.y : a.z; }

// Image axes of a view: rows run along u, and are stacked along v (both perpendicular to d).
struct ImageAxes {
  Vec3 u, v;
};
ImageAxes image_axes(Vec3 d) {
  Vec3 up = std::fabs(d.z) > 0.9 ? Vec3{0, 1, 0} : Vec3{0, 0, 1};
  Vec3 u = normalized(cross(up, d));
  return {u, cross(d, u)};
}

struct Box {
  double lo[3], hi[3];
};

// Range of e.p over the polygon plane(d.p = c) ∩ box; false when the plane misses the box.
bool plane_box_range(Vec3 d, double c, const Box& b, Vec3 e, double* lo, double* hi) {
  *lo = INFINITY;
  *hi = -INFINITY;
  auto consider = [&](double x, double y, double z) {
    double v = e.x * x + e.y * y + e.z * z;
    *lo = std::min(*lo, v);
    *hi = std::max(*hi, v);
  };
  // the polygon's vertices lie on the box's 12 edges
  for (int axis = 0; axis < 3; ++axis) {
    int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    for (int m = 0; m < 4; ++m) {
      double p[3];
      p[a1] = (m & 1) ? b.hi[a1] : b.lo[a1];
      p[a2] = (m & 2) ? b.hi[a2] : b.lo[a2];
      double rest = comp(d, a1) * p[a1] + comp(d, a2) * p[a2];
      double da = comp(d, axis);
      if (da == 0) {
        if (rest == c) {
          p[axis] = b.lo[axis];
          consider(p[0], p[1], p[2]);
          p[axis] = b.hi[axis];
          consider(p[0], p[1], p[2]);
        }
        continue;
      }
      double t = (c - rest) / da;
      if (t < b.lo[axis] || t > b.hi[axis]) continue;
      p[axis] = t;
      consider(p[0], p[1], p[2]);
    }
  }
  return *lo <= *hi;
}

struct Grid {
  uint32_t N, n, G;
  Box widened(uint32_t i, uint32_t j, uint32_t k) const {
    Box b;
    uint32_t c[3] = {i, j, k};
    for (int a = 0; a < 3; ++a) {
      b.lo[a] = std::max(0.0, double(c[a]) * n - 1.0);
      b.hi[a] = std::min(double(N) - 1.0, double(c[a] + 1) * n);
    }
    return b;
  }
  uint32_t id(uint32_t i, uint32_t j, uint32_t k) const { return (k * G + j) * G + i; }
  Vec3 centre(uint32_t id) const {
    uint32_t i = id % G, j = (id / G) % G, k = id / (G * G);
    return {(i + 0.5) * n, (j + 0.5) * n, (k + 0.5) * n};
  }
};

// The prefetcher's order inside a work unit: by row (bands of n voxels along v), then along u.
void sort_prefetch_order(const Grid& g, const ImageAxes& ax, uint32_t* first, uint32_t* last) {
  std::sort(first, last, [&](uint32_t a, uint32_t b) {
    Vec3 ca = g.centre(a), cb = g.centre(b);
    double ra = std::floor(dot(ax.v, ca) / g.n), rb = std::floor(dot(ax.v, cb) / g.n);
    if (ra != rb) return ra < rb;
    double ua = dot(ax.u, ca), ub = dot(ax.u, cb);
    if (ua != ub) return ua < ub;
    return a < b;
  });
}

void check_view(const ViewCase& v) {
  if (!(std::fabs(dot(v.dir, v.dir) - 1) < 1e-9)) throw Error("", "view " + v.name, "direction is not a unit vector");
  if (!(v.phase >= 0 && v.phase < 1)) throw Error("", "view " + v.name, "slice phase must be in [0, 1) voxels");
}

}  // namespace

std::vector<double> slice_depths(uint32_t N, Vec3 d, double phase) {
  double lo = 0, hi = 0;
  for (int a = 0; a < 3; ++a) {
    double da = comp(d, a) * (N - 1.0);
    lo += std::min(0.0, da);
    hi += std::max(0.0, da);
  }
  // like the renderer: depth of slice k = first + k * spacing, up to the farthest corner inclusive
  std::vector<double> cs;
  for (uint64_t k = 0;; ++k) {
    double c = lo + (phase + double(k));
    if (c > hi + 1e-9) break;
    cs.push_back(c);
  }
  return cs;
}

double paper_framing_phase(uint32_t N, Vec3 d) {
  // first slice at depth(centre) - (N-1)/2, nearest corner at depth(centre) - (N-1)/2 * |d|_1
  double offset = (N - 1.0) / 2 * (std::fabs(d.x) + std::fabs(d.y) + std::fabs(d.z) - 1);
  double f = offset - std::floor(offset);
  if (f > 1 - 1e-9) f = 0;
  return f < 1e-9 ? 0 : f;
}

const char* criterion_name(BankCriterion c) { return c == BankCriterion::kOneBank ? "one-bank" : "two-banks"; }

BankCriterion parse_criterion(const std::string& s) {
  if (s == "two-banks") return BankCriterion::kTwoBanks;
  if (s == "one-bank") return BankCriterion::kOneBank;
  throw Error("", "--criterion", "unknown criterion '" + s + "' (valid: one-bank, two-banks)");
}

uint64_t bound_unit_voxels(const BankBoundOptions& o) {
  return o.segment_rows ? uint64_t(o.volume_edge) * o.segment_rows * o.subcube_edge
                        : uint64_t(o.volume_edge) * o.volume_edge * o.subcube_edge;
}

const char* bound_unit_name(const BankBoundOptions& o) { return o.segment_rows ? "N*S_z*n" : "N^2*n"; }

std::string fill_rule_name(const BankBoundOptions& o) {
  return o.lookahead < 0 ? "BANK_SPACE" : "FIXED_UNITS:" + std::to_string(o.lookahead);
}

uint64_t WorkUnitSets::largest() const {
  uint64_t m = 0;
  for (size_t w = 0; w + 1 < offsets.size(); ++w) m = std::max(m, offsets[w + 1] - offsets[w]);
  return m;
}

void validate_bank_bound_options(const BankBoundOptions& o) {
  const std::string place = "bank-bound";
  if (o.subcube_edge < 2 || o.subcube_edge % 2) throw Error("", "--n", "sub-cube edge must be even and >= 2");
  if (o.volume_edge < o.subcube_edge || o.volume_edge % o.subcube_edge)
    throw Error("", "--volume-edge", "volume edge must be a multiple of the sub-cube edge n");
  if (o.volume_edge / o.subcube_edge > 2048) throw Error("", "--volume-edge", "more than 2048 sub-cubes per axis");
  // two banks (one readable, one writable) are valid for the assignment model (MODEL.md §4-§5: R = B - 1
  // readable banks) and what replay accepts; one bank cannot be read while it is filled
  if (o.banks < 2) throw Error("", "--banks", "need at least 2 banks (one readable, one writable)");
  if (o.slice_phases.empty() && !o.paper_phase) throw Error("", "--phases", "no slice phase to try");
  for (double p : o.slice_phases)
    if (!(p >= 0 && p < 1)) throw Error("", "--phases", "slice phases must be in [0, 1) voxels");
  for (double f : o.fov_deg)
    if (f < 0 || f >= 170) throw Error("", "--perspective", "field of view must be in [0, 170) degrees");
  if (o.eye_distance <= 0.87) throw Error("", "--eye-distance", "the eye must be outside the volume (> 0.87 edges)");
}

std::vector<ViewCase> bank_bound_views(const BankBoundOptions& o) {
  std::vector<std::pair<std::string, Vec3>> dirs = {
      {"axis-x", {1, 0, 0}}, {"axis-y", {0, 1, 0}}, {"axis-z", {0, 0, 1}}};
  // DESIGN §2.4's worst case z = x + y - N/2 has normal (1,1,-1)/sqrt3; its symmetric variants are
  // the other body diagonals (opposite directions slice the same planes in reverse order).
  const int signs[4][3] = {{1, 1, -1}, {1, -1, 1}, {-1, 1, 1}, {1, 1, 1}};
  for (auto& s : signs) {
    char name[40];
    std::snprintf(name, sizeof name, "diagonal(%d,%d,%d)", s[0], s[1], s[2]);
    dirs.emplace_back(name, normalized(Vec3{double(s[0]), double(s[1]), double(s[2])}));
  }
  dirs.emplace_back("face(1,1,0)", normalized(Vec3{1, 1, 0}));
  dirs.emplace_back("face(1,0,1)", normalized(Vec3{1, 0, 1}));
  dirs.emplace_back("face(0,1,1)", normalized(Vec3{0, 1, 1}));
  // Fibonacci points on the upper hemisphere: quasi-uniform, deterministic
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (uint32_t i = 0; i < o.fibonacci_directions; ++i) {
    double z = 1 - (i + 0.5) / o.fibonacci_directions;
    double r = std::sqrt(std::max(0.0, 1 - z * z));
    dirs.emplace_back("fibonacci-" + std::to_string(i), normalized(Vec3{r * std::cos(i * golden), r * std::sin(i * golden), z}));
  }
  std::vector<ViewCase> views;
  for (double fov : o.fov_deg)
    for (auto& [name, d] : dirs) {
      std::vector<std::pair<double, bool>> phases;
      for (double p : o.slice_phases) phases.emplace_back(p, false);
      if (o.paper_phase) {
        double pp = paper_framing_phase(o.volume_edge, d);
        bool listed = false;
        for (double p : o.slice_phases) listed |= std::fabs(p - pp) < 1e-6;
        if (!listed) phases.emplace_back(pp, true);
      }
      for (auto [phase, paper] : phases) {
        ViewCase v{name, d, fov, o.eye_distance, phase, paper};
        if (fov > 0) v.name += "@fov" + format_number(fov);
        v.name += "+" + format_number(phase, 4) + (paper ? "(paper)" : "");
        views.push_back(v);
      }
    }
  return views;
}

WorkUnitSets scan_convert(const BankBoundOptions& o, const ViewCase& view) {
  check_view(view);
  const Grid g{o.volume_edge, o.subcube_edge, o.volume_edge / o.subcube_edge};
  const Vec3 d = view.dir;
  const ImageAxes ax = image_axes(d);
  int a = 0;  // dominant axis: the plane crosses each column along it in one interval
  for (int i = 1; i < 3; ++i)
    if (std::fabs(comp(d, i)) > std::fabs(comp(d, a))) a = i;
  const int b1 = (a + 1) % 3, b2 = (a + 2) % 3;
  const double da = comp(d, a), d1 = comp(d, b1), d2 = comp(d, b2);
  const double N1 = o.volume_edge - 1.0;
  const bool perspective = view.fov_deg > 0;
  const Vec3 centre{N1 / 2, N1 / 2, N1 / 2};
  const Vec3 eye = centre - (view.eye_distance * o.volume_edge) * d;
  const double tan_half = std::tan(view.fov_deg * M_PI / 360);
  const uint32_t S = o.segment_rows;
  double vmin = INFINITY, vmax = -INFINITY;
  for (int m = 0; m < 8; ++m) {
    double vv = dot(ax.v, Vec3{(m & 1) * N1, ((m >> 1) & 1) * N1, ((m >> 2) & 1) * N1});
    vmin = std::min(vmin, vv);
    vmax = std::max(vmax, vv);
  }
  const uint32_t segments = S ? uint32_t(std::floor((vmax - vmin) / S)) + 1 : 1;

  std::vector<double> cs = slice_depths(o.volume_edge, d, view.phase);
  // per slice, per segment: the ids (segment-major order is built at the end)
  std::vector<std::vector<std::vector<uint32_t>>> per(segments, std::vector<std::vector<uint32_t>>(cs.size()));
  std::vector<uint32_t> col;
  for (size_t s = 0; s < cs.size(); ++s) {
    const double c = cs[s];
    double depth = c - dot(d, eye);
    if (perspective && depth <= 0) continue;
    const double h = depth * tan_half;
    for (uint32_t i = 0; i < g.G; ++i) {
      double lo1 = std::max(0.0, double(i) * g.n - 1.0), hi1 = std::min(N1, double(i + 1) * g.n);
      for (uint32_t j = 0; j < g.G; ++j) {
        double lo2 = std::max(0.0, double(j) * g.n - 1.0), hi2 = std::min(N1, double(j + 1) * g.n);
        double mn = std::min(d1 * lo1, d1 * hi1) + std::min(d2 * lo2, d2 * hi2);
        double mx = std::max(d1 * lo1, d1 * hi1) + std::max(d2 * lo2, d2 * hi2);
        double zlo = (c - mx) / da, zhi = (c - mn) / da;
        if (da < 0) std::swap(zlo, zhi);
        zlo -= 1e-9, zhi += 1e-9;  // a touch counts, within rounding (as in enumerate_voxels)
        if (zhi < 0 || zlo > N1) continue;
        // sub-cube k's widened box along a is [k*n - 1, (k+1)*n]: it meets [zlo, zhi] for these k
        int64_t klo = std::max<int64_t>(0, int64_t(std::ceil(zlo / g.n - 1)));
        int64_t khi = std::min<int64_t>(g.G - 1, int64_t(std::floor((zhi + 1) / g.n)));
        for (int64_t k = klo; k <= khi; ++k) {
          uint32_t c3[3];
          c3[a] = uint32_t(k);
          c3[b1] = i;
          c3[b2] = j;
          uint32_t id = g.id(c3[0], c3[1], c3[2]);
          if (!perspective && !S) {
            per[0][s].push_back(id);
            continue;
          }
          Box box = g.widened(c3[0], c3[1], c3[2]);
          double lo, hi;
          if (perspective) {
            // the frustum's square cross-section, tested per image axis (a conservative superset)
            if (!plane_box_range(d, c, box, ax.u, &lo, &hi)) continue;
            double eu = dot(ax.u, eye);
            if (hi < eu - h || lo > eu + h) continue;
            plane_box_range(d, c, box, ax.v, &lo, &hi);
            double ev = dot(ax.v, eye);
            if (hi < ev - h || lo > ev + h) continue;
          }
          if (!S) {
            per[0][s].push_back(id);
            continue;
          }
          if (!plane_box_range(d, c, box, ax.v, &lo, &hi)) continue;
          int64_t g0 = std::max<int64_t>(0, int64_t(std::floor((lo - vmin) / S)));
          int64_t g1 = std::min<int64_t>(segments - 1, int64_t(std::floor((hi - vmin) / S)));
          for (int64_t sg = g0; sg <= g1; ++sg) per[sg][s].push_back(id);
        }
      }
    }
  }
  WorkUnitSets out;
  for (auto& seg : per)
    for (auto& ids : seg) {
      if (ids.empty()) continue;  // empty work units are skipped (MODEL §1)
      sort_prefetch_order(g, ax, ids.data(), ids.data() + ids.size());
      out.ids.insert(out.ids.end(), ids.begin(), ids.end());
      out.offsets.push_back(out.ids.size());
      std::vector<uint32_t>().swap(ids);
    }
  return out;
}

WorkUnitSets enumerate_voxels(const BankBoundOptions& o, const ViewCase& view) {
  check_view(view);
  if (o.segment_rows || view.fov_deg > 0)
    throw Error("", "enumerate_voxels", "the brute force covers whole orthographic slices only");
  const Grid g{o.volume_edge, o.subcube_edge, o.volume_edge / o.subcube_edge};
  const Vec3 d = view.dir;
  const ImageAxes ax = image_axes(d);
  const double neg = std::min(0.0, d.x) + std::min(0.0, d.y) + std::min(0.0, d.z);
  const double pos = std::max(0.0, d.x) + std::max(0.0, d.y) + std::max(0.0, d.z);
  WorkUnitSets out;
  std::vector<char> mark(size_t(g.G) * g.G * g.G);
  for (double c : slice_depths(o.volume_edge, d, view.phase)) {
    std::vector<uint32_t> ids;
    std::fill(mark.begin(), mark.end(), 0);
    const uint32_t last = o.volume_edge - 2;  // base voxel b: its footprint b..b+1 stays inside
    for (uint32_t z = 0; z <= last; ++z)
      for (uint32_t y = 0; y <= last; ++y)
        for (uint32_t x = 0; x <= last; ++x) {
          double base = d.x * x + d.y * y + d.z * z;
          // the plane misses the cell [b, b+1]^3 (a touch counts: within rounding, as at phase 0 the
          // first plane touches the nearest corner)
          if (c < base + neg - 1e-9 || c > base + pos + 1e-9) continue;
          for (int m = 0; m < 8; ++m) {
            uint32_t id = g.id((x + (m & 1)) / g.n, (y + ((m >> 1) & 1)) / g.n, (z + ((m >> 2) & 1)) / g.n);
            if (!mark[id]) {
              mark[id] = 1;
              ids.push_back(id);
            }
          }
        }
    if (ids.empty()) continue;
    sort_prefetch_order(g, ax, ids.data(), ids.data() + ids.size());
    out.ids.insert(out.ids.end(), ids.begin(), ids.end());
    out.offsets.push_back(out.ids.size());
  }
  return out;
}

AssignmentResult simulate_assignment(const WorkUnitSets& sets, uint64_t subcube_count, uint64_t slots,
                                     uint32_t banks, int lookahead) {
  const int64_t R = banks - 1;  // readable banks
  std::vector<int64_t> gen_of(subcube_count, -1);
  int64_t open = -1;      // newest opened generation (bank = gen mod B)
  uint64_t used = 0;      // slots used in it
  bool closed = true;     // no fill may go into `open` any more
  AssignmentResult res;
  const size_t W = sets.units();
  std::vector<int64_t> newest(W, -1);  // M(w): newest generation unit w reads

  auto valid = [&](uint32_t id) { return gen_of[id] >= 0 && gen_of[id] > open - int64_t(banks); };
  auto process = [&](size_t w) {
    const uint32_t* first = sets.ids.data() + sets.offsets[w];
    const uint32_t* last = sets.ids.data() + sets.offsets[w + 1];
    const bool fresh = closed || used == slots;
    const int64_t fill_gen = fresh ? open + 1 : open;  // where the next fill goes
    const uint64_t fill_used = fresh ? 0 : used;
    int64_t M = -1;
    bool any_invalid = false;
    for (const uint32_t* p = first; p != last; ++p) {
      if (valid(*p)) M = std::max(M, gen_of[*p]);
      else any_invalid = true;
    }
    if (any_invalid) M = fill_gen;
    // MODEL §5 step 2: residents must still be readable when w is rendered; iterate to a fixed point
    uint64_t fresh_fills = 0;
    for (;;) {
      fresh_fills = 0;
      int64_t newest_resident = -1;
      for (const uint32_t* p = first; p != last; ++p) {
        if (valid(*p) && gen_of[*p] >= M - R + 1) newest_resident = std::max(newest_resident, gen_of[*p]);
        else ++fresh_fills;
      }
      int64_t last_fill_gen = fresh_fills ? fill_gen + int64_t((fill_used + fresh_fills - 1) / slots) : -1;
      int64_t next = std::max(newest_resident, last_fill_gen);
      if (next <= M) break;
      M = next;
    }
    if (fresh_fills && M - fill_gen + 1 > R && res.fits) {
      res.fits = false;
      res.first_failing_unit = w;
    }
    newest[w] = M;
    for (const uint32_t* p = first; p != last; ++p) {
      if (valid(*p) && gen_of[*p] >= M - R + 1) continue;
      if (closed || used == slots) {
        ++open;
        used = 0;
        closed = false;
        ++res.generations;
      }
      gen_of[*p] = open;
      ++used;
      ++res.fills;
    }
  };
  if (lookahead < 0) {
    for (size_t w = 0; w < W; ++w) process(w);
    return res;
  }
  // the prefetcher runs `lookahead` units ahead; the renderer reaching unit r rotates the open bank
  // to readable (closing it) when r reads it
  size_t processed = 0;
  for (size_t r = 0; r < W; ++r) {
    while (processed < W && processed <= r + size_t(lookahead)) process(processed++);
    if (newest[r] == open) closed = true;
  }
  return res;
}

ViewBound bound_for_view(const BankBoundOptions& o, const WorkUnitSets& sets, const ViewCase& view) {
  const uint64_t G = o.volume_edge / o.subcube_edge;
  const uint64_t count = G * G * G;
  const uint32_t R = o.banks - 1;
  ViewBound vb;
  vb.view = view;
  vb.work_units = sets.units();
  vb.largest_unit = sets.largest();
  if (vb.largest_unit == 0) return vb;
  if (o.criterion == BankCriterion::kOneBank) {
    // a bank of S slots holds every unit's whole Need set iff S >= the largest set: no search. The
    // two-bank assignment at that size is simulated for its fill count, and must fit (it is the
    // looser criterion).
    vb.min_slots = vb.largest_unit;
    AssignmentResult a = simulate_assignment(sets, count, vb.min_slots, o.banks, o.lookahead);
    if (!a.fits)
      throw Error("", "bank-bound " + view.name, "the two-bank assignment does not fit at the one-bank bound (" +
                                                     std::to_string(vb.min_slots) + " sub-cubes): internal error");
    vb.fills_at_bound = a.fills;
    return vb;
  }
  auto fits = [&](uint64_t slots) { return simulate_assignment(sets, count, slots, o.banks, o.lookahead).fits; };
  // no bank below largest/R can hold the largest unit; with R >= 2 a bank of `largest` always suffices
  // (its fills span at most two banks, and residents outside them are refetched). With R = 1 a unit's
  // fills must all land in one bank, so the upper end is found by doubling (a bank of every sub-cube
  // of the volume fits: nothing is ever refilled).
  uint64_t lo = (vb.largest_unit + R - 1) / R, hi = vb.largest_unit;
  if (R == 1) {
    while (hi < count && !fits(hi)) {
      lo = hi + 1;
      hi = std::min(count, hi * 2);
    }
  }
  if (o.exhaustive) {
    uint64_t s = lo;
    while (s < hi && !fits(s)) ++s;
    vb.min_slots = s;
  } else {
    while (lo < hi) {
      uint64_t mid = lo + (hi - lo) / 2;
      if (fits(mid)) hi = mid;
      else lo = mid + 1;
    }
    vb.min_slots = lo;
    // the search assumes monotonicity: check that a window of sizes just below the bound fails (4
    // sizes: with 4-5 slice phases per direction the window is a large share of the run time)
    for (uint64_t s = vb.min_slots > 4 ? vb.min_slots - 4 : 1; s < vb.min_slots; ++s)
      if (s >= (vb.largest_unit + R - 1) / R && fits(s)) vb.monotone_near_bound = false;
  }
  vb.fills_at_bound = simulate_assignment(sets, count, vb.min_slots, o.banks, o.lookahead).fills;
  return vb;
}

uint64_t analytic_bank_voxels(uint32_t N, uint32_t n, uint32_t S) {
  const uint64_t slice = uint64_t(N) * N * 4 * n;
  // A segment is part of a slice, so its bound never exceeds the slice's: 3nNS passes 4nN^2 once
  // S > 4N/3 (segments taller than the volume, i.e. whole slices).
  return S ? std::min(uint64_t(3) * n * N * S, slice) : slice;
}

BankBoundResult find_bank_bound(const BankBoundOptions& o) {
  validate_bank_bound_options(o);
  BankBoundResult r;
  r.options = o;
  std::vector<ViewCase> views = bank_bound_views(o);
  r.views.resize(views.size());
  parallel_for(views.size(), o.threads,
               [&](size_t i) { r.views[i] = bound_for_view(o, scan_convert(o, views[i]), views[i]); });
  const uint64_t n3 = uint64_t(o.subcube_edge) * o.subcube_edge * o.subcube_edge;
  for (size_t i = 0; i < r.views.size(); ++i) {
    if (r.views[i].min_slots > r.views[r.worst].min_slots) r.worst = i;
    r.largest_unit = std::max(r.largest_unit, r.views[i].largest_unit);
  }
  // Each view's search returned a size that fits that view, but the fit need not be monotonic in the
  // bank size, so the largest of them must be checked against every view (and raised until it fits).
  uint64_t bound = r.views.empty() ? 0 : r.views[r.worst].min_slots;
  const uint64_t G = o.volume_edge / o.subcube_edge;
  // (one-bank: the largest set over all views holds every view's sets, nothing to verify)
  for (bool raised = o.criterion == BankCriterion::kTwoBanks; raised && bound;) {
    raised = false;
    std::atomic<uint64_t> needed{bound};
    parallel_for(views.size(), o.threads, [&](size_t i) {
      WorkUnitSets sets = scan_convert(o, views[i]);
      uint64_t s = needed.load();
      while (!simulate_assignment(sets, G * G * G, s, o.banks, o.lookahead).fits) ++s;
      for (uint64_t cur = needed.load(); s > cur && !needed.compare_exchange_weak(cur, s);) {}
    });
    if (needed.load() != bound) {
      bound = needed.load();
      r.raised_for_all_views = true;
      raised = true;
    }
  }
  r.bound_voxels = bound * n3;
  r.analytic_voxels = analytic_bank_voxels(o.volume_edge, o.subcube_edge, o.segment_rows);
  r.ratio = double(r.bound_voxels) / double(r.analytic_voxels);
  return r;
}

}  // namespace volmem::analysis
