#include "scene_options.h"

#include <charconv>

#include "did_you_mean.h"
#include "scene.h"
#include "status.h"
#include "volume.h"

namespace volmem::tracegen {

void add_scene_options(CLI::App* cmd, RecordRequest* req, SceneOptionText* text) {
  const std::string paths = join_words(embedded_config_names("paths"));
  const std::string transfers = join_words(embedded_config_names("transfer"));
  cmd->add_option("--volume", req->volume_spec, "volume spec: file:PATH[,key=value] or marschner-lobb:size=N, "
                                                 "shepp-logan:size=N, spheres:size=N[,shells=K] (a procedural volume "
                                                 "without size= or dims= is 64^3); all kinds and keys below");
  cmd->add_option("--path", req->path_spec, "camera path: a .pbtxt file or a shipped path (" + paths +
                                             "), optionally with overrides NAME:key=value,... (frames=N, "
                                             "framing=fit|paper; orbit paths also elevation, radius, fov, parallel, "
                                             "start, sweep, height), e.g. flythrough:frames=8");
  cmd->add_option("--image", text->image, "image size WxH (default 256x256; paper framing: N x N, N the volume edge)")
      ->each([text](const std::string&) { text->image_given = true; });
  cmd->add_option("--framing", text->framing,
                  "framing of the image data set: fit (whole volume in view, supersampled; the default) or paper "
                  "(N^3 samples at the volume's resolution, volume cropped); overrides the path's 'framing'");
  cmd->add_option("--transfer", req->transfer_spec, "transfer function: .pbtxt file or preset (" + transfers +
                                                     "); default: the procedural kind's own preset, mri-head for files");
  cmd->add_option("--subcube-edge", req->subcube_edge, "sub-cube edge n in object voxels (even, >= 2; default 4)");
  cmd->add_option("--threads", req->threads, "render threads (the trace is identical for any count; default: the machine's cores)");
  cmd->add_option("--levels", text->levels, "streams to record: subcube,voxel (default both)");
  cmd->add_option("--slice-spacing", req->slice_spacing, "voxels between slices (default 1)");
  cmd->add_option("--max-rear-spacing", req->max_rear_spacing, "anti-aliasing bound on the rear slice's sample spacing (default 1)");
  cmd->add_flag("--early-termination", req->early_termination, "stop rays whose opacity reached --termination-alpha");
  cmd->add_option("--termination-alpha", req->termination_alpha, "early termination threshold (default 0.98)");
  cmd->add_flag("--space-leaping", req->space_leaping, "skip samples whose sub-cubes are all transparent");
  cmd->add_flag("--shadows", req->shadows, "absorb incident light (light buffer carried slice to slice)");
  cmd->add_flag("--default-scene", text->default_scene, "the embedded default scene (128^3 Marschner-Lobb, 8-frame orbit, 320x320)");
  cmd->add_flag("--quiet", req->quiet, "no progress line and no summary");
  cmd->footer(volume_spec_help() + "shipped camera paths (configs/paths, embedded): " + paths +
              "\ntransfer presets (configs/transfer, embedded): " + transfers + "\n");
}

namespace {

// "WxH" with positive integers.
void parse_image_size(const std::string& image, uint32_t* width, uint32_t* height) {
  const size_t x = image.find('x');
  uint32_t w = 0, h = 0;
  const char* s = image.data();
  const char* e = s + image.size();
  bool ok = x != std::string::npos;
  if (ok) {
    auto r1 = std::from_chars(s, s + x, w);
    auto r2 = std::from_chars(s + x + 1, e, h);
    ok = r1.ec == std::errc() && r1.ptr == s + x && r2.ec == std::errc() && r2.ptr == e && w > 0 && h > 0;
  }
  if (!ok) throw Error("", "--image " + image, "expected WxH with positive integers, e.g. 512x512");
  *width = w;
  *height = h;
}

}  // namespace

void finish_scene_options(const SceneOptionText& text, RecordRequest* req) {
  if (text.default_scene) {
    // The default scene fills in what was not given; every flag given still takes effect.
    const RecordRequest d = default_scene();
    if (req->volume_spec.empty()) req->volume_spec = d.volume_spec;
    if (req->path_spec.empty()) req->path_spec = d.path_spec;
    req->width = d.width;
    req->height = d.height;
    req->image_from_framing = true;
    if (text.image_given) {
      parse_image_size(text.image, &req->width, &req->height);
      req->image_from_framing = false;
    }
  } else {
    parse_image_size(text.image, &req->width, &req->height);
    req->image_from_framing = !text.image_given;
  }
  if (!text.framing.empty()) req->framing = parse_framing("--framing", text.framing);
  if (req->volume_spec.empty()) throw Error("", "--volume", "missing (or use --default-scene)");
  if (req->path_spec.empty()) throw Error("", "--path", "missing (or use --default-scene)");
  parse_levels(text.levels, req);
}

}  // namespace volmem::tracegen
