// Procedural volumes: analytic signals evaluated one box at a time, never materialised. Opening costs
// nothing (no tables, no scan); a box costs O(voxels in the box). The box path and value() share the
// same formula functions, so read_box equals point evaluation bit for bit.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "status.h"
#include "volume_internal.h"

namespace volmem {

namespace {

constexpr double kPi = std::numbers::pi;

// Marschner-Lobb is separable into a z term and a radial (x, y) term; the box path evaluates each once
// per z and once per (x, y).
inline double ml_z_term(double z) { return std::sin(kPi * z / 2); }
inline double ml_radial_term(double x, double y, double fm) {
  const double r = std::sqrt(x * x + y * y);
  return std::cos(2 * kPi * fm * std::cos(kPi * r / 2));
}
inline double ml_combine(double z_term, double radial_term, double alpha) {
  return (1 - z_term + alpha * (1 + radial_term)) / (2 * (1 + alpha));
}

// One ellipsoid of the 3D Shepp-Logan phantom: intensity A, semi-axes a, b, c, centre (x0, y0, z0),
// Euler angles phi, theta, psi in degrees (the phantom3d convention: q = R p - centre).
struct Ellipsoid {
  double A, a, b, c, x0, y0, z0, phi, theta, psi;
};

// Kak & Slaney's 3D geometry with Toft's modified (high-contrast) intensities, so the ventricles and
// small tumours are visible in a rendering.
constexpr std::array<Ellipsoid, 10> kSheppLogan = {{
    {1.0, .6900, .920, .810, 0, 0, 0, 0, 0, 0},
    {-.8, .6624, .874, .780, 0, -.0184, 0, 0, 0, 0},
    {-.2, .1100, .310, .220, .22, 0, 0, -18, 0, 10},
    {-.2, .1600, .410, .280, -.22, 0, 0, 18, 0, 10},
    {.1, .2100, .250, .410, 0, .35, -.15, 0, 0, 0},
    {.1, .0460, .046, .050, 0, .1, .25, 0, 0, 0},
    {.1, .0460, .046, .050, 0, -.1, .25, 0, 0, 0},
    {.1, .0460, .023, .050, -.08, -.605, 0, 0, 0, 0},
    {.1, .0230, .023, .020, 0, -.606, 0, 0, 0, 0},
    {.1, .0230, .046, .020, .06, -.605, 0, 0, 0, 0},
}};

struct PreparedEllipsoid {
  double A;
  double inv_axis[3];
  double centre[3];
  double R[3][3];
  double box_lo[3], box_hi[3];  // conservative world-space bounding box, for culling whole boxes
};

std::array<PreparedEllipsoid, 10> prepare_shepp_logan() {
  std::array<PreparedEllipsoid, 10> out{};
  for (size_t i = 0; i < kSheppLogan.size(); ++i) {
    const Ellipsoid& e = kSheppLogan[i];
    PreparedEllipsoid& p = out[i];
    const double ph = e.phi * kPi / 180, th = e.theta * kPi / 180, ps = e.psi * kPi / 180;
    const double cphi = std::cos(ph), sphi = std::sin(ph), cth = std::cos(th), sth = std::sin(th),
                 cpsi = std::cos(ps), spsi = std::sin(ps);
    const double R[3][3] = {{cphi * cpsi - cth * sphi * spsi, cphi * spsi + cth * sphi * cpsi, spsi * sth},
                            {-sphi * cpsi - cth * cphi * spsi, -sphi * spsi + cth * cphi * cpsi, cpsi * sth},
                            {sth * sphi, -sth * cphi, cth}};
    const double axis[3] = {e.a, e.b, e.c}, centre[3] = {e.x0, e.y0, e.z0};
    p.A = e.A;
    for (int r = 0; r < 3; ++r) {
      p.inv_axis[r] = 1 / axis[r];
      p.centre[r] = centre[r];
      for (int c = 0; c < 3; ++c) p.R[r][c] = R[r][c];
    }
    // Points inside are p = R^T (centre + D u), |u| <= 1; half-extent on world axis i is
    // sqrt(sum_j (R[j][i] axis_j)^2).
    for (int i2 = 0; i2 < 3; ++i2) {
      double mid = 0, half2 = 0;
      for (int j = 0; j < 3; ++j) {
        mid += R[j][i2] * centre[j];
        half2 += (R[j][i2] * axis[j]) * (R[j][i2] * axis[j]);
      }
      const double half = std::sqrt(half2) * (1 + 1e-9) + 1e-9;
      p.box_lo[i2] = mid - half;
      p.box_hi[i2] = mid + half;
    }
  }
  return out;
}

const std::array<PreparedEllipsoid, 10>& shepp_logan_table() {
  static const std::array<PreparedEllipsoid, 10> table = prepare_shepp_logan();  // thread-safe init
  return table;
}

inline bool inside(const PreparedEllipsoid& e, double x, double y, double z) {
  double s = 0;
  for (int r = 0; r < 3; ++r) {
    const double q = (e.R[r][0] * x + e.R[r][1] * y + e.R[r][2] * z - e.centre[r]) * e.inv_axis[r];
    s += q * q;
  }
  return s <= 1;
}

inline double clamp01(double v) { return std::clamp(v, 0.0, 1.0); }

// The quantised Shepp-Logan value of every set of ellipsoids (bit i: ellipsoid i contains the voxel),
// summed in table order exactly as shepp_logan_3d() sums them.
const std::array<uint16_t, 1024>& shepp_logan_mask_values() {
  static const std::array<uint16_t, 1024> values = [] {
    std::array<uint16_t, 1024> v{};
    const auto& table = shepp_logan_table();
    for (uint32_t mask = 0; mask < 1024; ++mask) {
      double sum = 0;
      for (size_t i = 0; i < table.size(); ++i)
        if (mask & (1u << i)) sum += table[i].A;
      v[mask] = quantise_value(clamp01(sum), 0, 1);
    }
    return v;
  }();
  return values;
}

inline double shell_density(double x, double y, double z, uint32_t shells) {
  const double r = std::sqrt(x * x + y * y + z * z);
  if (!(r < 1)) return 0;
  const uint32_t ring = std::min(static_cast<uint32_t>(r * shells), shells - 1);
  return ring % 2 == 0 ? 1.0 : 0.3;
}

// Base for the analytic volumes: the voxel-to-[-1,1] mapping, the info, and quantisation.
class AnalyticVolume : public ProceduralVolume {
 public:
  AnalyticVolume(const std::string& spec, const uint32_t dims[3]) {
    info_.spec = spec;
    info_.procedural = true;
    info_.source_type = VoxelType::kFloat32;
    info_.value_lo = 0;
    info_.value_hi = 1;
    for (int a = 0; a < 3; ++a) {
      info_.dims[a] = dims[a];
      step_[a] = dims[a] > 1 ? 2.0 / (dims[a] - 1) : 0;
    }
  }
  const VolumeInfo& info() const override { return info_; }

 protected:
  double coord(int axis, uint32_t i) const { return info_.dims[axis] > 1 ? -1 + step_[axis] * i : 0; }
  static uint16_t quantise(double v) { return quantise_value(v, 0, 1); }
  VolumeInfo info_;
  double step_[3];
};

class MarschnerLobbVolume final : public AnalyticVolume {
 public:
  MarschnerLobbVolume(const std::string& spec, const uint32_t dims[3], double fm, double alpha)
      : AnalyticVolume(spec, dims), fm_(fm), alpha_(alpha) {}
  double value(uint32_t x, uint32_t y, uint32_t z) const override {
    return ml_combine(ml_z_term(coord(2, z)), ml_radial_term(coord(0, x), coord(1, y), fm_), alpha_);
  }
  void read_box(uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy, uint32_t sz,
                uint16_t* out) const override {
    detail::check_box(info_, x0, y0, z0, sx, sy, sz);
    thread_local std::vector<double> radial;  // reused per thread: one allocation, not one per box
    radial.resize(size_t{sx} * sy);
    for (uint32_t y = 0; y < sy; ++y)
      for (uint32_t x = 0; x < sx; ++x)
        radial[size_t{y} * sx + x] = ml_radial_term(coord(0, x0 + x), coord(1, y0 + y), fm_);
    const size_t plane = size_t{sx} * sy;
    for (uint32_t z = 0; z < sz; ++z) {
      const double zt = ml_z_term(coord(2, z0 + z));
      for (size_t i = 0; i < plane; ++i) *out++ = quantise(ml_combine(zt, radial[i], alpha_));
    }
  }

 private:
  double fm_, alpha_;
};

class SheppLoganVolume final : public AnalyticVolume {
 public:
  using AnalyticVolume::AnalyticVolume;
  double value(uint32_t x, uint32_t y, uint32_t z) const override {
    return shepp_logan_3d(coord(0, x), coord(1, y), coord(2, z));
  }
  void read_box(uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy, uint32_t sz,
                uint16_t* out) const override {
    detail::check_box(info_, x0, y0, z0, sx, sy, sz);
    // Only the ellipsoids whose bounding box meets the box can contribute; skipping the others adds
    // nothing that value() would have added, so the sum is identical.
    const auto& table = shepp_logan_table();
    int active[10];
    int n_active = 0;
    const double lo[3] = {coord(0, x0), coord(1, y0), coord(2, z0)};
    const double hi[3] = {coord(0, x0 + sx - 1), coord(1, y0 + sy - 1), coord(2, z0 + sz - 1)};
    for (int i = 0; i < int(table.size()); ++i) {
      const PreparedEllipsoid& e = table[i];
      bool meets = true;
      for (int a = 0; a < 3; ++a) meets = meets && e.box_hi[a] >= lo[a] && e.box_lo[a] <= hi[a];
      if (meets) active[n_active++] = i;
    }
    // A voxel's value depends only on which ellipsoids contain it: value() adds their intensities in
    // table order, so the quantised value of every set of ellipsoids (a 10-bit mask) is tabulated once.
    static_assert(kSheppLogan.size() == 10, "one mask bit per ellipsoid");
    const std::array<uint16_t, 1024>& value_of = shepp_logan_mask_values();
    thread_local std::vector<uint16_t> mask;  // one line of the box; reused per thread
    mask.resize(sx);
    for (uint32_t z = 0; z < sz; ++z) {
      const double cz = coord(2, z0 + z);
      for (uint32_t y = 0; y < sy; ++y) {
        const double cy = coord(1, y0 + y);
        std::fill(mask.begin(), mask.end(), uint16_t(0));
        for (int k = 0; k < n_active; ++k) mark_line(table[active[k]], uint16_t(1u << active[k]), x0, sx, cy, cz, mask.data());
        for (uint32_t x = 0; x < sx; ++x) *out++ = value_of[mask[x]];
      }
    }
  }

 private:
  // Sets `bit` in mask[x] for the voxels x0+x (x < sx) of the line (cy, cz) that lie inside e, exactly
  // as inside() decides. Along the line inside()'s sum is a convex quadratic s(i) in the voxel index;
  // voxels where the quadratic is clearly below 1 (the core between its roots) are inside and those
  // clearly above (beyond the roots) outside, with a margin of 1e-9 against the rounding of inside()'s
  // own arithmetic (about 1e-12 here); only the few voxels near the roots, or a line that grazes the
  // ellipsoid, go through inside() itself.
  void mark_line(const PreparedEllipsoid& e, uint16_t bit, uint32_t x0, uint32_t sx, double cy, double cz,
                 uint16_t* mask) const {
    constexpr double kMargin = 1e-9;
    const double step = step_[0];
    auto exact = [&](int64_t i0, int64_t i1) {  // inside() on voxels [i0, i1] of the box line
      for (int64_t i = std::max<int64_t>(i0, 0); i <= std::min<int64_t>(i1, int64_t(sx) - 1); ++i)
        if (inside(e, coord(0, x0 + uint32_t(i)), cy, cz)) mask[i] |= bit;
    };
    if (info_.dims[0] < 2) return exact(0, int64_t(sx) - 1);
    // s(i) = sum_r ((R[r][0] * (x_first + step * i) + k_r) * inv_axis_r)^2 = a i^2 + b i + c
    const double x_first = coord(0, x0);
    double a = 0, b = 0, c = 0;
    for (int r = 0; r < 3; ++r) {
      const double slope = e.R[r][0] * step * e.inv_axis[r];
      const double offset = (e.R[r][0] * x_first + e.R[r][1] * cy + e.R[r][2] * cz - e.centre[r]) * e.inv_axis[r];
      a += slope * slope;
      b += 2 * slope * offset;
      c += offset * offset;
    }
    auto s = [&](double i) { return (a * i + b) * i + c; };
    if (!(a > 0)) return exact(0, int64_t(sx) - 1);
    const double vertex = -b / (2 * a);
    const double s_min = c - b * b / (4 * a);
    if (s_min > 1 + kMargin) return;        // the line misses the ellipsoid
    if (s_min > 1 - kMargin) return exact(0, int64_t(sx) - 1);  // grazes it
    const double half = std::sqrt((1 - s_min) / a);
    const double r1 = vertex - half, r2 = vertex + half;
    if (r2 < -4 || r1 > double(sx) + 4) {   // roots far outside the box: all outside or all inside
      if (s(0) > 1 + kMargin && s(double(sx) - 1) > 1 + kMargin) return;
      return exact(0, int64_t(sx) - 1);
    }
    const int64_t out_lo = int64_t(std::floor(r1)) - 2, out_hi = int64_t(std::ceil(r2)) + 2;
    if (!(s(double(out_lo)) > 1 + kMargin && s(double(out_hi)) > 1 + kMargin)) return exact(0, int64_t(sx) - 1);
    int64_t core_lo = int64_t(std::ceil(r1)) + 2, core_hi = int64_t(std::floor(r2)) - 2;
    if (core_lo > core_hi || !(s(double(core_lo)) < 1 - kMargin && s(double(core_hi)) < 1 - kMargin))
      return exact(out_lo, out_hi);
    exact(out_lo, core_lo - 1);
    for (int64_t i = std::max<int64_t>(core_lo, 0); i <= std::min<int64_t>(core_hi, int64_t(sx) - 1); ++i) mask[i] |= bit;
    exact(core_hi + 1, out_hi);
  }
};

class SpheresVolume final : public AnalyticVolume {
 public:
  SpheresVolume(const std::string& spec, const uint32_t dims[3], uint32_t shells)
      : AnalyticVolume(spec, dims), shells_(shells) {}
  double value(uint32_t x, uint32_t y, uint32_t z) const override {
    return shell_density(coord(0, x), coord(1, y), coord(2, z), shells_);
  }
  void read_box(uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy, uint32_t sz,
                uint16_t* out) const override {
    detail::check_box(info_, x0, y0, z0, sx, sy, sz);
    for (uint32_t z = 0; z < sz; ++z)
      for (uint32_t y = 0; y < sy; ++y)
        for (uint32_t x = 0; x < sx; ++x)
          *out++ = quantise(shell_density(coord(0, x0 + x), coord(1, y0 + y), coord(2, z0 + z), shells_));
  }

 private:
  uint32_t shells_;
};

void procedural_dims(const std::string& spec, const detail::SpecKeys& keys, uint32_t dims[3]) {
  const std::string* size = detail::find_key(keys, "size");
  const std::string* d = detail::find_key(keys, "dims");
  if (size && d) throw Error(spec, "key 'dims'", "give size=N or dims=XxYxZ, not both");
  dims[0] = dims[1] = dims[2] = 64;
  if (size) detail::parse_dims(spec, "size", *size, dims);
  if (d) detail::parse_dims(spec, "dims", *d, dims);
}

}  // namespace

double marschner_lobb(double x, double y, double z, double fm, double alpha) {
  return ml_combine(ml_z_term(z), ml_radial_term(x, y, fm), alpha);
}

double shepp_logan_3d(double x, double y, double z) {
  double sum = 0;
  for (const auto& e : shepp_logan_table())
    if (inside(e, x, y, z)) sum += e.A;
  return clamp01(sum);
}

double spheres_phantom(double x, double y, double z, uint32_t shells) {
  return shell_density(x, y, z, std::max<uint32_t>(shells, 1));
}

namespace detail {

std::vector<std::string> procedural_kinds() { return {"marschner-lobb", "shepp-logan", "spheres"}; }

std::string procedural_kinds_and_keys() {
  return "marschner-lobb (size, dims, fm, alpha), shepp-logan (size, dims), spheres (size, dims, shells)";
}

std::string procedural_spec_help() {
  return "  marschner-lobb:size=N|dims=XxYxZ[,fm=6][,alpha=0.25]   Marschner-Lobb test signal on [-1,1]^3\n"
         "  shepp-logan:size=N|dims=XxYxZ                          3D Shepp-Logan head phantom (high contrast)\n"
         "  spheres:size=N|dims=XxYxZ[,shells=4]                   concentric shells of alternating density\n"
         "  (procedural sizes default to 64; each axis 1..65535)\n";
}

std::unique_ptr<VolumeSource> open_procedural_volume(const std::string& spec, const std::string& kind,
                                                     const SpecKeys& keys) {
  uint32_t dims[3];
  if (kind == "marschner-lobb") {
    check_keys(spec, keys, {"size", "dims", "fm", "alpha"}, kind);
    procedural_dims(spec, keys, dims);
    const std::string* fm = find_key(keys, "fm");
    const std::string* alpha = find_key(keys, "alpha");
    const double fm_v = fm ? parse_double(spec, "fm", *fm) : 6.0;
    const double alpha_v = alpha ? parse_double(spec, "alpha", *alpha) : 0.25;
    if (alpha_v < 0) throw Error(spec, "key 'alpha'", "must be >= 0 (the value range [0,1] needs it)");
    return std::make_unique<MarschnerLobbVolume>(spec, dims, fm_v, alpha_v);
  }
  if (kind == "shepp-logan") {
    check_keys(spec, keys, {"size", "dims"}, kind);
    procedural_dims(spec, keys, dims);
    return std::make_unique<SheppLoganVolume>(spec, dims);
  }
  if (kind == "spheres") {
    check_keys(spec, keys, {"size", "dims", "shells"}, kind);
    procedural_dims(spec, keys, dims);
    const std::string* shells = find_key(keys, "shells");
    const uint32_t k = shells ? static_cast<uint32_t>(parse_uint(spec, "shells", *shells, 1, 10000)) : 4;
    return std::make_unique<SpheresVolume>(spec, dims, k);
  }
  return nullptr;
}

}  // namespace detail

}  // namespace volmem
