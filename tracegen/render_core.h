// The per-sample mathematics of the volume renderer, shared by tracegen (which renders) and replay (which
// re-renders from the voxels its modelled memory returned). Everything a sample's colour depends on is
// here: the transfer-function lookup table, Phong shading, slice-spacing opacity correction and the
// front-to-back compositor with its kxk box filter. The image depends only on
//   * the trace header (transfer function, shading, renderer settings, volume spacing),
//   * the frame's SliceGeometry,
//   * the rows of the frame in render order (FrameTrace order) and, per sample, its fixed-point position,
//     its grid column and the 8 voxels of its 2x2x2 neighbourhood,
// so a replay that feeds the same voxels in the same order gets a bit-identical image.
//
// Usage (replay):
//   RenderSetup setup = RenderSetup::from_trace(header, frame.info.geometry());
//   Compositor comp(setup);
//   for (const RowRecord& row : frame.rows) {
//     comp.begin_row(row.slice, row.v);
//     for_each_sample(frame, row, [&](uint32_t c, int64_t x, int64_t y, int64_t z) {
//       uint16_t vox[8];  // vox[dx | dy<<1 | dz<<2] = voxel (bx+dx, by+dy, bz+dz), b = p >> kFracBits
//       ...fetch...
//       comp.add_sample(vox, x, y, z, c);
//     });
//   }
//   Image img = comp.finish();
#pragma once
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "image.h"
#include "render_kernel.h"
#include "scene.pb.h"
#include "trace.pb.h"
#include "trace_model.h"

namespace volmem::render {

inline constexpr uint32_t kLutSize = 65536;  // one entry per quantised 16-bit value

// Piecewise-linear transfer function tabulated over the 16-bit value range. Entry i describes the
// stored value i (normalised value i/65535): colour r,g,b and the extinction sigma = -ln(1 - alpha),
// alpha being the opacity per unit length (one voxel). Opacity for a path length L is then
// 1 - exp(-sigma*L) = 1 - (1-alpha)^L, the usual slice-spacing correction.
struct TransferLut {
  std::vector<float> entries;           // kLutSize * 4: r, g, b, sigma
  std::vector<float> sigma;             // kLutSize: sigma alone, a compact table for the transparency test
  std::vector<uint32_t> opaque_prefix;  // kLutSize + 1: number of entries with sigma > 0 below index i

  // Throws volmem::Error(source, "point <k>", problem) on fewer than two points, unsorted values,
  // values outside [0,1] or colours/opacities outside [0,1].
  static TransferLut build(const pb::TransferFunction& tf, const std::string& source = "transfer function");
  // True iff every value in [lo, hi] has zero opacity (used by space leaping).
  bool transparent_range(uint32_t lo, uint32_t hi) const {
    return opaque_prefix[hi + 1] == opaque_prefix[lo];
  }
};

// Premultiplied colour and opacity of one sample after shading and opacity correction.
struct Rgba {
  float r = 0, g = 0, b = 0, a = 0;
};

// Everything the per-sample function and the compositor need, flattened for the hot loop.
struct RenderSetup {
  TransferLut lut;
  // Shading (Phong, two-sided). Directions are unit vectors in world coordinates (voxel axes, scaled by
  // the voxel spacing relative to the smallest spacing). light points from the sample towards the light;
  // half is the Blinn half vector between light and viewer (viewer = -view_dir).
  float ambient = 0.2f, diffuse = 0.7f, specular = 0.3f, shininess = 20.f;
  float light[3] = {0, 0, 1}, half[3] = {0, 0, 1};
  bool headlight = true;
  float gradient_threshold = 1e-6f;    // in normalised value per world voxel
  float grad_scale[3] = {1, 1, 1};     // d(normalised value)/d(world) per unit index difference, per axis
  // Grid and slices.
  uint32_t grid_width = 0, grid_height = 0, supersample = 1;
  uint32_t image_width = 0, image_height = 0;
  uint32_t slice_count = 0;
  float slice_spacing = 1.f;           // world voxels between slices along view_dir
  // Path length through one slab for each grid pixel: slice_spacing * sqrt(1 + x_c^2 + y_v^2) in
  // perspective (x_c, y_v: tangents of the pixel ray), slice_spacing in parallel projection. Stored as
  // the squared tangents so that length = slice_spacing * sqrt(1 + col_tan2[c] + row_tan2[v]).
  std::vector<float> col_tan2, row_tan2;
  bool perspective = false;
  // Parallel projection (one path length for every sample): alpha per LUT entry, 1 - exp(-sigma * L),
  // the same float expression shade_sample would evaluate; empty in perspective.
  std::vector<float> alpha_fixed;
  // Shadows: light buffer carried slice to slice (see Compositor).
  bool shadows = false;
  double eye[3] = {0, 0, 0}, view_dir[3] = {0, 0, 1}, u_axis[3] = {1, 0, 0}, v_axis[3] = {0, 1, 0};
  double first_slice_depth = 0, tan_x = 0, tan_y = 0, half_w = 0, half_h = 0;
  double light_world[3] = {0, 0, 1};

  // Built from the trace header and one frame's geometry. Throws volmem::Error on inconsistent input.
  static RenderSetup from_trace(const pb::TraceHeader& header, const pb::SliceGeometry& geometry);
  static RenderSetup from_parts(const pb::TransferFunction& tf, const pb::ShadingParams& shading,
                                const pb::RendererSettings& renderer, const pb::VolumeRef& volume,
                                const pb::SliceGeometry& geometry);

  float path_length(uint32_t c, uint32_t v) const {
    return perspective ? slice_spacing * std::sqrt(1.f + col_tan2[c] + row_tan2[v]) : slice_spacing;
  }
};

// Shades one sample. vox[i], i = dx | dy<<1 | dz<<2, is voxel (bx+dx, by+dy, bz+dz) with base
// b = p >> kFracBits on each axis; the interpolation weights are the fraction bits of p. (c, v) is the
// sample's grid pixel; incident is the fraction of the light that reaches the sample (1 without
// shadows). Returns the premultiplied colour and the spacing-corrected opacity. A transparent value
// returns exactly zero, so skipping it (space leaping) leaves the image bit-identical.
inline Rgba shade_sample(const RenderSetup& s, const uint16_t vox[8], int64_t x, int64_t y, int64_t z,
                         uint32_t c, uint32_t v, float incident = 1.f) {
  constexpr float kInvOne = 1.f / float(kFixedOne);
  const float fx = float(x & (kFixedOne - 1)) * kInvOne;
  const float fy = float(y & (kFixedOne - 1)) * kInvOne;
  const float fz = float(z & (kFixedOne - 1)) * kInvOne;
  const float v0 = vox[0], v1 = vox[1], v2 = vox[2], v3 = vox[3];
  const float v4 = vox[4], v5 = vox[5], v6 = vox[6], v7 = vox[7];
  // Trilinear interpolation, x then y then z.
  const float c00 = v0 + fx * (v1 - v0), c10 = v2 + fx * (v3 - v2);
  const float c01 = v4 + fx * (v5 - v4), c11 = v6 + fx * (v7 - v6);
  const float c0 = c00 + fy * (c10 - c00), c1 = c01 + fy * (c11 - c01);
  const float value = c0 + fz * (c1 - c0);
  const uint32_t index = uint32_t(value + 0.5f);
  const float sigma = s.lut.sigma[index];
  if (sigma == 0.f) return Rgba{};
  const float* e = &s.lut.entries[size_t(index) * 4];
  const float alpha = s.alpha_fixed.empty() ? 1.f - std::exp(-sigma * s.path_length(c, v)) : s.alpha_fixed[index];
  // Analytic gradient of the trilinear interpolant (same 8 voxels), in world units.
  const float dx0 = (v1 - v0) + fy * ((v3 - v2) - (v1 - v0));
  const float dx1 = (v5 - v4) + fy * ((v7 - v6) - (v5 - v4));
  const float gx = (dx0 + fz * (dx1 - dx0)) * s.grad_scale[0];
  const float gy = ((c10 - c00) + fz * ((c11 - c01) - (c10 - c00))) * s.grad_scale[1];
  const float gz = (c1 - c0) * s.grad_scale[2];
  const float g2 = gx * gx + gy * gy + gz * gz;
  float shade_diffuse, shade_specular;
  if (g2 > s.gradient_threshold * s.gradient_threshold) {
    const float inv = 1.f / std::sqrt(g2);
    const float ndotl = std::fabs((gx * s.light[0] + gy * s.light[1] + gz * s.light[2]) * inv);
    const float ndoth = std::fabs((gx * s.half[0] + gy * s.half[1] + gz * s.half[2]) * inv);
    shade_diffuse = s.diffuse * ndotl;
    shade_specular = ndoth > 0.f ? s.specular * std::pow(ndoth, s.shininess) : 0.f;
  } else {  // flat region: no defined normal, lit as if facing the light, no highlight
    shade_diffuse = s.diffuse;
    shade_specular = 0.f;
  }
  const float lit = s.ambient + shade_diffuse * incident;
  const float spec = shade_specular * incident;
  Rgba out;
  out.r = std::fmin(e[0] * lit + spec, 1.f) * alpha;
  out.g = std::fmin(e[1] * lit + spec, 1.f) * alpha;
  out.b = std::fmin(e[2] * lit + spec, 1.f) * alpha;
  out.a = alpha;
  return out;
}

// Accumulates samples per grid pixel front to back with the over operator and box-filters the grid to
// the image. With shadows it also carries a light buffer slice to slice: light[c,v] is the fraction of
// the light reaching slice s at grid pixel (c,v). Passing from slice s to s+1, the light at each pixel is
// attenuated by that pixel's sample opacity on slice s, then moved along the light direction onto slice
// s+1 (bilinear resampling; light entering from outside the grid is 1). With the headlight the light
// travels along the pixel rays, so the buffer is per pixel (a light at the eye). Shadows cost no voxel
// accesses: the buffer is built from opacities the renderer has computed anyway.
class Compositor {
 public:
  explicit Compositor(const RenderSetup& setup);

  // Rows must arrive in render order (slice ascending, then v); call before the row's samples.
  void begin_row(uint32_t slice, uint32_t v) {
    if (setup_->shadows && slice != light_slice_) advance_light_to(slice);
    row_ = v;
  }
  // Shades and composites one sample of the current row at column c.
  void add_sample(const uint16_t vox[8], int64_t x, int64_t y, int64_t z, uint32_t c) {
    add_sample_at(vox, x, y, z, c, row_);
  }
  // The same for an explicit row v (the threaded renderer: each thread owns whole rows, and the light
  // buffer is advanced between slices by advance_light_to).
  void add_sample_at(const uint16_t vox[8], int64_t x, int64_t y, int64_t z, uint32_t c, uint32_t v) {
    const size_t pix = size_t(v) * setup_->grid_width + c;
    const float incident = setup_->shadows ? light_[pix] : 1.f;
    const Rgba s = shade_sample(*setup_, vox, x, y, z, c, v, incident);
    composite(pix, s);
  }
  // Shades a batch of samples of row v (columns in.col[], each at most once per row) through the
  // vectorised kernel and composites them: the same result, bit for bit, as add_sample_at on each.
  // Fills in.len and in.incident itself; out is the caller's scratch (one per thread).
  void add_batch(SampleBatch& in, BatchOut& out, uint32_t v);
  void composite(size_t pix, const Rgba& s) {
    float* acc = &accum_[pix * 4];
    const float t = 1.f - acc[3];
    acc[0] += t * s.r;
    acc[1] += t * s.g;
    acc[2] += t * s.b;
    acc[3] += t * s.a;
    if (setup_->shadows) slice_alpha_[pix] = s.a;
  }
  // Accumulated opacity of grid pixel (c, v): early ray termination compares it with its threshold.
  float opacity(uint32_t c, uint32_t v) const { return accum_[(size_t(v) * setup_->grid_width + c) * 4 + 3]; }

  // Advances the light buffer to slice s (no-op without shadows). begin_row calls it; the multi-threaded
  // renderer calls it once per slice between its barriers.
  void advance_light_to(uint32_t slice);
  // The final image: premultiplied RGBA of the volume alone (no background), each pixel the mean of its
  // supersample x supersample grid cells.
  Image finish() const;

 private:
  void light_step(uint32_t next_slice);

  const RenderSetup* setup_;
  KernelParams params_;
  void (*shade_)(const KernelParams&, const SampleBatch&, BatchOut&);
  std::vector<float> accum_;        // grid_width * grid_height * 4
  std::vector<float> light_, light_next_, slice_alpha_;
  uint32_t light_slice_ = 0;
  uint32_t row_ = 0;
};

// The batch shader's instruction-set path: the best the CPU supports, unless VOLMEM_SIMD=baseline|avx2|
// avx512 forces one (a forced path the CPU lacks is an error). Compositors built after set_simd_path use
// the new path (tests compare them).
SimdPath simd_path();
void set_simd_path(SimdPath path);  // throws volmem::Error if the CPU lacks it
bool simd_path_supported(SimdPath path);
const char* simd_path_name(SimdPath path);

// Flattens a premultiplied image over an opaque background colour (for PNG output); alpha becomes 1.
Image flatten_over(const Image& premultiplied, const float background[3]);

}  // namespace volmem::render
