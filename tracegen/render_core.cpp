#include "render_core.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "status.h"

namespace volmem::render {
namespace {

// Opacity 1 would mean infinite extinction; cap it so that exp() stays finite (1 - e^-30 rounds to 1 in
// float anyway).
constexpr double kMaxSigma = 30.0;

void normalise(double v[3]) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (n > 0) for (int i = 0; i < 3; ++i) v[i] /= n;
}

double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

void read_vec3(const google::protobuf::RepeatedField<double>& f, double out[3], const char* name) {
  if (f.size() != 3) throw Error("trace", std::string("slice geometry field ") + name, "needs 3 components");
  for (int i = 0; i < 3; ++i) out[i] = f.Get(i);
}

}  // namespace

TransferLut TransferLut::build(const pb::TransferFunction& tf, const std::string& source) {
  const int n = tf.points_size();
  if (n < 2) throw Error(source, "points", "a transfer function needs at least two points");
  for (int k = 0; k < n; ++k) {
    const pb::TransferPoint& p = tf.points(k);
    const std::string place = "point " + std::to_string(k);
    if (!p.has_value()) throw Error(source, place, "missing value");
    if (!(p.value() >= 0 && p.value() <= 1)) throw Error(source, place, "value must lie in [0,1]");
    if (k > 0 && p.value() < tf.points(k - 1).value())
      throw Error(source, place, "points must be sorted by value");
    for (double c : {p.r(), p.g(), p.b(), p.alpha()})
      if (!(c >= 0 && c <= 1)) throw Error(source, place, "r, g, b and alpha must lie in [0,1]");
  }
  TransferLut lut;
  lut.entries.resize(size_t(kLutSize) * 4);
  lut.opaque_prefix.resize(kLutSize + 1);
  lut.sigma.resize(kLutSize);
  int seg = 0;
  for (uint32_t i = 0; i < kLutSize; ++i) {
    const double t = double(i) / double(kLutSize - 1);
    while (seg + 2 < n && t > tf.points(seg + 1).value()) ++seg;
    const pb::TransferPoint& a = tf.points(seg);
    const pb::TransferPoint& b = tf.points(seg + 1);
    double w = 0;
    if (t <= a.value()) w = 0;
    else if (t >= b.value()) w = 1;
    else w = (t - a.value()) / (b.value() - a.value());
    const double r = a.r() + w * (b.r() - a.r());
    const double g = a.g() + w * (b.g() - a.g());
    const double bl = a.b() + w * (b.b() - a.b());
    const double alpha = a.alpha() + w * (b.alpha() - a.alpha());
    const double sigma = alpha <= 0 ? 0 : alpha >= 1 ? kMaxSigma : std::min(kMaxSigma, -std::log1p(-alpha));
    float* e = &lut.entries[size_t(i) * 4];
    e[0] = float(r);
    e[1] = float(g);
    e[2] = float(bl);
    e[3] = float(sigma);
    lut.sigma[i] = e[3];
    lut.opaque_prefix[i + 1] = lut.opaque_prefix[i] + (e[3] > 0.f ? 1u : 0u);
  }
  return lut;
}

RenderSetup RenderSetup::from_trace(const pb::TraceHeader& header, const pb::SliceGeometry& geometry) {
  return from_parts(header.transfer(), header.shading(), header.renderer(), header.volume(), geometry);
}

RenderSetup RenderSetup::from_parts(const pb::TransferFunction& tf, const pb::ShadingParams& shading,
                                    const pb::RendererSettings& renderer, const pb::VolumeRef& volume,
                                    const pb::SliceGeometry& g) {
  RenderSetup s;
  s.lut = TransferLut::build(tf, "trace header transfer function");
  s.ambient = float(shading.ambient());
  s.diffuse = float(shading.diffuse());
  s.specular = float(shading.specular());
  s.shininess = float(shading.shininess());
  s.gradient_threshold = float(shading.gradient_threshold());

  const double sp[3] = {volume.spacing_x(), volume.spacing_y(), volume.spacing_z()};
  const double smin = std::min({sp[0], sp[1], sp[2]});
  if (!(smin > 0)) throw Error("trace", "volume spacing", "voxel spacing must be positive");
  for (int a = 0; a < 3; ++a) s.grad_scale[a] = float(1.0 / (65535.0 * (sp[a] / smin)));

  if (g.grid_width() == 0 || g.grid_height() == 0 || g.supersample() == 0 ||
      g.grid_width() % g.supersample() != 0 || g.grid_height() % g.supersample() != 0)
    throw Error("trace", "slice geometry", "grid size must be a positive multiple of the supersample factor");
  s.grid_width = g.grid_width();
  s.grid_height = g.grid_height();
  s.supersample = g.supersample();
  s.image_width = s.grid_width / s.supersample;
  s.image_height = s.grid_height / s.supersample;
  s.slice_count = g.slice_count();
  s.slice_spacing = float(g.slice_spacing());
  s.perspective = g.perspective();
  read_vec3(g.view_dir(), s.view_dir, "view_dir");
  read_vec3(g.eye(), s.eye, "eye");
  read_vec3(g.u_axis(), s.u_axis, "u_axis");
  read_vec3(g.v_axis(), s.v_axis, "v_axis");
  s.first_slice_depth = g.first_slice_depth();
  const double aspect = double(s.grid_width) / double(s.grid_height);
  s.tan_y = g.tan_half_fov();
  s.tan_x = s.tan_y * aspect;
  s.half_w = g.parallel_half_width();
  s.half_h = s.half_w / aspect;

  s.col_tan2.resize(s.grid_width);
  s.row_tan2.resize(s.grid_height);
  for (uint32_t c = 0; c < s.grid_width; ++c) {
    const double x = ((2.0 * c + 1) / s.grid_width - 1) * s.tan_x;
    s.col_tan2[c] = float(x * x);
  }
  for (uint32_t v = 0; v < s.grid_height; ++v) {
    const double y = (1 - (2.0 * v + 1) / s.grid_height) * s.tan_y;
    s.row_tan2[v] = float(y * y);
  }

  if (!s.perspective) {
    s.alpha_fixed.resize(kLutSize);
    for (uint32_t i = 0; i < kLutSize; ++i) {
      const float sigma = s.lut.sigma[i];
      s.alpha_fixed[i] = sigma == 0.f ? 0.f : 1.f - std::exp(-sigma * s.slice_spacing);
    }
  }

  // Light: a direction towards the light in normalised coordinates (whose axes are the world axes);
  // none given means a headlight along the main viewing direction.
  double l[3] = {shading.light_dir().x(), shading.light_dir().y(), shading.light_dir().z()};
  s.headlight = (l[0] == 0 && l[1] == 0 && l[2] == 0);
  if (s.headlight)
    for (int i = 0; i < 3; ++i) l[i] = -s.view_dir[i];
  normalise(l);
  double h[3] = {l[0] - s.view_dir[0], l[1] - s.view_dir[1], l[2] - s.view_dir[2]};
  normalise(h);
  for (int i = 0; i < 3; ++i) {
    s.light[i] = float(l[i]);
    s.half[i] = float(h[i]);
    s.light_world[i] = l[i];
  }
  s.shadows = renderer.shadows();
  if (s.shadows && !s.headlight && -dot(l, s.view_dir) < 0.05)
    throw Error("trace", "shading light_dir",
                "shadows need the light on the viewer's side of the slices (light_dir . view direction < 0)");
  return s;
}

namespace {

bool cpu_has(SimdPath p) {
#if defined(__x86_64__) || defined(__i386__)
  switch (p) {
    case SimdPath::kBaseline: return true;
    case SimdPath::kAvx2: return __builtin_cpu_supports("avx2");
    case SimdPath::kAvx512: return __builtin_cpu_supports("avx512f");
  }
  return false;
#else
  return p == SimdPath::kBaseline;
#endif
}

SimdPath initial_path() {
  const char* env = std::getenv("VOLMEM_SIMD");
  if (env && *env) {
    SimdPath p;
    if (!std::strcmp(env, "baseline")) p = SimdPath::kBaseline;
    else if (!std::strcmp(env, "avx2")) p = SimdPath::kAvx2;
    else if (!std::strcmp(env, "avx512")) p = SimdPath::kAvx512;
    else throw Error("VOLMEM_SIMD", env, "unknown path (valid: baseline, avx2, avx512)");
    if (!cpu_has(p)) throw Error("VOLMEM_SIMD", env, "this CPU does not support that path");
    return p;
  }
  return cpu_has(SimdPath::kAvx512) ? SimdPath::kAvx512 : cpu_has(SimdPath::kAvx2) ? SimdPath::kAvx2 : SimdPath::kBaseline;
}

std::atomic<int> g_path{-1};

}  // namespace

bool simd_path_supported(SimdPath path) { return cpu_has(path); }

SimdPath simd_path() {
  int p = g_path.load(std::memory_order_acquire);
  if (p < 0) {
    p = int(initial_path());
    g_path.store(p, std::memory_order_release);
  }
  return SimdPath(p);
}

void set_simd_path(SimdPath path) {
  if (!cpu_has(path)) throw Error("SIMD path", simd_path_name(path), "this CPU does not support that path");
  g_path.store(int(path), std::memory_order_release);
}

const char* simd_path_name(SimdPath path) {
  switch (path) {
    case SimdPath::kBaseline: return "baseline";
    case SimdPath::kAvx2: return "avx2";
    case SimdPath::kAvx512: return "avx512";
  }
  return "?";
}

Compositor::Compositor(const RenderSetup& setup) : setup_(&setup) {
  params_.sigma = setup.lut.sigma.data();
  params_.entries = setup.lut.entries.data();
  params_.alpha_fixed = setup.alpha_fixed.empty() ? nullptr : setup.alpha_fixed.data();
  params_.ambient = setup.ambient;
  params_.diffuse = setup.diffuse;
  params_.specular = setup.specular;
  params_.shininess = setup.shininess;
  for (int i = 0; i < 3; ++i) {
    params_.light[i] = setup.light[i];
    params_.half[i] = setup.half[i];
    params_.grad_scale[i] = setup.grad_scale[i];
  }
  params_.threshold2 = setup.gradient_threshold * setup.gradient_threshold;
  switch (simd_path()) {
    case SimdPath::kAvx512: shade_ = &kernel_avx512::shade; break;
    case SimdPath::kAvx2: shade_ = &kernel_avx2::shade; break;
    default: shade_ = &kernel_baseline::shade; break;
  }
  const size_t pixels = size_t(setup.grid_width) * setup.grid_height;
  accum_.assign(pixels * 4, 0.f);
  if (setup.shadows) {
    light_.assign(pixels, 1.f);
    light_next_.assign(pixels, 1.f);
    slice_alpha_.assign(pixels, 0.f);
  }
}

void Compositor::add_batch(SampleBatch& in, BatchOut& o, uint32_t v) {
  const RenderSetup& s = *setup_;
  const uint32_t n = in.n;
  if (n == 0) return;
  const size_t row = size_t(v) * s.grid_width;
  if (s.perspective)
    for (uint32_t i = 0; i < n; ++i) in.len[i] = s.path_length(in.col[i], v);
  if (s.shadows)
    for (uint32_t i = 0; i < n; ++i) in.incident[i] = light_[row + in.col[i]];
  else
    for (uint32_t i = 0; i < n; ++i) in.incident[i] = 1.f;
  shade_(params_, in, o);
  for (uint32_t i = 0; i < n; ++i) composite(row + in.col[i], Rgba{o.r[i], o.g[i], o.b[i], o.a[i]});
}

void Compositor::advance_light_to(uint32_t slice) {
  if (!setup_->shadows) return;
  while (light_slice_ < slice) light_step(light_slice_ + 1);
}

// One slab of light transport: attenuate by the slice's opacities, then move the buffer onto the next
// slice along the light direction.
void Compositor::light_step(uint32_t next_slice) {
  const RenderSetup& s = *setup_;
  const uint32_t W = s.grid_width, H = s.grid_height;
  for (size_t i = 0; i < light_.size(); ++i) light_[i] *= 1.f - slice_alpha_[i];
  std::fill(slice_alpha_.begin(), slice_alpha_.end(), 0.f);
  light_slice_ = next_slice;
  if (s.headlight) return;  // light along the pixel rays: the buffer stays per pixel

  const double d1 = s.first_slice_depth + double(next_slice) * s.slice_spacing;
  const double d0 = d1 - s.slice_spacing;
  const double t = s.slice_spacing / -dot(s.light_world, s.view_dir);
  auto transmitted = [&](int64_t c, int64_t v) -> float {
    if (c < 0 || v < 0 || c >= int64_t(W) || v >= int64_t(H)) return 1.f;
    return light_[size_t(v) * W + size_t(c)];
  };
  for (uint32_t v = 0; v < H; ++v) {
    for (uint32_t c = 0; c < W; ++c) {
      double px, py;  // tangent (perspective) or offset (parallel) coordinates of the pixel on slice s+1
      double p[3];
      if (s.perspective) {
        px = ((2.0 * c + 1) / W - 1) * s.tan_x;
        py = (1 - (2.0 * v + 1) / H) * s.tan_y;
        for (int i = 0; i < 3; ++i) p[i] = d1 * (s.view_dir[i] + px * s.u_axis[i] + py * s.v_axis[i]);
      } else {
        px = ((2.0 * c + 1) / W - 1) * s.half_w;
        py = (1 - (2.0 * v + 1) / H) * s.half_h;
        for (int i = 0; i < 3; ++i) p[i] = d1 * s.view_dir[i] + px * s.u_axis[i] + py * s.v_axis[i];
      }
      for (int i = 0; i < 3; ++i) p[i] += t * s.light_world[i];  // back towards the light, onto slice s
      double gx, gy;
      if (s.perspective) {
        gx = dot(p, s.u_axis) / d0 / s.tan_x;
        gy = dot(p, s.v_axis) / d0 / s.tan_y;
      } else {
        gx = dot(p, s.u_axis) / s.half_w;
        gy = dot(p, s.v_axis) / s.half_h;
      }
      const double col = ((gx + 1) * W - 1) / 2, row = ((1 - gy) * H - 1) / 2;
      const double c0 = std::floor(col), r0 = std::floor(row);
      const float wc = float(col - c0), wr = float(row - r0);
      const int64_t ci = int64_t(c0), ri = int64_t(r0);
      const float top = transmitted(ci, ri) + wc * (transmitted(ci + 1, ri) - transmitted(ci, ri));
      const float bot = transmitted(ci, ri + 1) + wc * (transmitted(ci + 1, ri + 1) - transmitted(ci, ri + 1));
      light_next_[size_t(v) * W + c] = top + wr * (bot - top);
    }
  }
  light_.swap(light_next_);
}

Image Compositor::finish() const {
  const RenderSetup& s = *setup_;
  const uint32_t k = s.supersample;
  Image img = make_image(s.image_width, s.image_height);
  const float inv = 1.f / float(k * k);
  for (uint32_t y = 0; y < s.image_height; ++y) {
    for (uint32_t x = 0; x < s.image_width; ++x) {
      float sum[4] = {0, 0, 0, 0};
      for (uint32_t j = 0; j < k; ++j)
        for (uint32_t i = 0; i < k; ++i) {
          const float* a = &accum_[((size_t(y) * k + j) * s.grid_width + size_t(x) * k + i) * 4];
          for (int ch = 0; ch < 4; ++ch) sum[ch] += a[ch];
        }
      float* out = img.pixel(x, y);
      for (int ch = 0; ch < 4; ++ch) out[ch] = std::clamp(sum[ch] * inv, 0.f, 1.f);
    }
  }
  return img;
}

Image flatten_over(const Image& src, const float background[3]) {
  Image out = src;
  for (size_t i = 0; i < out.rgba.size(); i += 4) {
    const float t = 1.f - src.rgba[i + 3];
    for (int ch = 0; ch < 3; ++ch) out.rgba[i + ch] = std::clamp(src.rgba[i + ch] + t * background[ch], 0.f, 1.f);
    out.rgba[i + 3] = 1.f;
  }
  return out;
}

}  // namespace volmem::render
