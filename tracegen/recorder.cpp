#include "recorder.h"

#include "need_lists.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <memory>
#include <thread>
#include <algorithm>

#include "bricked_volume.h"
#include "geometry.h"
#include "image.h"
#include "render_core.h"
#include "renderer.h"
#include "scene.h"
#include "output_file.h"
#include "status.h"
#include "trace_io.h"

#ifndef VOLMEM_VERSION
#define VOLMEM_VERSION "unknown"
#endif

namespace volmem::tracegen {
namespace {

// One status line on a terminal (stderr), rewritten in place; silent otherwise.
class Progress {
 public:
  Progress(bool enabled, uint32_t frames) : enabled_(enabled && isatty(2)), frames_(frames) {
    start_ = last_ = std::chrono::steady_clock::now();
  }
  // done of total: the renderer's units of work within the frame (row chunks, or slices with shadows)
  void update(uint32_t frame, uint32_t done_in_frame, uint32_t total_in_frame, uint64_t samples_total) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done_in_frame != total_in_frame && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double in_frame = total_in_frame ? double(done_in_frame) / total_in_frame : 1.0;
    const double done = (frame + in_frame) / frames_;
    const double eta = done > 0 ? elapsed * (1 - done) / done : 0;
    std::fprintf(stderr, "\rframe %u/%u  %3.0f %%  %.1f M samples/s  ETA %02d:%02d   ", frame + 1, frames_,
                 100 * in_frame, elapsed > 0 ? samples_total / elapsed / 1e6 : 0.0, int(eta) / 60, int(eta) % 60);
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  bool enabled_;
  uint32_t frames_;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace

uint32_t default_threads() { return std::clamp(std::thread::hardware_concurrency(), 1u, 8u); }

RecordRequest default_scene() {
  RecordRequest r;
  // Marschner-Lobb: a smooth analytic signal, so the image shows the renderer, not the volume's
  // voxelisation. The binary Shepp-Logan phantom (the former default) has staircase iso-surfaces that
  // gradient shading turns into ring/moire patterns at any slice spacing (docs/tracegen.md).
  r.volume_spec = "marschner-lobb:size=128";
  r.path_spec = "orbit:frames=8,elevation=20";
  // 320x320 keeps the rear-slice spacing of the default orbit below one voxel without supersampling
  // (256x256 would need a 512x512 grid): about 4.5 M samples per frame.
  r.width = r.height = 320;
  return r;
}

void parse_levels(const std::string& levels, RecordRequest* req) {
  req->record_subcubes = req->record_voxels = false;
  size_t pos = 0;
  while (pos <= levels.size()) {
    size_t comma = levels.find(',', pos);
    if (comma == std::string::npos) comma = levels.size();
    const std::string level = levels.substr(pos, comma - pos);
    if (level == "subcube") req->record_subcubes = true;
    else if (level == "voxel") req->record_voxels = true;
    else throw Error("", "--levels " + levels, "unknown level '" + level + "' (valid: subcube, voxel)");
    pos = comma + 1;
  }
}

pb::TraceHeader make_header(const RecordRequest& req, const VolumeInfo& vol) {
  pb::TraceHeader h;
  h.set_format_major(kFormatMajor);
  h.set_format_minor(kFormatMinor);
  h.set_tool_version(VOLMEM_VERSION);
  pb::VolumeRef* v = h.mutable_volume();
  v->set_spec(vol.spec.empty() ? req.volume_spec : vol.spec);
  // Where the file was when recorded, so replay from another directory finds it (FORMAT.md §5 HEADER).
  if (const std::string resolved = resolve_volume_spec(v->spec()); resolved != v->spec()) v->set_resolved_spec(resolved);
  v->set_dim_x(vol.dims[0]);
  v->set_dim_y(vol.dims[1]);
  v->set_dim_z(vol.dims[2]);
  v->set_voxel_type(voxel_type_name(vol.source_type));
  v->set_value_lo(vol.value_lo);
  v->set_value_hi(vol.value_hi);
  v->set_spacing_x(vol.spacing[0]);
  v->set_spacing_y(vol.spacing[1]);
  v->set_spacing_z(vol.spacing[2]);
  v->set_content_hash(0);

  const std::string tf_spec = req.transfer_spec.empty() ? default_transfer_name(vol) : req.transfer_spec;
  *h.mutable_transfer() = load_transfer(tf_spec);
  if (h.transfer().name().empty()) h.mutable_transfer()->set_name(tf_spec);

  // Shading: every field written out, so the header is complete without schema defaults.
  pb::ShadingParams* s = h.mutable_shading();
  s->set_ambient(s->ambient());
  s->set_diffuse(s->diffuse());
  s->set_specular(s->specular());
  s->set_shininess(s->shininess());
  s->set_gradient_threshold(s->gradient_threshold());
  s->mutable_light_dir();

  pb::RendererSettings* r = h.mutable_renderer();
  if (req.subcube_edge < 2 || req.subcube_edge % 2 != 0)
    throw Error("", "--subcube-edge " + std::to_string(req.subcube_edge), "the sub-cube edge must be even and >= 2");
  r->set_subcube_edge(req.subcube_edge);
  r->set_image_width(req.width);
  r->set_image_height(req.height);
  r->set_slice_spacing(req.slice_spacing);
  r->set_max_rear_spacing(req.max_rear_spacing);
  r->set_early_termination(req.early_termination);
  if (!(req.termination_alpha > 0 && req.termination_alpha <= 1))
    throw Error("", "--termination-alpha", "must lie in (0, 1]");
  r->set_termination_alpha(req.termination_alpha);
  r->set_space_leaping(req.space_leaping);
  r->set_shadows(req.shadows);
  r->set_frac_bits(kFracBits);
  r->mutable_background();

  *h.mutable_path() = load_camera_path(req.path_spec);
  h.set_frame_count(h.path().frames());
  // Framing: --framing over the path's field. FIT leaves the field unset (FIT traces are byte for byte
  // what they were before the field existed).
  const pb::RendererSettings::Framing framing = req.framing ? *req.framing : h.path().framing();
  if (framing == pb::RendererSettings::PAPER) {
    r->set_framing(framing);
    const uint32_t n = paper_edge(vol);
    if (n > 16384)
      throw Error(req.volume_spec, "", "the paper framing's image would be " + std::to_string(n) + "x" +
                                           std::to_string(n) + ", above 16384 per axis");
    if (req.image_from_framing) {
      r->set_image_width(n);
      r->set_image_height(n);
    } else if (req.width != n || req.height != n) {
      throw Error("", "--image " + std::to_string(req.width) + "x" + std::to_string(req.height),
                  "the paper framing's image is the image data set's cross-section, " + std::to_string(n) + "x" +
                      std::to_string(n) + " for this volume (one sample per voxel of its longest edge, N = " +
                      std::to_string(n) + "); pass --image " + std::to_string(n) + "x" + std::to_string(n) +
                      ", omit --image, or use --framing fit");
    }
    if (req.slice_spacing != 1)
      throw Error("", "--slice-spacing", "the paper framing samples at the volume's resolution (slice spacing 1); "
                                         "omit it or use --framing fit");
    if (req.max_rear_spacing != 1)
      throw Error("", "--max-rear-spacing", "the paper framing puts the rear slice at one voxel (limit 1); "
                                            "omit it or use --framing fit");
  }
  if (req.record_subcubes) h.add_levels("subcube");
  if (req.record_voxels) h.add_levels("voxel");
  return h;
}

RecordSummary run_recording(const RecordRequest& req) {
  if (req.out.empty() && req.png_dir.empty()) throw Error("", "", "nothing to write: give --out and/or --png-dir");
  if (req.width == 0 || req.height == 0 || req.width > 16384 || req.height > 16384)
    throw Error("", "--image " + std::to_string(req.width) + "x" + std::to_string(req.height), "image size must be 1..16384 per axis");
  if (req.threads == 0 || req.threads > 256) throw Error("", "--threads " + std::to_string(req.threads), "must lie in 1..256");
  const std::unique_ptr<VolumeSource> source = open_volume(req.volume_spec);
  pb::TraceHeader header = make_header(req, source->info());
  // The volume's identity, checked when replay opens it again (formats/volume.h)
  header.mutable_volume()->set_content_hash(volume_content_hash(*source));
  const std::vector<pb::Camera> cameras = resolve_cameras(header.path(), req.path_spec);
  const BrickedVolume volume(*source, req.subcube_edge);
  const FrameRenderer renderer(volume, header);
  std::unique_ptr<DirectoryLock> png_lock;
  if (!req.png_dir.empty()) {
    png_lock = std::make_unique<DirectoryLock>(req.png_dir);  // one writer of these frames at a time
  }

  std::unique_ptr<TraceWriter> writer;
  if (!req.out.empty()) writer = std::make_unique<TraceWriter>(req.out, header);

  RecordSummary sum;
  Progress progress(!req.quiet, uint32_t(cameras.size()));
  const auto start = std::chrono::steady_clock::now();
  const float background[3] = {float(header.renderer().background().x()), float(header.renderer().background().y()),
                               float(header.renderer().background().z())};
  NeedListsScratch need_scratch;  // write_frame's, one frame at a time
  // Writes one rendered frame (hashes, trace chunks, PNG). It runs on its own thread while the next
  // frame renders, so the encoding (one thread per frame, the trace being one ordered stream) overlaps
  // rendering instead of leaving the other cores idle; frames are still written in order.
  auto write_frame = [&](RenderedFrame& rf) {
    if (writer) {
      // The stream hashes are the writer's to fill in (add_frame): computed there once, not computed here
      // and recomputed there to check them.
      // The sub-cube level's per-slice Need lists (formats/need_lists.h) and, from the same pass, the
      // analytic level's per-slice counts (formats/frame_summary.h), so replay needs no stream decode.
      // The writer computes them on a thread of its own while it encodes the streams.
      writer->add_frame_with_need_lists(rf.trace, req.reference_image ? &rf.image : nullptr, need_scratch,
                                        req.segment_summaries);
    }
    if (!req.png_dir.empty()) {
      write_png(frame_file_path(req.png_dir, rf.trace.info.frame(), "png"), render::flatten_over(rf.image, background));
    }
  };
  RenderedFrame in_write;     // the frame write_frame is busy with
  std::future<void> writing;  // its write; get() rethrows what it threw
  auto finish_write = [&]() {
    if (!writing.valid()) return;
    writing.get();
    renderer.recycle(std::move(in_write));
  };
  for (uint32_t f = 0; f < cameras.size(); ++f) {
    RenderOptions opt;
    opt.threads = req.threads;
    opt.record_subcubes = req.record_subcubes;
    opt.record_voxels = req.record_voxels;
    opt.shade = req.reference_image || !req.png_dir.empty();
    const uint64_t before = sum.samples;
    opt.progress = [&](uint32_t done, uint32_t total, uint64_t samples) {
      progress.update(f, done, total, before + samples);
    };
    // The previous frame's write ends before this frame's merge, so the merge reuses its buffers (one set
    // of frame buffers, already paged in, for the whole recording) while the write still overlaps rendering.
    opt.before_merge = finish_write;
    RenderedFrame rf = renderer.render(f, cameras[f], opt);
    sum.samples += rf.trace.info.sample_count();
    sum.touches += rf.trace.info.subcube_touch_count();
    finish_write();
    in_write = std::move(rf);
    writing = std::async(std::launch::async, [&] { write_frame(in_write); });
    ++sum.frames;
  }
  finish_write();
  if (writer) writer->finish();
  progress.finish();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return sum;
}

}  // namespace volmem::tracegen
