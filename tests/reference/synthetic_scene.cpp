#include "synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "frame_summary.h"
#include "need_lists.h"
#include "trace_builder.h"
#include "trace_io.h"

namespace volmem::testscene {
namespace {

struct V3 {
  double x, y, z;
};
V3 make(const double a[3]) { return {a[0], a[1], a[2]}; }
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator*(double s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
V3 normalized(V3 a) { return (1.0 / std::sqrt(dot(a, a))) * a; }
double comp(V3 a, int i) { return i == 0 ? a.x : (i == 1 ? a.y : a.z); }

void set3(double out[3], double x, double y, double z) {
  out[0] = x;
  out[1] = y;
  out[2] = z;
}

}  // namespace

std::vector<SyntheticCamera> make_path(PathKind kind, bool perspective, uint32_t dim, uint32_t frames,
                                       uint32_t image) {
  std::vector<SyntheticCamera> out;
  const double c = (dim - 1) / 2.0;
  const double D = dim;  // as double: -D must not wrap
  for (uint32_t f = 0; f < frames; ++f) {
    SyntheticCamera cam;
    cam.perspective = perspective;
    cam.width = cam.height = image;
    cam.half_width = D * 0.8;
    const double t = frames > 1 ? double(f) / (frames - 1) : 0.0;
    switch (kind) {
      case PathKind::kOrbit: {  // circling outside at 2.2 edges, 20 degrees elevation, 60 degree sweep
        double az = 0.35 + t * 1.05, el = 0.35, r = D * 2.2;
        set3(cam.eye, c + r * std::cos(el) * std::cos(az), c + r * std::sin(el), c + r * std::cos(el) * std::sin(az));
        set3(cam.look_at, c, c, c);
        cam.fov_deg = 30;
        break;
      }
      case PathKind::kFlyThrough: {  // from outside the front face into the volume, slightly oblique
        double z = -D * 1.2 + t * D * 1.4;
        set3(cam.eye, c + 0.13 * D, c - 0.07 * D, z);
        set3(cam.look_at, c, c, z + D);
        cam.fov_deg = 50;
        break;
      }
      case PathKind::kWalkThrough: {  // inside, along a corridor near the floor, looking ahead
        double x = D * (0.15 + 0.5 * t);
        set3(cam.eye, x, D * 0.2, D * 0.3);
        set3(cam.look_at, x + D, D * 0.25, D * 0.55);
        cam.fov_deg = 60;
        cam.half_width = D * 0.3;
        break;
      }
    }
    out.push_back(cam);
  }
  return out;
}

FrameTrace synthetic_frame(uint32_t frame, const uint32_t dims[3], uint32_t subcube_edge,
                           const SyntheticCamera& camera) {
  FrameBuilder builder(frame, dims, subcube_edge);
  const V3 eye = make(camera.eye);
  const V3 d = normalized(make(camera.look_at) - eye);
  const V3 u = normalized(cross(d, make(camera.up)));
  const V3 v = cross(u, d);
  // Depth range: the volume's corners projected on the view direction.
  double t_min = 1e300, t_max = -1e300;
  for (int corner = 0; corner < 8; ++corner) {
    V3 p{(corner & 1) ? dims[0] - 1.0 : 0.0, (corner & 2) ? dims[1] - 1.0 : 0.0, (corner & 4) ? dims[2] - 1.0 : 0.0};
    double t = dot(p - eye, d);
    t_min = std::min(t_min, t);
    t_max = std::max(t_max, t);
  }
  if (camera.perspective) t_min = std::max(t_min, camera.near);
  t_max = std::min(t_max, camera.far);
  const int64_t limit[3] = {int64_t(dims[0] - 1) * kFixedOne, int64_t(dims[1] - 1) * kFixedOne,
                            int64_t(dims[2] - 1) * kFixedOne};
  uint32_t slice = 0;
  for (;; ++slice) {
    const double t = t_min + slice * camera.slice_spacing;  // exactly the geometry's slice depth
    if (t > t_max) break;
    const double spacing = camera.perspective
                               ? 2.0 * t * std::tan(camera.fov_deg * M_PI / 360.0) / camera.height
                               : 2.0 * camera.half_width / camera.width;
    const V3 centre = eye + t * d;
    int64_t step[3];
    for (int a = 0; a < 3; ++a) step[a] = std::llround(comp(spacing * u, a) * kFixedOne);
    for (uint32_t j = 0; j < camera.height; ++j) {
      const V3 row0 = centre + ((0.5 - camera.width / 2.0) * spacing) * u + ((j + 0.5 - camera.height / 2.0) * spacing) * v;
      int64_t p0[3];
      for (int a = 0; a < 3; ++a) p0[a] = std::llround(comp(row0, a) * kFixedOne);
      for (uint32_t i = 0; i < camera.width; ++i) {
        int64_t p[3];
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
          p[a] = p0[a] + int64_t(i) * step[a];
          inside = inside && p[a] >= 0 && p[a] < limit[a];
        }
        if (inside) builder.add_sample(slice, j, i, p[0], p[1], p[2]);
      }
    }
  }
  FrameTrace out = builder.finish();
  // The slice geometry, in tracegen's conventions (tracegen/geometry.cpp): unit u and v axes with v
  // pointing up the image (row 0 is the top row), depth of slice s = first_slice_depth + s * spacing.
  pb::SliceGeometry* g = out.info.mutable_geometry();
  g->set_grid_width(camera.width);
  g->set_grid_height(camera.height);
  g->set_supersample(1);
  g->set_slice_count(slice);
  g->set_slice_spacing(camera.slice_spacing);
  const double rear = t_min + (slice ? slice - 1 : 0) * camera.slice_spacing;
  g->set_rear_sample_spacing(camera.perspective ? 2.0 * rear * std::tan(camera.fov_deg * M_PI / 360.0) / camera.height
                                                : 2.0 * camera.half_width / camera.width);
  g->set_perspective(camera.perspective);
  const V3 origin = eye + t_min * d;
  const V3 v_up = -1.0 * v;
  for (int a = 0; a < 3; ++a) {
    g->add_view_dir(comp(d, a));
    g->add_first_slice_origin(comp(origin, a));
    g->add_eye(comp(eye, a));
    g->add_u_axis(comp(u, a));
    g->add_v_axis(comp(v_up, a));
  }
  g->set_first_slice_depth(t_min);
  if (camera.perspective) {
    g->set_tan_half_fov(std::tan(camera.fov_deg * M_PI / 360.0));
  } else {
    g->set_parallel_half_width(camera.half_width);
  }
  return out;
}

uint64_t write_synthetic_trace(const std::string& path, const std::string& volume_spec, const uint32_t dims[3],
                               uint32_t subcube_edge, const std::vector<SyntheticCamera>& cameras) {
  pb::TraceHeader header;
  header.set_tool_version("synthetic-test-scene");
  pb::VolumeRef* vol = header.mutable_volume();
  vol->set_spec(volume_spec);
  vol->set_dim_x(dims[0]);
  vol->set_dim_y(dims[1]);
  vol->set_dim_z(dims[2]);
  vol->set_voxel_type("float32");
  vol->set_value_lo(0);
  vol->set_value_hi(1);
  header.mutable_renderer()->set_subcube_edge(subcube_edge);
  pb::TransferFunction* tf = header.mutable_transfer();
  tf->set_name("synthetic-ramp");
  for (double v : {0.0, 0.5, 1.0}) {
    pb::TransferPoint* p = tf->add_points();
    p->set_value(v);
    p->set_r(v);
    p->set_g(0.5);
    p->set_b(1 - v);
    p->set_alpha(v * 0.05);
  }
  header.mutable_shading();
  header.mutable_renderer()->set_image_width(cameras.empty() ? 1 : cameras[0].width);
  header.mutable_renderer()->set_image_height(cameras.empty() ? 1 : cameras[0].height);
  header.set_frame_count(uint32_t(cameras.size()));
  header.add_levels("subcube");
  header.add_levels("voxel");
  TraceWriter writer(path, header);
  uint64_t samples = 0;
  for (uint32_t f = 0; f < cameras.size(); ++f) {
    FrameTrace frame = synthetic_frame(f, dims, subcube_edge, cameras[f]);
    samples += frame.sample_count();
    writer.add_frame(frame, nullptr);
  }
  writer.finish();
  return samples;
}

const std::vector<SceneCase>& scene_cases() {
  static const std::vector<SceneCase> cases = {
      {"orbit-perspective", PathKind::kOrbit, true},
      {"orbit-parallel", PathKind::kOrbit, false},
      {"fly-through-perspective", PathKind::kFlyThrough, true},
      {"fly-through-parallel", PathKind::kFlyThrough, false},
      {"walk-through-perspective", PathKind::kWalkThrough, true},
  };
  return cases;
}

}  // namespace volmem::testscene

namespace volmem::testscene {

void copy_as_recorded(const std::string& from, const std::string& to) {
  TraceReader r(from);
  TraceWriter w(to, r.header());
  for (uint32_t f = 0; f < r.frame_count(); ++f) {
    FrameTrace t = r.read_frame(f, StreamSelection{true, true});
    *t.info.mutable_summary() = compute_frame_summary(t, 0);
    compute_need_lists(t);
    w.add_frame(t, nullptr);
  }
  w.finish();
}

}  // namespace volmem::testscene
