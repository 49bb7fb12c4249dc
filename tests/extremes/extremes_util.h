// Helpers shared by the extremes suite (issue 7): temporary directories, running the real CLI binaries
// as child processes, a scene rendered in process with any camera, and the independent checks every
// geometry extreme runs (samples inside the volume, brute-force sample counts, sub-cube sets derived
// from the voxel stream).
#pragma once
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bricked_volume.h"
#include "geometry.h"
#include "recorder.h"
#include "renderer.h"
#include "scene.h"
#include "status.h"
#include "temp_dir.h"
#include "trace_io.h"
#include "trace_model.h"

extern char** environ;

namespace extremes {

namespace fs = std::filesystem;
namespace vt = volmem::tracegen;
namespace pb = volmem::pb;

// ------------------------------------------------------------------------------------------- files

using volmem::testing::TempDir;
using volmem::testing::read_all;

// Every file in dir whose name starts with prefix.
inline std::vector<std::string> files_with_prefix(const fs::path& dir, const std::string& prefix) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(prefix, 0) == 0) out.push_back(e.path().string());
  return out;
}

// ------------------------------------------------------------------------------------ child process

struct CliResult {
  int exit_code = -1;   // exit status, or 128 + signal when the child died of a signal
  std::string output;   // stdout and stderr together
};

// Starts argv[0] with stdout+stderr to out_file; returns the child's pid (the caller waits).
inline pid_t spawn_cli(const std::vector<std::string>& argv, const std::string& out_file) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("posix_spawn " + argv[0] + " failed");
  return pid;
}

inline int wait_exit_code(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

inline CliResult run_cli(const std::vector<std::string>& argv) {
  char pattern[] = "/tmp/volmem-extremes-out-XXXXXX";
  const int fd = mkstemp(pattern);
  if (fd < 0) throw std::runtime_error("mkstemp failed");
  ::close(fd);
  CliResult r;
  r.exit_code = wait_exit_code(spawn_cli(argv, pattern));
  r.output = read_all(pattern);
  ::unlink(pattern);
  return r;
}

inline const std::string kTracegen = VOLMEM_TRACEGEN_BIN;
inline const std::string kReplay = VOLMEM_REPLAY_BIN;
inline const std::string kAnalysis = VOLMEM_ANALYSIS_BIN;
inline const std::string kSourceDir = VOLMEM_SOURCE_DIR;
inline std::string memory_config(const std::string& name) { return kSourceDir + "/configs/memory/" + name + ".pbtxt"; }

// ------------------------------------------------------------------------------------------ scenes

// A volume, header and renderer set up in process; render() takes any camera.
struct Scene {
  vt::RecordRequest req;
  std::unique_ptr<volmem::VolumeSource> source;
  std::unique_ptr<vt::BrickedVolume> volume;
  pb::TraceHeader header;
  std::unique_ptr<vt::FrameRenderer> renderer;

  explicit Scene(const vt::RecordRequest& r) : req(r) {
    source = volmem::open_volume(req.volume_spec);
    header = vt::make_header(req, source->info());
    volume = std::make_unique<vt::BrickedVolume>(*source, req.subcube_edge);
    renderer = std::make_unique<vt::FrameRenderer>(*volume, header);
  }
  vt::RenderedFrame render(const pb::Camera& cam, uint32_t threads = 1, uint32_t frame = 0) const {
    vt::RenderOptions o;
    o.threads = threads;
    o.record_subcubes = req.record_subcubes;
    o.record_voxels = req.record_voxels;
    vt::RenderedFrame f = renderer->render(frame, cam, o);
    vt::fill_hashes(&f.trace);
    return f;
  }
  const uint32_t* dims() const { return source->info().dims; }
};

inline vt::RecordRequest request(const std::string& volume, uint32_t w, uint32_t h) {
  vt::RecordRequest r;
  r.volume_spec = volume;
  r.path_spec = "orbit:frames=1";
  r.width = w;
  r.height = h;
  r.quiet = true;
  return r;
}

inline pb::Camera camera(double px, double py, double pz, double ax = 0, double ay = 0, double az = 0,
                         double ux = 0, double uy = 1, double uz = 0) {
  pb::Camera c;
  c.mutable_position()->set_x(px);
  c.mutable_position()->set_y(py);
  c.mutable_position()->set_z(pz);
  c.mutable_look_at()->set_x(ax);
  c.mutable_look_at()->set_y(ay);
  c.mutable_look_at()->set_z(az);
  c.mutable_up()->set_x(ux);
  c.mutable_up()->set_y(uy);
  c.mutable_up()->set_z(uz);
  return c;
}

inline pb::Camera parallel(pb::Camera c, double height = 2.4) {
  c.set_projection(pb::Camera::PARALLEL);
  c.set_parallel_height(height);
  return c;
}
inline pb::Camera with_fov(pb::Camera c, double fov_deg) {
  c.set_fov_deg(fov_deg);
  return c;
}
inline pb::Camera with_near(pb::Camera c, double near) {
  c.set_near(near);
  return c;
}

// The 2048^3 walk-through camera: inside a corner, looking along the diagonal, 0.2 deg field of view.
inline pb::Camera corner_walk_camera() { return with_fov(camera(-0.98, -0.97, -0.99, 1, 1, 1), 0.2); }

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Writes frames to a trace file through the real container writer.
inline void write_trace(const std::string& path, const pb::TraceHeader& header_in,
                        std::vector<vt::RenderedFrame>& frames) {
  pb::TraceHeader header = header_in;
  header.set_frame_count(uint32_t(frames.size()));
  volmem::TraceWriter w(path, header);
  for (auto& f : frames) w.add_frame(f.trace, &f.image);
  w.finish();
}

// -------------------------------------------------------------------------------- independent checks

// The fixed-point error bound of a recorded position (formats/trace_model.h: 16 fraction bits, int64):
// p0 and step are each rounded once to the nearest 2^-16, so column c is off the exact double-precision
// ray position by at most (1 + c) * 2^-17 voxel per axis (plus double rounding, far below).
inline double position_error_bound(uint32_t column) { return (1.0 + column) / double(int64_t{1} << 17) + 1e-9; }

// Position (index units) of grid point (s, v, c), computed in double straight from the recorded slice
// geometry (eye, axes, first depth, spacing, field of view) for an isotropic volume.
inline void exact_position(const pb::SliceGeometry& g, uint32_t s, uint32_t v, uint32_t c, double out[3]) {
  const double d = g.first_slice_depth() + s * g.slice_spacing();
  const double aspect = double(g.grid_width()) / g.grid_height();
  const double cx = 2.0 * (c + 0.5) / g.grid_width() - 1, cy = 1 - 2.0 * (v + 0.5) / g.grid_height();
  for (int i = 0; i < 3; ++i) {
    if (g.perspective()) {
      const double ty = g.tan_half_fov(), tx = ty * aspect;
      out[i] = g.eye(i) + d * (g.view_dir(i) + cx * tx * g.u_axis(i) + cy * ty * g.v_axis(i));
    } else {
      const double hw = g.parallel_half_width(), hh = hw / aspect;
      out[i] = g.eye(i) + d * g.view_dir(i) + cx * hw * g.u_axis(i) + cy * hh * g.v_axis(i);
    }
  }
}

struct FrameCheck {
  uint64_t samples = 0;          // recorded
  uint64_t brute_force = 0;      // grid points the exact integer DDA puts inside, counted column by column
  uint64_t surely_inside = 0;    // grid points inside by more than the error bound (double precision)
  uint64_t possibly_inside = 0;  // grid points not outside by more than the error bound
  uint64_t distinct_subcubes = 0;
  uint32_t max_subcubes_per_slice = 0;
  double max_position_error = 0;  // recorded vs double-precision, in voxels
  double min_depth = 1e300;       // smallest sample depth along the view direction (index units)
};

// Runs every geometry invariant on one rendered frame. `complete` means nothing may drop samples (no
// early termination, no space leaping): then the recorded samples must be exactly the grid points inside
// the volume. Uses gtest assertions; returns the counts for case-specific checks.
inline FrameCheck check_frame(const Scene& scene, const vt::RenderedFrame& rf, bool complete = true) {
  FrameCheck fc;
  const volmem::FrameTrace& t = rf.trace;
  const pb::SliceGeometry& g = t.info.geometry();
  const uint32_t* dims = scene.dims();
  const uint32_t n = t.subcube_edge;
  const uint64_t gx = (dims[0] + n - 1) / n, gy = (dims[1] + n - 1) / n, gz = (dims[2] + n - 1) / n;
  const uint32_t W = g.grid_width(), H = g.grid_height(), S = g.slice_count();
  const int64_t one = volmem::kFixedOne;

  // Sampled points of the grid, one bit per (s, v, c): a sample taken twice would find its bit set.
  std::vector<uint8_t> taken(size_t(S) * H * W, 0);
  std::vector<uint64_t> frame_ids;
  std::vector<uint64_t> slice_ids;
  uint32_t cur_slice = UINT32_MAX;
  auto close_slice = [&] {
    std::sort(slice_ids.begin(), slice_ids.end());
    slice_ids.erase(std::unique(slice_ids.begin(), slice_ids.end()), slice_ids.end());
    fc.max_subcubes_per_slice = std::max<uint32_t>(fc.max_subcubes_per_slice, uint32_t(slice_ids.size()));
    slice_ids.clear();
  };
  uint64_t expect_begin = 0;
  for (size_t ri = 0; ri < t.rows.size(); ++ri) {
    const volmem::RowRecord& r = t.rows[ri];
    if (ri > 0) {  // render order: slice-major, v ascending, each row once
      const volmem::RowRecord& p = t.rows[ri - 1];
      EXPECT_TRUE(r.slice > p.slice || (r.slice == p.slice && r.v > p.v)) << "row order at " << ri;
    }
    EXPECT_LT(r.slice, S);
    EXPECT_LT(r.v, H);
    EXPECT_EQ(r.sample_begin, expect_begin);
    expect_begin += r.sample_count;
    if (r.slice != cur_slice) {
      if (cur_slice != UINT32_MAX) close_slice();
      cur_slice = r.slice;
    }
    // Sub-cube first touches derived from the voxel stream alone.
    std::vector<volmem::SubcubeTouch> derived;
    std::vector<uint64_t> seen;
    uint32_t ordinal = 0, counted = 0;
    bool inside_ok = true;
    volmem::for_each_sample(t, r, [&](uint32_t c, int64_t x, int64_t y, int64_t z) {
      const int64_t p[3] = {x, y, z};
      for (int a = 0; a < 3; ++a)
        if (p[a] < 0 || p[a] >= (int64_t(dims[a]) - 1) * one) inside_ok = false;
      if (c >= W) inside_ok = false;
      if (inside_ok) {
        uint8_t& bit = taken[(size_t(r.slice) * H + r.v) * W + c];
        EXPECT_EQ(bit, 0) << "sample taken twice: slice " << r.slice << " row " << r.v << " column " << c;
        bit = 1;
      }
      double q[3];
      exact_position(g, r.slice, r.v, c, q);
      for (int a = 0; a < 3; ++a) {
        const double err = std::fabs(double(p[a]) / one - q[a]);
        fc.max_position_error = std::max(fc.max_position_error, err);
        EXPECT_LE(err, position_error_bound(c)) << "axis " << a << " column " << c;
      }
      double depth = 0;
      for (int a = 0; a < 3; ++a) depth += (double(p[a]) / one - g.eye(a)) * g.view_dir(a);
      fc.min_depth = std::min(fc.min_depth, depth);
      const int64_t b[3] = {x >> volmem::kFracBits, y >> volmem::kFracBits, z >> volmem::kFracBits};
      for (int i = 0; i < 8; ++i) {
        const uint64_t sx = uint64_t(b[0] + (i & 1)) / n, sy = uint64_t(b[1] + ((i >> 1) & 1)) / n,
                       sz = uint64_t(b[2] + ((i >> 2) & 1)) / n;
        const uint64_t id = sx + gx * (sy + gy * sz);
        if (std::find(seen.begin(), seen.end(), id) == seen.end()) {
          seen.push_back(id);
          derived.push_back({uint32_t(id), ordinal});  // the test grids are far below 2^32 sub-cubes
        }
      }
      ++ordinal;
      ++counted;
    });
    EXPECT_TRUE(inside_ok) << "a sample outside the volume in slice " << r.slice << " row " << r.v;
    EXPECT_EQ(counted, r.sample_count);
    fc.samples += counted;
    if (t.has_subcubes) {
      EXPECT_EQ(r.touch_count, derived.size()) << "slice " << r.slice << " row " << r.v;
      // Same sub-cubes; the order among the 8 of one footprint is the renderer's, so compare as sets
      // of (id, ordinal) pairs.
      std::vector<std::pair<uint64_t, uint32_t>> a, b;
      for (uint32_t k = 0; k < r.touch_count; ++k) a.push_back({t.touches[r.touch_begin + k].id, t.touches[r.touch_begin + k].ordinal});
      for (const auto& d : derived) b.push_back({d.id, d.ordinal});
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      EXPECT_EQ(a, b) << "sub-cube stream disagrees with the voxel stream, slice " << r.slice << " row " << r.v;
      for (const auto& d : derived) {
        EXPECT_LT(d.id, gx * gy * gz);
        frame_ids.push_back(d.id);
        slice_ids.push_back(d.id);
      }
    }
  }
  if (cur_slice != UINT32_MAX) close_slice();
  EXPECT_EQ(fc.samples, t.info.sample_count());
  std::sort(frame_ids.begin(), frame_ids.end());
  fc.distinct_subcubes = uint64_t(std::unique(frame_ids.begin(), frame_ids.end()) - frame_ids.begin());

  // Brute force over the whole resample grid: the exact integer DDA column by column (the renderer
  // solves the clipping in closed form; this walks every column), and the double-precision position.
  const vt::FrameGeometry geo = vt::compute_geometry(scene.source->info(), t.info.camera(), scene.header.renderer());
  for (uint32_t s = 0; s < S; ++s)
    for (uint32_t v = 0; v < H; ++v) {
      int64_t p0[3], st[3];
      geo.row_dda(s, v, p0, st);
      for (uint32_t c = 0; c < W; ++c) {
        bool in = true;
        for (int a = 0; a < 3; ++a) {
          const int64_t p = p0[a] + int64_t(c) * st[a];
          in = in && p >= 0 && p < (int64_t(dims[a]) - 1) * one;
        }
        fc.brute_force += in;
        if (complete) {
          const bool got = taken[(size_t(s) * H + v) * W + c] != 0;
          if (in != got) {
            ADD_FAILURE() << (in ? "sample lost" : "sample outside the clipped frustum") << " at slice " << s
                          << " row " << v << " column " << c;
            return fc;
          }
        }
        double q[3];
        exact_position(g, s, v, c, q);
        const double tol = position_error_bound(c);
        bool surely = true, possibly = true;
        for (int a = 0; a < 3; ++a) {
          const double hi = double(dims[a]) - 1;
          surely = surely && q[a] >= tol && q[a] < hi - tol;
          possibly = possibly && q[a] >= -tol && q[a] < hi + tol;
        }
        fc.surely_inside += surely;
        fc.possibly_inside += possibly;
      }
    }
  if (complete) {
    EXPECT_EQ(fc.samples, fc.brute_force);
    EXPECT_GE(fc.samples, fc.surely_inside);
    EXPECT_LE(fc.samples, fc.possibly_inside);
  } else {
    EXPECT_LE(fc.samples, fc.brute_force);
  }
  return fc;
}

// Depth coverage: the slices must span the whole sampled box in front of the near plane.
inline void check_slice_coverage(const Scene& scene, const vt::RenderedFrame& rf) {
  const pb::SliceGeometry& g = rf.trace.info.geometry();
  const uint32_t* dims = scene.dims();
  double dmin = 1e300, dmax = -1e300;
  for (int corner = 0; corner < 8; ++corner) {
    double d = 0;
    for (int a = 0; a < 3; ++a) d += (((corner >> a) & 1 ? double(dims[a]) - 1 : 0) - g.eye(a)) * g.view_dir(a);
    dmin = std::min(dmin, d);
    dmax = std::max(dmax, d);
  }
  if (g.slice_count() == 0) return;
  const double first = g.first_slice_depth(), last = first + (g.slice_count() - 1) * g.slice_spacing();
  EXPECT_GE(first, dmin - 1e-9);
  EXPECT_LE(last, dmax + 1e-9);
  EXPECT_GT(last + g.slice_spacing(), dmax) << "slices stop before the back of the volume";
}

// Two renderings must agree bit for bit: rows, runs, touches, hashes and image.
inline void expect_same_frame(const vt::RenderedFrame& a, const vt::RenderedFrame& b) {
  ASSERT_EQ(a.trace.rows.size(), b.trace.rows.size());
  for (size_t i = 0; i < a.trace.rows.size(); ++i) {
    const volmem::RowRecord &x = a.trace.rows[i], &y = b.trace.rows[i];
    ASSERT_TRUE(x.slice == y.slice && x.v == y.v && x.sample_count == y.sample_count &&
                x.sample_begin == y.sample_begin && x.touch_count == y.touch_count && x.run_count == y.run_count)
        << "row " << i;
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(x.p0[k] == y.p0[k] && x.step[k] == y.step[k]);
  }
  ASSERT_EQ(a.trace.touches.size(), b.trace.touches.size());
  for (size_t i = 0; i < a.trace.touches.size(); ++i)
    ASSERT_TRUE(a.trace.touches[i].id == b.trace.touches[i].id && a.trace.touches[i].ordinal == b.trace.touches[i].ordinal);
  ASSERT_EQ(a.trace.runs.size(), b.trace.runs.size());
  for (size_t i = 0; i < a.trace.runs.size(); ++i)
    ASSERT_TRUE(a.trace.runs[i].begin == b.trace.runs[i].begin && a.trace.runs[i].length == b.trace.runs[i].length);
  EXPECT_EQ(a.trace.info.subcube_hash(), b.trace.info.subcube_hash());
  EXPECT_EQ(a.trace.info.voxel_hash(), b.trace.info.voxel_hash());
  ASSERT_EQ(a.image.rgba.size(), b.image.rgba.size());
  EXPECT_EQ(0, std::memcmp(a.image.rgba.data(), b.image.rgba.data(), a.image.rgba.size() * sizeof(float)));
}

inline bool image_finite(const volmem::Image& img) {
  for (float f : img.rgba)
    if (!std::isfinite(f)) return false;
  return true;
}

}  // namespace extremes
