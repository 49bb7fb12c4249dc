// Geometric prefetcher (DESIGN §2.4): scan-converts the part of the slice plane a work unit covers
// onto the sub-cube grid — a generalised polygon fill — clipped to the view rectangle and the volume
// and widened by the 2x2x2 interpolation footprint. It sees only the frame's SliceGeometry, never the
// recorded accesses, so it is what the hardware's software prefetcher could compute.
//
// Sample (c, v) of slice s lies at eye + d (view_dir + px u + py v) in perspective, or at
// eye + d view_dir + px u + py v in parallel projection, with d = first_slice_depth + s spacing,
// px = ((2c+1)/W - 1) tan_x (or half_w), py = (1 - (2v+1)/H) tan_y (or half_h) (tracegen/render_core).
// So a slice lies on the plane dot(p - eye, view_dir) = d. For every column of sub-cubes along the
// plane's dominant axis a, the plane's a-range over the column (widened by one voxel for the
// footprint) gives the sub-cubes of that column; the column is kept if its piece of plane overlaps
// the work unit's rectangle of samples.
#include <algorithm>
#include <bit>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <vector>

#include "models.h"
#include "status.h"

namespace volmem::replay {

namespace {

struct Plane {
  double eye[3], dir[3], u[3], v[3];
  double tan_x = 0, tan_y = 0, half_w = 0, half_h = 0;
  bool perspective = false;
  uint32_t W = 0, H = 0;
  double depth0 = 0, spacing = 1;
};

double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Plane plane_from(const pb::SliceGeometry& g) {
  auto vec = [&](const google::protobuf::RepeatedField<double>& f, double* out, const char* name) {
    if (f.size() != 3) throw Error("", "slice geometry", std::string("geometric prefetch needs ") + name + " (3 values)");
    for (int i = 0; i < 3; ++i) out[i] = f[i];
  };
  Plane p;
  vec(g.eye(), p.eye, "eye");
  vec(g.view_dir(), p.dir, "view_dir");
  vec(g.u_axis(), p.u, "u_axis");
  vec(g.v_axis(), p.v, "v_axis");
  p.W = g.grid_width();
  p.H = g.grid_height();
  if (p.W == 0 || p.H == 0) throw Error("", "slice geometry", "geometric prefetch needs grid_width/grid_height");
  p.perspective = g.perspective();
  const double aspect = double(p.W) / double(p.H);
  p.tan_y = g.tan_half_fov();
  p.tan_x = p.tan_y * aspect;
  p.half_w = g.parallel_half_width();
  p.half_h = p.half_w / aspect;
  p.depth0 = g.first_slice_depth();
  p.spacing = g.slice_spacing();
  return p;
}

// floor(x) as an integer sort key; projections far outside the image (grazing planes) saturate.
int64_t grid_key(double x) {
  constexpr double kLimit = 1e15;
  return x > -kLimit ? (x < kLimit ? int64_t(std::floor(x)) : int64_t(kLimit)) : -int64_t(kLimit);
}

// Appends the ids of v to *out in (row, col, id) order. Rows span little more than the image height,
// so a counting sort by row followed by small per-row sorts replaces one large comparison sort (this
// runs per work unit over tens of thousands of sub-cubes on a 512^3 volume). Within a row the sort key
// (col, id) is packed into one integer, (col - col_lo) << id_bits | id, when it fits in 64 bits (it
// always does for a grid of fewer than 2^40 sub-cubes and an image narrower than 2^24 columns), so the
// per-row sorts compare and move 8-byte integers (insertion sort for the short rows a slice has)
// instead of 24-byte records through a two-field comparator; otherwise the records are sorted as such.
template <class Keyed>
void append_sorted_ids(std::vector<Keyed>& v, std::vector<Keyed>& sorted, std::vector<uint64_t>& packed,
                       std::vector<uint32_t>& start, std::vector<uint32_t>& next, std::vector<uint64_t>* out) {
  if (v.empty()) return;
  int64_t lo = v[0].row, hi = v[0].row, col_lo = v[0].col, col_hi = v[0].col;
  uint64_t id_max = 0;
  for (const Keyed& k : v) {
    lo = std::min(lo, k.row), hi = std::max(hi, k.row);
    col_lo = std::min(col_lo, k.col), col_hi = std::max(col_hi, k.col);
    id_max = std::max(id_max, k.id);
  }
  const auto by_col = [](const Keyed& x, const Keyed& y) { return x.col != y.col ? x.col < y.col : x.id < y.id; };
  auto append = [&](const std::vector<Keyed>& in) {
    const size_t at = out->size();
    out->resize(at + in.size());
    uint64_t* ids = out->data() + at;
    for (const Keyed& k : in) *ids++ = k.id;
  };
  if (uint64_t(hi - lo) >= 4 * v.size() + 1024) {  // far-spread rows (extreme geometry): plain sort
    std::sort(v.begin(), v.end(), [&](const Keyed& x, const Keyed& y) { return x.row != y.row ? x.row < y.row : by_col(x, y); });
    return append(v);
  }
  start.assign(size_t(hi - lo) + 2, 0);
  for (const Keyed& k : v) ++start[size_t(k.row - lo) + 1];
  for (size_t r = 1; r < start.size(); ++r) start[r] += start[r - 1];
  next.assign(start.begin(), start.end() - 1);
  const uint32_t id_bits = uint32_t(std::bit_width(id_max));
  const uint64_t col_span = uint64_t(col_hi - col_lo);  // col_hi >= col_lo; saturated keys stay below 2^51
  if (id_bits >= 64 || std::bit_width(col_span) > 64 - id_bits) {
    sorted.resize(v.size());
    for (const Keyed& k : v) sorted[next[size_t(k.row - lo)]++] = k;
    for (size_t r = 0; r + 1 < start.size(); ++r) std::sort(sorted.begin() + start[r], sorted.begin() + start[r + 1], by_col);
    return append(sorted);
  }
  packed.resize(v.size());
  uint64_t* const pk = packed.data();
  for (const Keyed& k : v) pk[next[size_t(k.row - lo)]++] = uint64_t(k.col - col_lo) << id_bits | k.id;
  for (size_t r = 0; r + 1 < start.size(); ++r) {
    uint64_t* const b = pk + start[r];
    const size_t n = start[r + 1] - start[r];
    if (n > 32) {
      std::sort(b, b + n);
      continue;
    }
    for (size_t i = 1; i < n; ++i) {
      const uint64_t x = b[i];
      size_t j = i;
      for (; j > 0 && b[j - 1] > x; --j) b[j] = b[j - 1];
      b[j] = x;
    }
  }
  const uint64_t id_mask = id_bits == 0 ? 0 : ~uint64_t{0} >> (64 - id_bits);
  const size_t at = out->size();
  out->resize(at + v.size());
  uint64_t* ids = out->data() + at;
  for (size_t i = 0; i < v.size(); ++i) ids[i] = pk[i] & id_mask;
}

// The columns [lo, hi) per plane axis (b, c) that can pass the overlap test of geometric_need():
// those near the (b, c) shadow of the widened rectangle's corners. A kept column's corner points lie
// in the plane within their own diameter (at most sqrt(6) (n + 2) voxels, since |dir_a| >= 1/sqrt(3))
// of that rectangle, so that margin loses none. Needs an orthonormal frame; else the whole grid.
struct ColumnRange {
  uint32_t lo[2], hi[2];
};
ColumnRange column_range(const GridInfo& grid, const Plane& P, double d, double scale, int b, int c,
                         const double (&u_range)[2], const double (&v_range)[2]) {
  ColumnRange r{{0, 0}, {grid.grid[b], grid.grid[c]}};
  const double tol = 1e-9;
  const bool orthonormal = std::fabs(dot3(P.u, P.u) - 1) < tol && std::fabs(dot3(P.v, P.v) - 1) < tol &&
                           std::fabs(dot3(P.dir, P.dir) - 1) < tol && std::fabs(dot3(P.u, P.v)) < tol &&
                           std::fabs(dot3(P.u, P.dir)) < tol && std::fabs(dot3(P.v, P.dir)) < tol;
  if (!orthonormal || !(scale > 0) || !std::isfinite(d)) return r;
  const double to_voxels = 1.0 / scale;  // plane units -> voxels (d in perspective)
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (double U : u_range)
    for (double V : v_range) {
      const int axes[2] = {b, c};
      for (int k = 0; k < 2; ++k) {
        const int i = axes[k];
        const double p = P.eye[i] + d * P.dir[i] + U * to_voxels * P.u[i] + V * to_voxels * P.v[i];
        lo[k] = std::min(lo[k], p);
        hi[k] = std::max(hi[k], p);
      }
    }
  const double n = grid.n, margin = 2.5 * (n + 2) + 2;
  for (int k = 0; k < 2; ++k) {
    const uint32_t cells = k == 0 ? grid.grid[b] : grid.grid[c];
    const double first = std::floor((lo[k] - margin) / n), last = std::floor((hi[k] + margin) / n) + 1;
    if (!std::isfinite(first) || !std::isfinite(last)) continue;
    r.lo[k] = uint32_t(std::clamp(first, 0.0, double(cells)));
    r.hi[k] = uint32_t(std::clamp(last, 0.0, double(cells)));
  }
  return r;
}

// One slice's scan set-up: the plane, the work unit's widened rectangle and the axes.
struct Scan {
  Plane P;
  double d = 0, h = 0, sx = 0, sy = 0, u_lo = 0, u_hi = 0, v_lo = 0, v_hi = 0, scale = 1, slack = 0;
  int a = 0, b = 1, c = 2;
  double n = 1;
  static constexpr double kEps = 1e-3;
};

struct Keyed {
  int64_t row, col;  // grid row and column where the sub-cube's centre projects (floored)
  uint64_t id;
};

Scan scan_setup(const GridInfo& grid, const pb::SliceGeometry& geometry, uint32_t slice, uint32_t v_begin,
                uint32_t v_end) {
  Scan s;
  s.P = plane_from(geometry);
  const Plane& P = s.P;
  s.d = P.depth0 + double(slice) * P.spacing;
  s.h = s.d + dot3(P.eye, P.dir);  // plane: dot(p, dir) = h
  // Rectangle of sample positions in plane coordinates (U, V) = dot(p - eye, u|v) [/ d in perspective].
  s.sx = P.perspective ? P.tan_x : P.half_w, s.sy = P.perspective ? P.tan_y : P.half_h;
  s.u_lo = (1.0 / P.W - 1) * s.sx, s.u_hi = (1 - 1.0 / P.W) * s.sx;
  s.v_hi = (1 - (2.0 * v_begin + 1) / P.H) * s.sy, s.v_lo = (1 - (2.0 * v_end - 1) / P.H) * s.sy;
  s.scale = P.perspective ? 1.0 / s.d : 1.0;
  // The rectangle widened by a bit more than the footprint (one voxel each way, in plane units).
  s.slack = 1.5 * s.scale + 1e-9;
  // Dominant axis a of the plane normal; b, c the other two.
  for (int i = 1; i < 3; ++i)
    if (std::fabs(P.dir[i]) > std::fabs(P.dir[s.a])) s.a = i;
  s.b = (s.a + 1) % 3, s.c = (s.a + 2) % 3;
  s.n = grid.n;
  return s;
}

uint64_t subcube_id(const GridInfo& grid, const uint32_t idx[3]) {
  return idx[0] + uint64_t(grid.grid[0]) * (idx[1] + uint64_t(grid.grid[1]) * idx[2]);
}

// The grid row and column where sub-cube idx's centre projects: the definition of the Need order.
Keyed centre_key(const GridInfo& grid, const Scan& s, const uint32_t idx[3]) {
  double centre[3];
  for (int i = 0; i < 3; ++i) centre[i] = (idx[i] + 0.5) * s.n - s.P.eye[i];
  const double U = dot3(centre, s.P.u) * s.scale, V = dot3(centre, s.P.v) * s.scale;
  const double row = (1 - V / s.sy) * s.P.H / 2, col = (U / s.sx + 1) * s.P.W / 2;
  return {grid_key(row), grid_key(col), subcube_id(grid, idx)};
}

// Column (ib, ic) of sub-cubes along the dominant axis a, by definition: the plane's a-range over the
// column widened by the footprint, kept if the column's piece of plane overlaps the rectangle.
void exact_column(const GridInfo& grid, const Scan& s, uint32_t ib, uint32_t ic, std::vector<Keyed>& found) {
  const Plane& P = s.P;
  const int a = s.a, b = s.b, c = s.c;
  const double n = s.n, eps = Scan::kEps;
  // samples whose base floor(p_b) reaches sub-cube ib: p_b in [ib n - 1, (ib+1) n)
  const double b0 = ib * n - 1 - eps, b1 = (ib + 1) * n + eps;
  const double c0 = ic * n - 1 - eps, c1 = (ic + 1) * n + eps;
  double amin = 1e300, amax = -1e300, umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (int k = 0; k < 4; ++k) {
    double p[3];
    p[b] = (k & 1) ? b1 : b0;
    p[c] = (k & 2) ? c1 : c0;
    p[a] = (s.h - P.dir[b] * p[b] - P.dir[c] * p[c]) / P.dir[a];
    amin = std::min(amin, p[a]);
    amax = std::max(amax, p[a]);
    const double rel[3] = {p[0] - P.eye[0], p[1] - P.eye[1], p[2] - P.eye[2]};
    const double U = dot3(rel, P.u) * s.scale, V = dot3(rel, P.v) * s.scale;
    umin = std::min(umin, U);
    umax = std::max(umax, U);
    vmin = std::min(vmin, V);
    vmax = std::max(vmax, V);
  }
  if (umax < s.u_lo - s.slack || umin > s.u_hi + s.slack || vmax < s.v_lo - s.slack || vmin > s.v_hi + s.slack) return;
  // voxel range along a reached by the footprint: floor(amin) .. floor(amax) + 1
  const double vox_lo = std::floor(amin - eps), vox_hi = std::floor(amax + eps) + 1;
  const double limit = double(grid.dims[a]) - 1;
  if (vox_hi < 0 || vox_lo > limit) return;
  const int64_t s_lo = int64_t(std::max(0.0, vox_lo) / n);
  const int64_t s_hi = std::min<int64_t>(int64_t(std::min(limit, vox_hi) / n), grid.grid[a] - 1);
  uint32_t idx[3];
  for (int64_t ia = s_lo; ia <= s_hi; ++ia) {
    idx[a] = uint32_t(ia);
    idx[b] = ib;
    idx[c] = ic;
    found.push_back(centre_key(grid, s, idx));
  }
}

// q0 + qb p_b + qc p_c: a quantity of the scan as an affine function of the plane point's b and c
// coordinates (p_a solved from the plane equation).
struct Affine {
  double q0 = 0, qb = 0, qc = 0;
  double at(double pb, double pc) const { return q0 + qb * pb + qc * pc; }
};

// The same scan as exact_column over a range of columns, with every quantity evaluated as an affine
// function of (ib, ic, ia) instead of from the four corners and the centre — several times fewer
// operations. Its results are exact_column's, bit for bit: each decision (the overlap test, the floors
// of the a-range, the floors of the centre's row and column) is taken from the affine value only when
// that value lies farther than `tol` from the decision's threshold, tol being far above the rounding
// difference between the two evaluations (1e-9 of the magnitudes involved against ~1e-15); otherwise
// the column, or the centre, is evaluated by the definition. tests/replay/replay_test.cpp
// (RestrictedScanEqualsTheWholeGridScan) compares both on axis-aligned, grazing and random views.
class AffineScan {
 public:
  AffineScan(const GridInfo& grid, const Scan& s) : grid_(grid), s_(s) {
    const Plane& P = s.P;
    const int a = s.a, b = s.b, c = s.c;
    // p_a = h/dir_a - (dir_b/dir_a) p_b - (dir_c/dir_a) p_c
    pa_ = {s.h / P.dir[a], -P.dir[b] / P.dir[a], -P.dir[c] / P.dir[a]};
    auto plane_coord = [&](const double* axis) {  // dot(p - eye, axis) * scale
      return Affine{((pa_.q0 - P.eye[a]) * axis[a] - P.eye[b] * axis[b] - P.eye[c] * axis[c]) * s.scale,
                    (axis[b] + pa_.qb * axis[a]) * s.scale, (axis[c] + pa_.qc * axis[a]) * s.scale};
    };
    U_ = plane_coord(P.u);
    V_ = plane_coord(P.v);
    const double n = s.n, eps = Scan::kEps;
    const double lo = -1 - eps, hi = n + eps;  // the corner offsets from ib n (and ic n)
    auto corner_range = [&](const Affine& q, double* min_off, double* max_off) {
      *min_off = std::min(q.qb * lo, q.qb * hi) + std::min(q.qc * lo, q.qc * hi);
      *max_off = std::max(q.qb * lo, q.qb * hi) + std::max(q.qc * lo, q.qc * hi);
    };
    corner_range(pa_, &a_off_[0], &a_off_[1]);
    corner_range(U_, &u_off_[0], &u_off_[1]);
    corner_range(V_, &v_off_[0], &v_off_[1]);
    // Centre of sub-cube (ia, ib, ic): row and column as affine functions of the three indices.
    double base[3];
    for (int i = 0; i < 3; ++i) base[i] = 0.5 * n - P.eye[i];
    const double rs = -double(P.H) / (2 * s.sy) * s.scale, cs = double(P.W) / (2 * s.sx) * s.scale;
    row0_ = P.H / 2.0 + rs * dot3(base, P.v);
    col0_ = P.W / 2.0 + cs * dot3(base, P.u);
    const int axes[3] = {a, b, c};  // row_[k], col_[k]: per unit of the index along axes[k]
    for (int k = 0; k < 3; ++k) row_[k] = rs * n * P.v[axes[k]], col_[k] = cs * n * P.u[axes[k]];
    // Tolerances: 1e-9 of the largest magnitude each evaluation meets over the grid. p_a never meets the
    // eye; U and V meet it as p - eye, scaled by `scale` (1/d in perspective) like everything else in
    // them, so the eye weighs |eye| * scale there: an unscaled |eye| made a far eye (1e5 voxels away) look
    // unsafe and sent every column to the definition.
    const double span_b = double(grid.grid[b]) * n + n + 2, span_c = double(grid.grid[c]) * n + n + 2;
    const double eye = std::fabs(P.eye[0]) + std::fabs(P.eye[1]) + std::fabs(P.eye[2]);
    auto tol_of = [&](const Affine& q, double eye_weight) {
      return 1e-9 * (1 + std::fabs(q.q0) + std::fabs(q.qb) * span_b + std::fabs(q.qc) * span_c + eye_weight +
                     std::fabs(s.h));
    };
    a_tol_ = tol_of(pa_, 0);
    uv_tol_ = std::max(tol_of(U_, eye * s.scale), tol_of(V_, eye * s.scale)) +
              1e-9 * (std::fabs(s.u_lo) + std::fabs(s.u_hi) + std::fabs(s.v_lo) + std::fabs(s.v_hi) + s.slack);
    const double span_a = double(grid.grid[a]) * n + n;
    key_tol_ = 1e-9 * (1 + std::fabs(row0_) + std::fabs(col0_) +
                       (std::fabs(row_[0]) + std::fabs(col_[0])) * span_a / n +
                       (std::fabs(row_[1]) + std::fabs(col_[1])) * span_b / n +
                       (std::fabs(row_[2]) + std::fabs(col_[2])) * span_c / n + P.H + P.W);
    usable_ = std::isfinite(a_tol_) && std::isfinite(uv_tol_) && std::isfinite(key_tol_) && key_tol_ < 1e-3 &&
              a_tol_ < 1e-4 && uv_tol_ < 1e-4;
  }
  bool usable() const { return usable_; }

  // The centre's row and column as affine functions of the grid indices (x, y, z), for the rank order:
  // row = row0 + sum_g row_per[g] idx[g], likewise col; key_tol as columns() uses it.
  void key_form(double* row0, double* col0, double (&row_per)[3], double (&col_per)[3], double* key_tol) const {
    *row0 = row0_, *col0 = col0_, *key_tol = key_tol_;
    const int axes[3] = {s_.a, s_.b, s_.c};
    for (int k = 0; k < 3; ++k) row_per[axes[k]] = row_[k], col_per[axes[k]] = col_[k];
  }
  // The floor of a key value when it is clear (true), as columns() takes it.
  static bool clear_floor(double x, double tol, int64_t* out) {
    if (!(std::fabs(x) < 1e14) || near_integer(x, tol)) return false;
    *out = int64_t(floor_of(x));
    return true;
  }

  // Columns (ib, ic), ic in [ic_lo, ic_hi): per column the overlap test and the a-range from the
  // affine values (a clear miss is rejected, an unsure decision goes to exact_column), then per
  // sub-cube of the range its centre's row and column (an unsure floor goes to centre_key). Each
  // quantity is Affine::at's expression in its order, q0 + qb pb being the left operand of + qc pc, so
  // computing it once per ib changes no bit (-ffp-contract=off); the scan's fields are held in locals
  // (per column they were reloaded after every push_back, whose stores the compiler cannot tell apart
  // from them). counts: one increment per decision (GeometricScanCounts, models.h).
  // kKeys false (parallel projection with a RankOrder): the sub-cubes' keys are not computed, each
  // listed id goes to mark(id) instead (an unsure column still goes to exact_column, into found).
  template <bool kKeys = true, class Mark = void (*)(uint64_t)>
  void columns(uint32_t ib, uint32_t ic_lo, uint32_t ic_hi, std::vector<Keyed>& found, GeometricScanCounts& counts,
               Mark mark = nullptr) const {
    const double n = s_.n, pb = ib * n;
    const double U_b = U_.q0 + U_.qb * pb, V_b = V_.q0 + V_.qb * pb, A_b = pa_.q0 + pa_.qb * pb;
    const double Uc = U_.qc, Vc = V_.qc, Ac = pa_.qc;
    const double u0 = u_off_[0], u1 = u_off_[1], v0 = v_off_[0], v1 = v_off_[1], a0 = a_off_[0], a1 = a_off_[1];
    const double t0 = s_.u_lo - s_.slack, t1 = s_.u_hi + s_.slack, t2 = s_.v_lo - s_.slack, t3 = s_.v_hi + s_.slack;
    const double uv_tol = uv_tol_, a_tol = a_tol_, key_tol = key_tol_, eps = Scan::kEps;
    const int a = s_.a;
    const double limit = double(grid_.dims[a]) - 1;
    const int64_t last_a = int64_t(uint32_t(grid_.grid[a] - 1));
    const double row_b = row0_ + row_[1] * ib, col_b = col0_ + col_[1] * ib;
    const double row_c = row_[2], col_c = col_[2], row_a = row_[0], col_a = col_[0];
    const uint64_t stride[3] = {1, uint64_t(grid_.grid[0]), uint64_t(grid_.grid[0]) * grid_.grid[1]};
    uint64_t aff = 0, exact = 0, k_aff = 0, k_exact = 0;
    // The overlap test's four margins of column ic, as the loop computes them.
    auto margins = [&](uint32_t ic, double* t) {
      const double pc = ic * n;
      const double U = U_b + Uc * pc, V = V_b + Vc * pc;
      const double umin = U + u0, umax = U + u1, vmin = V + v0, vmax = V + v1;
      t[0] = umax - t0, t[1] = t1 - umin, t[2] = vmax - t2, t[3] = t3 - vmin;
    };
    // [in_lo, in_hi): columns whose margins all clear 2 uv_tol, so that the test below finds each of them
    // neither out nor unsure: each margin is affine in ic, so the bound holds between two columns where
    // the computed margins hold it (rounding is ~1e-6 of uv_tol); the ends are found from the margins'
    // slopes, shrunk by one column, and checked.
    uint32_t in_lo = ic_lo, in_hi = ic_lo;
    if (ic_lo < ic_hi) {
      double t_lo[4], t_hi[4];
      margins(ic_lo, t_lo);
      margins(ic_hi - 1, t_hi);
      double lo = ic_lo, hi = double(ic_hi) - 1;  // candidate closed range
      for (int k = 0; k < 4 && lo <= hi; ++k) {
        const double slope = ic_hi - 1 > ic_lo ? (t_hi[k] - t_lo[k]) / (double(ic_hi - 1) - ic_lo) : 0;
        const double need = 2 * uv_tol;
        if (slope > 0) {
          lo = std::max(lo, std::ceil(ic_lo + (need - t_lo[k]) / slope) + 1);
        } else if (slope < 0) {
          hi = std::min(hi, std::floor(ic_lo + (need - t_lo[k]) / slope) - 1);
        } else if (!(t_lo[k] >= need)) {
          hi = lo - 1;
        }
      }
      if (std::isfinite(lo) && std::isfinite(hi) && lo <= hi) {
        const uint32_t a_end = uint32_t(lo), b_end = uint32_t(hi);
        double ta[4], tb[4];
        margins(a_end, ta);
        margins(b_end, tb);
        bool ok = true;
        for (int k = 0; k < 4; ++k)
          ok &= ta[k] >= 2 * uv_tol && tb[k] >= 2 * uv_tol && std::isfinite(ta[k]) && std::isfinite(tb[k]);
        if (ok) in_lo = a_end, in_hi = b_end + 1;
      }
    }
    const uint64_t id_b = uint64_t(ib) * stride[s_.b], stride_c = stride[s_.c];
    for (uint32_t ic = ic_lo; ic < ic_hi; ++ic) {
      const double pc = ic * n;
      bool unsure = false;
      if (ic - in_lo >= in_hi - in_lo) {  // outside [in_lo, in_hi): the test
        double t[4];
        margins(ic, t);
        bool out = false;
        for (double x : t) out |= x < -uv_tol, unsure |= std::fabs(x) <= uv_tol;
        if (out) {
          ++aff;
          continue;
        }
      }
      const double A = A_b + Ac * pc;
      const double lo_arg = A + a0 - eps, hi_arg = A + a1 + eps;
      if (unsure || !(std::fabs(lo_arg) < 1e14) || !(std::fabs(hi_arg) < 1e14) || near_integer(lo_arg, a_tol) ||
          near_integer(hi_arg, a_tol)) {
        ++exact;
        exact_column(grid_, s_, ib, ic, found);
        continue;
      }
      ++aff;
      const double vox_lo = floor_of(lo_arg), vox_hi = floor_of(hi_arg) + 1;
      if (vox_hi < 0 || vox_lo > limit) continue;
      const int64_t s_lo = int64_t(std::max(0.0, vox_lo) / n);
      const int64_t s_hi = std::min<int64_t>(int64_t(std::min(limit, vox_hi) / n), last_a);
      const uint64_t id_bc = id_b + ic * stride_c;  // subcube_id of (ib, ic, ia = 0)
      if constexpr (!kKeys) {
        for (int64_t ia = s_lo; ia <= s_hi; ++ia) mark(id_bc + uint64_t(ia) * stride[a]);
        continue;
      }
      const double row_bc = row_b + row_c * ic, col_bc = col_b + col_c * ic;
      uint32_t idx[3];
      idx[s_.b] = ib;
      idx[s_.c] = ic;
      for (int64_t ia = s_lo; ia <= s_hi; ++ia) {
        const double row = row_bc + row_a * double(ia), col = col_bc + col_a * double(ia);
        if (!(std::fabs(row) < 1e14) || !(std::fabs(col) < 1e14) || near_integer(row, key_tol) ||
            near_integer(col, key_tol)) {
          ++k_exact;
          idx[a] = uint32_t(ia);
          found.push_back(centre_key(grid_, s_, idx));
        } else {
          ++k_aff;
          found.push_back({int64_t(floor_of(row)), int64_t(floor_of(col)), id_bc + uint64_t(ia) * stride[a]});
        }
      }
    }
    counts.columns_affine += aff;
    counts.columns_exact += exact;
    counts.keys_affine += k_aff;
    counts.keys_exact += k_exact;
  }

 private:
  // floor(x) for |x| < 2^62 (every caller checks its range first) without a libm call: the same value
  // as std::floor, since the truncation of such an x is exact.
  static double floor_of(double x) {
    const double t = double(int64_t(x));
    return t > x ? t - 1 : t;
  }
  static bool near_integer(double x, double tol) {
    const double f = x - floor_of(x);
    return f <= tol || f >= 1 - tol;
  }

  const GridInfo& grid_;
  const Scan& s_;
  Affine pa_, U_, V_;
  double a_off_[2] = {0, 0}, u_off_[2] = {0, 0}, v_off_[2] = {0, 0};
  double row0_ = 0, col0_ = 0, row_[3] = {0, 0, 0}, col_[3] = {0, 0, 0};
  double a_tol_ = 0, uv_tol_ = 0, key_tol_ = 0;
  bool usable_ = false;
};

// The scan's buffers, kept from call to call by each thread (the prefetcher runs per work unit, on
// the cycle-loop thread or the generator thread): no allocation per work unit once they have grown.
struct ScanScratch {
  std::vector<Keyed> found, sorted;
  std::vector<uint64_t> packed;
  std::vector<uint32_t> start, next;
};

// Parallel projection: a sub-cube's centre key (row, col) is that of centre_key(), which depends on the
// frame's geometry but not on the slice (scale = 1, the eye, u, v and the image are the frame's), so the
// (row, col, id) order of every slice's list is one order of all sub-cubes. RankOrder holds it, built
// once per frame (one centre_key per sub-cube and one sort); a slice's list is then its sub-cubes
// marked in a bitset over their ranks and read back in rank order: no key and no sort per slice. The
// same list, bit for bit, as the keyed scan (tests/replay/replay_test.cpp,
// RestrictedScanEqualsTheWholeGridScan compares the prefetcher's lists with the whole-grid scan).
struct RankOrder {
  size_t count = 0;
  std::unique_ptr<uint32_t[]> rank;   // by sub-cube id
  std::unique_ptr<uint32_t[]> id_of;  // by rank
};
// Up to 2^23 sub-cubes (about 800^3 voxels at n = 4): 8 bytes per sub-cube kept for the frame (rank
// and id_of, 64 MiB at most) and 28 more while the order is built (keys and a counting-sort buffer;
// the frame's dense mapper takes 33 per sub-cube); larger grids keep the keyed scan.
constexpr uint64_t kRankOrderMaxSubcubes = uint64_t{1} << 23;

void build_rank_order(const GridInfo& grid, const pb::SliceGeometry& geometry, RankOrder* r) {
  const Scan s = scan_setup(grid, geometry, 0, 0, geometry.grid_height());
  const AffineScan fast(grid, s);
  const size_t count = size_t(grid.subcube_count());
  // Every sub-cube's key, by id: the affine value where its floor is clear (as columns() decides it;
  // evaluated as a sum of per-axis terms, which differs from columns()'s sum by rounding far below the
  // tolerance), else the definition. The arrays are filled completely: not value-initialised.
  std::unique_ptr<int64_t[]> rows(new int64_t[count]), cols(new int64_t[count]);
  int64_t row_lo = INT64_MAX, row_hi = INT64_MIN, col_lo = INT64_MAX, col_hi = INT64_MIN;
  {
    double row0 = 0, col0 = 0, row_per[3] = {0, 0, 0}, col_per[3] = {0, 0, 0}, tol = 0;
    fast.key_form(&row0, &col0, row_per, col_per, &tol);
    std::vector<double> row_x(grid.grid[0]), col_x(grid.grid[0]);
    for (uint32_t x = 0; x < grid.grid[0]; ++x) row_x[x] = row_per[0] * double(x), col_x[x] = col_per[0] * double(x);
    uint32_t idx[3];
    size_t id = 0;
    for (idx[2] = 0; idx[2] < grid.grid[2]; ++idx[2])
      for (idx[1] = 0; idx[1] < grid.grid[1]; ++idx[1]) {
        const double row_yz = row0 + row_per[1] * double(idx[1]) + row_per[2] * double(idx[2]);
        const double col_yz = col0 + col_per[1] * double(idx[1]) + col_per[2] * double(idx[2]);
        for (idx[0] = 0; idx[0] < grid.grid[0]; ++idx[0], ++id) {
          int64_t row, col;
          if (!fast.usable() || !AffineScan::clear_floor(row_yz + row_x[idx[0]], tol, &row) ||
              !AffineScan::clear_floor(col_yz + col_x[idx[0]], tol, &col)) {
            const Keyed k = centre_key(grid, s, idx);
            row = k.row, col = k.col;
          }
          rows[id] = row, cols[id] = col;
          row_lo = std::min(row_lo, row), row_hi = std::max(row_hi, row);
          col_lo = std::min(col_lo, col), col_hi = std::max(col_hi, col);
        }
      }
  }
  r->count = count;
  r->rank.reset(new uint32_t[count]);
  r->id_of.reset(new uint32_t[count]);
  if (count == 0) return;
  uint32_t* const id_of = r->id_of.get();
  const uint64_t spread_limit = 4 * uint64_t(count) + 1024;
  if (uint64_t(row_hi - row_lo) >= spread_limit || uint64_t(col_hi - col_lo) >= spread_limit) {
    // far-spread keys (extreme geometry): the keyed scan's sort
    std::vector<Keyed> all(count);
    for (size_t id = 0; id < count; ++id) all[id] = {rows[id], cols[id], id};
    ScanScratch scratch;
    std::vector<uint64_t> ids;
    append_sorted_ids(all, scratch.sorted, scratch.packed, scratch.start, scratch.next, &ids);
    for (size_t k = 0; k < count; ++k) id_of[k] = uint32_t(ids[k]);
  } else {
    // (row, col, id) order by two stable counting sorts of the ids in increasing order: by column,
    // then by row
    std::unique_ptr<uint32_t[]> by_col(new uint32_t[count]);
    std::vector<uint32_t> pos(size_t(std::max(row_hi - row_lo, col_hi - col_lo)) + 2);
    std::fill(pos.begin(), pos.begin() + (col_hi - col_lo) + 2, 0);
    for (size_t id = 0; id < count; ++id) ++pos[size_t(cols[id] - col_lo) + 1];
    for (size_t k = 1; k < size_t(col_hi - col_lo) + 2; ++k) pos[k] += pos[k - 1];
    for (size_t id = 0; id < count; ++id) by_col[pos[size_t(cols[id] - col_lo)]++] = uint32_t(id);
    std::fill(pos.begin(), pos.begin() + (row_hi - row_lo) + 2, 0);
    for (size_t id = 0; id < count; ++id) ++pos[size_t(rows[id] - row_lo) + 1];
    for (size_t k = 1; k < size_t(row_hi - row_lo) + 2; ++k) pos[k] += pos[k - 1];
    for (size_t k = 0; k < count; ++k) {
      const uint32_t id = by_col[k];
      id_of[pos[size_t(rows[id] - row_lo)]++] = id;
    }
  }
  uint32_t* const rank = r->rank.get();
  for (size_t k = 0; k < count; ++k) rank[id_of[k]] = uint32_t(k);
}

// scan_need's restricted scan for a parallel view, ordered through `order` (RankOrder).
void scan_need_ranked(const GridInfo& grid, const pb::SliceGeometry& geometry, const RankOrder& order,
                      uint32_t slice, uint32_t v_begin, uint32_t v_end, std::vector<uint64_t>* out) {
  if (v_begin >= v_end) return;
  const Scan s = scan_setup(grid, geometry, slice, v_begin, v_end);
  thread_local ScanScratch scratch;
  thread_local std::vector<uint64_t> bits;  // all clear between calls
  const size_t words = (order.count + 63) / 64;
  if (bits.size() < words) bits.assign(words, 0);
  uint64_t* const b = bits.data();
  const uint32_t* const rank = order.rank.get();
  uint32_t lo = UINT32_MAX, hi = 0;
  // The bits must be clear for this thread's next call also when this one throws (an allocation in
  // the scan or the output) after marking some.
  struct ClearIfUnwinding {
    uint64_t* b;
    const uint32_t &lo, &hi;
    int exceptions = std::uncaught_exceptions();
    ~ClearIfUnwinding() {
      if (std::uncaught_exceptions() > exceptions && lo <= hi) std::fill(b + (lo >> 6), b + (hi >> 6) + 1, uint64_t{0});
    }
  } clear_if_unwinding{b, lo, hi};
  size_t marked = 0;  // each sub-cube is met once (one column, one ia)
  auto mark = [b, rank, &lo, &hi, &marked](uint64_t id) {
    const uint32_t r = rank[id];
    b[r >> 6] |= uint64_t{1} << (r & 63);
    lo = std::min(lo, r), hi = std::max(hi, r);
    ++marked;
  };
  std::vector<Keyed>& found = scratch.found;
  found.clear();
  GeometricScanCounts counts;
  const ColumnRange cols = column_range(grid, s.P, s.d, s.scale, s.b, s.c, {s.u_lo - s.slack, s.u_hi + s.slack},
                                        {s.v_lo - s.slack, s.v_hi + s.slack});
  const AffineScan fast(grid, s);
  for (uint32_t ib = cols.lo[0]; ib < cols.hi[0]; ++ib) {
    if (fast.usable()) {
      fast.columns<false>(ib, cols.lo[1], cols.hi[1], found, counts, mark);
      continue;
    }
    for (uint32_t ic = cols.lo[1]; ic < cols.hi[1]; ++ic) exact_column(grid, s, ib, ic, found);
  }
  for (const Keyed& k : found) mark(k.id);
  if (lo > hi) return;
  const uint32_t* const id_of = order.id_of.get();
  const size_t at = out->size();
  out->reserve(at + marked);  // push_back below: a resize would first zero what is written
  for (uint32_t w = lo >> 6; w <= hi >> 6; ++w) {
    for (uint64_t x = b[w]; x != 0; x &= x - 1) out->push_back(id_of[uint64_t(w) * 64 + uint32_t(std::countr_zero(x))]);
    b[w] = 0;
  }
  if (out->size() != at + marked) throw Error("", "geometric prefetch", "a sub-cube was listed twice");
}

// whole_grid: the definition over every column (the plain form); otherwise only the columns near the
// rectangle (column_range), each by AffineScan — the same list, bit for bit. Appends it to *out.
void scan_need(const GridInfo& grid, const pb::SliceGeometry& geometry, uint32_t slice, uint32_t v_begin,
               uint32_t v_end, bool whole_grid, GeometricScanCounts& counts, std::vector<uint64_t>* out) {
  if (v_begin >= v_end) return;
  const Scan s = scan_setup(grid, geometry, slice, v_begin, v_end);
  thread_local ScanScratch scratch;
  std::vector<Keyed>& found = scratch.found;
  found.clear();
  ColumnRange cols{{0, 0}, {grid.grid[s.b], grid.grid[s.c]}};
  if (whole_grid) {
    for (uint32_t ib = cols.lo[0]; ib < cols.hi[0]; ++ib)
      for (uint32_t ic = cols.lo[1]; ic < cols.hi[1]; ++ic) exact_column(grid, s, ib, ic, found);
  } else {
    cols = column_range(grid, s.P, s.d, s.scale, s.b, s.c, {s.u_lo - s.slack, s.u_hi + s.slack},
                        {s.v_lo - s.slack, s.v_hi + s.slack});
    const AffineScan fast(grid, s);
    counts.scan_usable = fast.usable();
    for (uint32_t ib = cols.lo[0]; ib < cols.hi[0]; ++ib) {
      if (fast.usable()) {
        fast.columns(ib, cols.lo[1], cols.hi[1], found, counts);
        continue;
      }
      for (uint32_t ic = cols.lo[1]; ic < cols.hi[1]; ++ic) {
        ++counts.columns_exact;
        exact_column(grid, s, ib, ic, found);
      }
    }
  }
  append_sorted_ids(found, scratch.sorted, scratch.packed, scratch.start, scratch.next, out);
}

}  // namespace

std::vector<uint64_t> geometric_need(const GridInfo& grid, const pb::SliceGeometry& geometry, uint32_t slice,
                                     uint32_t v_begin, uint32_t v_end, GeometricScanCounts* counts) {
  GeometricScanCounts local;  // the caller's, added to at the end: no shared state between threads
  std::vector<uint64_t> out;
  scan_need(grid, geometry, slice, v_begin, v_end, false, local, &out);
  if (counts) {
    counts->columns_affine += local.columns_affine;
    counts->columns_exact += local.columns_exact;
    counts->keys_affine += local.keys_affine;
    counts->keys_exact += local.keys_exact;
    counts->scan_usable = local.scan_usable;
  }
  return out;
}

std::vector<uint64_t> geometric_need_whole_grid(const GridInfo& grid, const pb::SliceGeometry& geometry,
                                                uint32_t slice, uint32_t v_begin, uint32_t v_end) {
  GeometricScanCounts unused;
  std::vector<uint64_t> out;
  scan_need(grid, geometry, slice, v_begin, v_end, true, unused, &out);
  return out;
}

namespace {
class GeometricPrefetcher final : public IPrefetcher {
 public:
  GeometricPrefetcher(const GridInfo& grid, const pb::SliceGeometry& g)
      : grid_(grid), geometry_(g), ranked_(!g.perspective() && grid.subcube_count() <= kRankOrderMaxSubcubes) {
    plane_from(g);  // fail early on incomplete geometry
  }
  void need(const FrameTrace&, const WorkUnit& u, std::vector<uint64_t>* out) override {
    if (ranked_) {  // built on the first call (possibly on either of two threads)
      std::call_once(order_once_, [this] { build_rank_order(grid_, geometry_, &order_); });
      return scan_need_ranked(grid_, geometry_, order_, u.slice, u.v_begin, u.v_end, out);
    }
    GeometricScanCounts unused;
    scan_need(grid_, geometry_, u.slice, u.v_begin, u.v_end, false, unused, out);  // appended, no copy
  }

 private:
  GridInfo grid_;
  pb::SliceGeometry geometry_;
  bool ranked_;
  std::once_flag order_once_;
  RankOrder order_;
};
}  // namespace

std::unique_ptr<IPrefetcher> make_prefetch_geometric(const GridInfo& grid, const pb::SliceGeometry& geometry) {
  return std::make_unique<GeometricPrefetcher>(grid, geometry);
}

}  // namespace volmem::replay
