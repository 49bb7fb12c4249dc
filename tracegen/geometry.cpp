#include "geometry.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "status.h"
#include "trace_model.h"

namespace volmem::tracegen {
namespace {

double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
void cross3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
double norm3(const double a[3]) { return std::sqrt(dot3(a, a)); }

void relative_spacing(const VolumeInfo& vol, double rel[3]) {
  const double smin = std::min({vol.spacing[0], vol.spacing[1], vol.spacing[2]});
  if (!(smin > 0)) throw Error(vol.spec, "spacing", "voxel spacing must be positive");
  for (int a = 0; a < 3; ++a) rel[a] = vol.spacing[a] / smin;
}

// World extent of the sampled box [0, dim-1] and half the longest extent (the normalisation scale).
double half_extent(const VolumeInfo& vol, const double rel[3], double extent[3]) {
  double longest = 0;
  for (int a = 0; a < 3; ++a) {
    extent[a] = (double(vol.dims[a]) - 1) * rel[a];
    longest = std::max(longest, extent[a]);
  }
  if (!(longest > 0)) throw Error(vol.spec, "dimensions", "the volume needs at least two voxels along some axis");
  return longest / 2;
}

// floor(a / b) and ceil(a / b) for b > 0.
int64_t floor_div(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int64_t ceil_div(int64_t a, int64_t b) { return a >= 0 ? (a + b - 1) / b : -((-a) / b); }

void fill(google::protobuf::RepeatedField<double>* f, const double v[3]) {
  f->Clear();
  for (int i = 0; i < 3; ++i) f->Add(v[i]);
}

// FrameInfo.geometry from the frame's fields.
void fill_slice_geometry(FrameGeometry* gp, double rear_spacing) {
  FrameGeometry& g = *gp;
  pb::SliceGeometry& s = g.slice;
  s.set_grid_width(g.grid_w);
  s.set_grid_height(g.grid_h);
  s.set_supersample(g.k);
  s.set_slice_count(g.slices);
  s.set_slice_spacing(g.spacing);
  s.set_rear_sample_spacing(rear_spacing);
  s.set_perspective(g.perspective);
  fill(s.mutable_view_dir(), g.dir);
  double origin[3];
  for (int i = 0; i < 3; ++i) origin[i] = g.eye[i] + g.first_depth * g.dir[i];
  fill(s.mutable_first_slice_origin(), origin);
  s.set_first_slice_depth(g.first_depth);
  fill(s.mutable_eye(), g.eye);
  fill(s.mutable_u_axis(), g.u);
  fill(s.mutable_v_axis(), g.v);
  if (g.perspective) s.set_tan_half_fov(g.tan_y);
  else s.set_parallel_half_width(g.half_w);
}

uint32_t paper_edge_of(const double extent[3]) {
  const double longest = std::max({extent[0], extent[1], extent[2]});
  return uint32_t(std::llround(longest)) + 1;
}

// PAPER framing (DESIGN §2.1): the paper's image data set, N slices of N x N samples at spacing one world
// voxel, centred on the volume centre: its depth centre is the centre's depth along the viewing
// direction, its cross-section is centred on the view axis (on the volume centre when the camera looks
// at it, as orbits do). Parallel: a box. Perspective: the rearmost slice has sample spacing exactly 1
// (the anti-aliasing limit) and nearer slices are denser, so the stack is a frustum; the camera's field
// of view (or parallel height) is not used. Slices in front of the near plane are dropped; samples
// outside the volume are clipped by the rows' active columns as in FIT.
void paper_framing(const VolumeInfo& vol, const pb::Camera& cam, const pb::RendererSettings& rs,
                   const double extent[3], double scale, FrameGeometry* gp) {
  FrameGeometry& g = *gp;
  const uint32_t n = paper_edge_of(extent);
  if (n > kMaxGridEdge)
    throw Error(vol.spec, "paper framing", "the image data set's edge " + std::to_string(n) + " is above " +
                                               std::to_string(kMaxGridEdge));
  if (rs.image_width() != n || rs.image_height() != n)
    throw Error("", "image size",
                std::to_string(rs.image_width()) + "x" + std::to_string(rs.image_height()) +
                    " does not match the paper framing, whose image is the image data set's cross-section " +
                    std::to_string(n) + "x" + std::to_string(n) + " (one sample per voxel of the longest edge)");
  if (rs.slice_spacing() != 1)
    throw Error("", "renderer.slice_spacing", "the paper framing samples at the volume's resolution: must be 1");
  if (rs.max_rear_spacing() != 1)
    throw Error("", "renderer.max_rear_spacing", "the paper framing puts the rear slice at one voxel: must be 1");
  double c[3];
  for (int a = 0; a < 3; ++a) c[a] = extent[a] / 2 - g.eye[a];
  const double dc = dot3(c, g.dir);  // depth of the volume centre
  const double half = (double(n) - 1) / 2;
  const double rear = dc + half;
  g.spacing = 1;
  g.k = 1;
  g.grid_w = g.grid_h = n;
  g.first_depth = dc - half;
  g.slices = n;
  const double near_world = cam.near() * scale;
  if (g.first_depth < near_world) {  // drop whole slices, keeping the lattice (and the rear slice)
    const double skip = std::ceil(near_world - g.first_depth);
    if (skip >= double(n)) {
      g.slices = 0;
    } else {
      g.slices = n - uint32_t(skip);
      g.first_depth += skip;
    }
  }
  double rear_spacing = 1;
  if (g.perspective) {
    // tan chosen so the rear slice's N samples span N voxels; a stack wholly behind the eye (no
    // slices) keeps the camera's field of view.
    g.tan_y = g.tan_x = rear > near_world ? double(n) / (2 * rear) : std::tan(cam.fov_deg() * std::numbers::pi / 360.0);
    if (g.slices) rear_spacing = rear * 2 * g.tan_x / double(n);
  } else {
    g.half_w = g.half_h = double(n) / 2;
  }
  g.slice.set_rear_sample_spacing(rear_spacing);
}

}  // namespace

uint32_t paper_edge(const VolumeInfo& volume) {
  double rel[3], extent[3];
  relative_spacing(volume, rel);
  half_extent(volume, rel, extent);
  return paper_edge_of(extent);
}

void normalised_to_world(const VolumeInfo& volume, const double n[3], double w[3]) {
  double rel[3], extent[3];
  relative_spacing(volume, rel);
  const double scale = half_extent(volume, rel, extent);
  for (int a = 0; a < 3; ++a) w[a] = n[a] * scale + extent[a] / 2;
}

FrameGeometry compute_geometry(const VolumeInfo& vol, const pb::Camera& cam, const pb::RendererSettings& rs) {
  FrameGeometry g;
  for (int a = 0; a < 3; ++a) g.dims[a] = vol.dims[a];
  relative_spacing(vol, g.rel);
  double extent[3];
  const double scale = half_extent(vol, g.rel, extent);

  if (rs.image_width() == 0 || rs.image_height() == 0) throw Error("", "image size", "width and height must be > 0");
  if (!(rs.slice_spacing() > 0)) throw Error("", "renderer.slice_spacing", "must be > 0");
  if (!(rs.max_rear_spacing() > 0)) throw Error("", "renderer.max_rear_spacing", "must be > 0");

  const double pos[3] = {cam.position().x(), cam.position().y(), cam.position().z()};
  const double at[3] = {cam.look_at().x(), cam.look_at().y(), cam.look_at().z()};
  double up[3] = {cam.up().x(), cam.up().y(), cam.up().z()};
  if (up[0] == 0 && up[1] == 0 && up[2] == 0) up[1] = 1;
  double target[3];
  normalised_to_world(vol, pos, g.eye);
  normalised_to_world(vol, at, target);
  for (int i = 0; i < 3; ++i) g.dir[i] = target[i] - g.eye[i];
  const double dist = norm3(g.dir);
  if (!(dist > 1e-9 * scale)) throw Error("", "camera.position", "the camera sits on its look_at point");
  for (double& d : g.dir) d /= dist;
  cross3(g.dir, up, g.u);
  const double un = norm3(g.u);
  if (!(un > 1e-9 * norm3(up))) throw Error("", "camera.up", "the up vector is parallel to the viewing direction");
  for (double& d : g.u) d /= un;
  cross3(g.u, g.dir, g.v);

  g.perspective = cam.projection() == pb::Camera::PERSPECTIVE;
  if (rs.framing() == pb::RendererSettings::PAPER) {
    paper_framing(vol, cam, rs, extent, scale, &g);
    fill_slice_geometry(&g, g.slice.rear_sample_spacing());
    return g;
  }
  const double aspect = double(rs.image_width()) / double(rs.image_height());
  if (g.perspective) {
    g.tan_y = std::tan(cam.fov_deg() * std::numbers::pi / 360.0);
    g.tan_x = g.tan_y * aspect;
  } else {
    g.half_h = cam.parallel_height() * scale / 2;
    g.half_w = g.half_h * aspect;
  }

  // Depth range of the sampled box along the viewing direction, clipped by the near plane.
  double dmin = 1e300, dmax = -1e300;
  for (int corner = 0; corner < 8; ++corner) {
    double p[3];
    for (int a = 0; a < 3; ++a) p[a] = ((corner >> a) & 1 ? extent[a] : 0) - g.eye[a];
    const double d = dot3(p, g.dir);
    dmin = std::min(dmin, d);
    dmax = std::max(dmax, d);
  }
  const double near_world = cam.near() * scale;
  g.spacing = rs.slice_spacing();
  g.first_depth = std::max(dmin, near_world);
  g.slices = dmax < g.first_depth ? 0 : uint32_t(std::floor((dmax - g.first_depth) / g.spacing)) + 1;

  // Anti-aliasing: the rearmost slice's sample spacing (both grid axes; equal for square pixels) must
  // not exceed max_rear_spacing.
  const double rear = g.first_depth + (g.slices ? g.slices - 1 : 0) * g.spacing;
  const double spacing1 = g.perspective ? std::max(rear * 2 * g.tan_x / rs.image_width(), rear * 2 * g.tan_y / rs.image_height())
                                        : std::max(2 * g.half_w / rs.image_width(), 2 * g.half_h / rs.image_height());
  const double need = std::ceil(spacing1 / rs.max_rear_spacing() - 1e-9);
  if (need > kMaxSupersample)
    throw Error("", "image size",
                "the image is too small for the anti-aliasing rule (needs supersample " + std::to_string(int64_t(need)) +
                    " > " + std::to_string(kMaxSupersample) + "); use a larger image or a larger max_rear_spacing");
  g.k = uint32_t(std::max(1.0, need));
  if (uint64_t(rs.image_width()) * g.k > kMaxGridEdge || uint64_t(rs.image_height()) * g.k > kMaxGridEdge)
    throw Error("", "image size", "resample grid edge above " + std::to_string(kMaxGridEdge));
  g.grid_w = rs.image_width() * g.k;
  g.grid_h = rs.image_height() * g.k;

  fill_slice_geometry(&g, spacing1 / g.k);
  return g;
}

void FrameGeometry::row_dda(uint32_t s, uint32_t row, int64_t p0[3], int64_t step[3]) const {
  const double d = first_depth + double(s) * spacing;
  double start[3], delta[3];
  if (perspective) {
    const double x0 = (1.0 / grid_w - 1) * tan_x;  // tangent of column 0's centre
    const double y = (1 - (2.0 * row + 1) / grid_h) * tan_y;
    const double dx = 2 * tan_x / grid_w;
    for (int i = 0; i < 3; ++i) {
      start[i] = eye[i] + d * (dir[i] + x0 * u[i] + y * v[i]);
      delta[i] = d * dx * u[i];
    }
  } else {
    const double x0 = (1.0 / grid_w - 1) * half_w;
    const double y = (1 - (2.0 * row + 1) / grid_h) * half_h;
    const double dx = 2 * half_w / grid_w;
    for (int i = 0; i < 3; ++i) {
      start[i] = eye[i] + d * dir[i] + x0 * u[i] + y * v[i];
      delta[i] = dx * u[i];
    }
  }
  for (int i = 0; i < 3; ++i) {
    p0[i] = std::llround(start[i] / rel[i] * double(kFixedOne));
    step[i] = std::llround(delta[i] / rel[i] * double(kFixedOne));
  }
}

bool active_columns(const int64_t p0[3], const int64_t step[3], const uint32_t dims[3], uint32_t grid_w,
                    uint32_t* lo_out, uint32_t* hi_out) {
  int64_t lo = 0, hi = int64_t(grid_w) - 1;  // inclusive
  for (int a = 0; a < 3 && lo <= hi; ++a) {
    if (dims[a] < 2) { lo = 1; hi = 0; break; }
    const int64_t top = (int64_t(dims[a]) - 1) * kFixedOne - 1;  // largest allowed position
    const int64_t p = p0[a], st = step[a];
    if (st == 0) {
      if (p < 0 || p > top) { lo = 1; hi = 0; }
    } else if (st > 0) {  // 0 <= p + c st <= top
      lo = std::max(lo, ceil_div(-p, st));
      hi = std::min(hi, floor_div(top - p, st));
    } else {
      const int64_t m = -st;  // p - c m >= 0  and  p - c m <= top
      hi = std::min(hi, floor_div(p, m));
      lo = std::max(lo, ceil_div(p - top, m));
    }
  }
  if (lo > hi) {
    *lo_out = *hi_out = 0;
    return false;
  }
  *lo_out = uint32_t(lo);
  *hi_out = uint32_t(hi + 1);
  return true;
}

}  // namespace volmem::tracegen
