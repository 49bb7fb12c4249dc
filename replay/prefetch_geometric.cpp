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
#include <cmath>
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

// Orders by (row, col, id). Rows span little more than the image height, so a counting sort by
// row followed by small per-row sorts replaces one large comparison sort (this runs per work unit
// over tens of thousands of sub-cubes on a 512^3 volume).
template <class Keyed>
void sort_by_row_then_column(std::vector<Keyed>& v) {
  if (v.empty()) return;
  int64_t lo = v[0].row, hi = v[0].row;
  for (const Keyed& k : v) lo = std::min(lo, k.row), hi = std::max(hi, k.row);
  const auto by_col = [](const Keyed& x, const Keyed& y) { return x.col != y.col ? x.col < y.col : x.id < y.id; };
  if (uint64_t(hi - lo) >= 4 * v.size() + 1024) {  // far-spread rows (extreme geometry): plain sort
    std::sort(v.begin(), v.end(), [&](const Keyed& x, const Keyed& y) { return x.row != y.row ? x.row < y.row : by_col(x, y); });
    return;
  }
  std::vector<uint32_t> start(size_t(hi - lo) + 2, 0);
  for (const Keyed& k : v) ++start[size_t(k.row - lo) + 1];
  for (size_t r = 1; r < start.size(); ++r) start[r] += start[r - 1];
  std::vector<Keyed> sorted(v.size());
  std::vector<uint32_t> next(start.begin(), start.end() - 1);
  for (const Keyed& k : v) sorted[next[size_t(k.row - lo)]++] = k;
  for (size_t r = 0; r + 1 < start.size(); ++r) std::sort(sorted.begin() + start[r], sorted.begin() + start[r + 1], by_col);
  v.swap(sorted);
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

std::vector<uint64_t> scan_need(const GridInfo& grid, const pb::SliceGeometry& geometry, uint32_t slice,
                                uint32_t v_begin, uint32_t v_end, bool whole_grid) {
  std::vector<uint64_t> out;
  if (v_begin >= v_end) return out;
  const Plane P = plane_from(geometry);
  const double d = P.depth0 + double(slice) * P.spacing;
  const double h = d + dot3(P.eye, P.dir);  // plane: dot(p, dir) = h
  // Rectangle of sample positions in plane coordinates (U, V) = dot(p - eye, u|v) [/ d in perspective].
  const double sx = P.perspective ? P.tan_x : P.half_w, sy = P.perspective ? P.tan_y : P.half_h;
  const double u_lo = (1.0 / P.W - 1) * sx, u_hi = (1 - 1.0 / P.W) * sx;
  const double v_hi = (1 - (2.0 * v_begin + 1) / P.H) * sy, v_lo = (1 - (2.0 * v_end - 1) / P.H) * sy;
  const double scale = P.perspective ? 1.0 / d : 1.0;
  // The rectangle widened by a bit more than the footprint (one voxel each way, in plane units).
  const double slack = 1.5 * scale + 1e-9;
  // Dominant axis a of the plane normal; b, c the other two.
  int a = 0;
  for (int i = 1; i < 3; ++i)
    if (std::fabs(P.dir[i]) > std::fabs(P.dir[a])) a = i;
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  const double n = grid.n;
  const double eps = 1e-3;
  struct Keyed {
    int64_t row, col;  // grid row and column where the sub-cube's centre projects (floored)
    uint64_t id;
  };
  std::vector<Keyed> found;
  uint32_t idx[3];
  ColumnRange cols{{0, 0}, {grid.grid[b], grid.grid[c]}};
  if (!whole_grid)
    cols = column_range(grid, P, d, scale, b, c, {u_lo - slack, u_hi + slack}, {v_lo - slack, v_hi + slack});
  for (uint32_t ib = cols.lo[0]; ib < cols.hi[0]; ++ib) {
    // samples whose base floor(p_b) reaches sub-cube ib: p_b in [ib n - 1, (ib+1) n)
    const double b0 = ib * n - 1 - eps, b1 = (ib + 1) * n + eps;
    for (uint32_t ic = cols.lo[1]; ic < cols.hi[1]; ++ic) {
      const double c0 = ic * n - 1 - eps, c1 = (ic + 1) * n + eps;
      double amin = 1e300, amax = -1e300, umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
      for (int k = 0; k < 4; ++k) {
        double p[3];
        p[b] = (k & 1) ? b1 : b0;
        p[c] = (k & 2) ? c1 : c0;
        p[a] = (h - P.dir[b] * p[b] - P.dir[c] * p[c]) / P.dir[a];
        amin = std::min(amin, p[a]);
        amax = std::max(amax, p[a]);
        const double rel[3] = {p[0] - P.eye[0], p[1] - P.eye[1], p[2] - P.eye[2]};
        const double U = dot3(rel, P.u) * scale, V = dot3(rel, P.v) * scale;
        umin = std::min(umin, U);
        umax = std::max(umax, U);
        vmin = std::min(vmin, V);
        vmax = std::max(vmax, V);
      }
      if (umax < u_lo - slack || umin > u_hi + slack || vmax < v_lo - slack || vmin > v_hi + slack) continue;
      // voxel range along a reached by the footprint: floor(amin) .. floor(amax) + 1
      const double vox_lo = std::floor(amin - eps), vox_hi = std::floor(amax + eps) + 1;
      const double limit = double(grid.dims[a]) - 1;
      if (vox_hi < 0 || vox_lo > limit) continue;
      const int64_t s_lo = int64_t(std::max(0.0, vox_lo) / n);
      const int64_t s_hi = std::min<int64_t>(int64_t(std::min(limit, vox_hi) / n), grid.grid[a] - 1);
      for (int64_t ia = s_lo; ia <= s_hi; ++ia) {
        idx[a] = uint32_t(ia);
        idx[b] = ib;
        idx[c] = ic;
        double centre[3];
        for (int i = 0; i < 3; ++i) centre[i] = (idx[i] + 0.5) * n - P.eye[i];
        const double U = dot3(centre, P.u) * scale, V = dot3(centre, P.v) * scale;
        const double row = (1 - V / sy) * P.H / 2, col = (U / sx + 1) * P.W / 2;
        found.push_back({grid_key(row), grid_key(col),
                         idx[0] + uint64_t(grid.grid[0]) * (idx[1] + uint64_t(grid.grid[1]) * idx[2])});
      }
    }
  }
  sort_by_row_then_column(found);
  out.reserve(found.size());
  for (const Keyed& k : found) out.push_back(k.id);
  return out;
}

}  // namespace

std::vector<uint64_t> geometric_need(const GridInfo& grid, const pb::SliceGeometry& geometry, uint32_t slice,
                                     uint32_t v_begin, uint32_t v_end) {
  return scan_need(grid, geometry, slice, v_begin, v_end, false);
}

std::vector<uint64_t> geometric_need_whole_grid(const GridInfo& grid, const pb::SliceGeometry& geometry,
                                                uint32_t slice, uint32_t v_begin, uint32_t v_end) {
  return scan_need(grid, geometry, slice, v_begin, v_end, true);
}

namespace {
class GeometricPrefetcher final : public IPrefetcher {
 public:
  GeometricPrefetcher(const GridInfo& grid, const pb::SliceGeometry& g) : grid_(grid), geometry_(g) {
    plane_from(g);  // fail early on incomplete geometry
  }
  void need(const FrameTrace&, const WorkUnit& u, std::vector<uint64_t>* out) override {
    std::vector<uint64_t> ids = geometric_need(grid_, geometry_, u.slice, u.v_begin, u.v_end);
    out->insert(out->end(), ids.begin(), ids.end());
  }

 private:
  GridInfo grid_;
  pb::SliceGeometry geometry_;
};
}  // namespace

std::unique_ptr<IPrefetcher> make_prefetch_geometric(const GridInfo& grid, const pb::SliceGeometry& geometry) {
  return std::make_unique<GeometricPrefetcher>(grid, geometry);
}

}  // namespace volmem::replay
