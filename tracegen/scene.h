// Scene inputs of tracegen: camera paths (files, shipped names, inline forms) resolved to one camera per
// frame, and transfer functions (files or shipped presets). All coordinates are normalised volume
// coordinates (scene.proto: the volume's longest axis spans [-1,1], centred at the origin).
#pragma once
#include <string>
#include <vector>

#include "scene.pb.h"
#include "volume.h"

namespace volmem::tracegen {

// The shipped configs (configs/paths/*.pbtxt, configs/transfer/*.pbtxt, configs/memory/*.pbtxt),
// embedded at build time. kind is "paths", "transfer" or "memory"; returns nullptr if there is no such
// config. Names are listed in sorted order.
const char* embedded_config(const std::string& kind, const std::string& name);
std::vector<std::string> embedded_config_names(const std::string& kind);

// A camera path from a spec:
//   orbit:key=value,...     inline orbit (keys not given keep scene.proto's defaults); keys frames, elevation, radius, fov, parallel (0/1), start,
//                           sweep, height (parallel view height), framing (fit or paper: the
//                           image data set's framing, see geometry.h); unknown keys are rejected
//   PATH.pbtxt              a CameraPath text file (errors name file, line and field)
//   NAME                    a shipped path (configs/paths): orbit, orbit-parallel, flythrough, walkthrough,
//                           brain-front, paper, paper-views
// The result is validated (see validate_camera_path).
pb::CameraPath load_camera_path(const std::string& spec);
// "fit" or "paper" (any case) -> RendererSettings.Framing; throws volmem::Error(source, 'text', ...) listing
// the valid values otherwise (source names the flag or key, e.g. "--framing").
pb::RendererSettings::Framing parse_framing(const std::string& source, const std::string& text);
// Throws volmem::Error(source, field, problem) for paths that cannot be resolved (no frames, fewer than
// two keyframes, times not increasing, bad field of view...).
void validate_camera_path(const pb::CameraPath& path, const std::string& source);
// One camera per frame. Orbit: frame i at azimuth start + sweep*i/frames, looking at the centre.
// Fly-through: frames spread evenly over [first, last] key time; position, look-at and up follow a
// Catmull-Rom spline through the keys (non-uniform times, one-sided tangents at the ends); field of view,
// near plane and parallel height are interpolated linearly; the projection is the earlier key's.
std::vector<pb::Camera> resolve_cameras(const pb::CameraPath& path, const std::string& source);

// A transfer function from a spec: a .pbtxt file or a shipped preset name (ct-bone, mri-head,
// marschner-lobb, shepp-logan, spheres). Validated (at least two points, sorted, values in [0,1]).
pb::TransferFunction load_transfer(const std::string& spec);
// The preset that suits a volume: the procedural kind's own preset; mri-head for files.
std::string default_transfer_name(const VolumeInfo& info);

}  // namespace volmem::tracegen
