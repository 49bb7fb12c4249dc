// Helpers shared by the tracegen tests: a scene set up in memory, and a temp directory.
#pragma once
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bricked_volume.h"
#include "recorder.h"
#include "renderer.h"
#include "scene.h"
#include "temp_dir.h"

namespace tgtest {

namespace vt = volmem::tracegen;

struct Scene {
  vt::RecordRequest req;
  std::unique_ptr<volmem::VolumeSource> source;
  std::unique_ptr<vt::BrickedVolume> volume;
  volmem::pb::TraceHeader header;
  std::vector<volmem::pb::Camera> cameras;
  std::unique_ptr<vt::FrameRenderer> renderer;

  explicit Scene(const vt::RecordRequest& r) : req(r) {
    source = volmem::open_volume(req.volume_spec);
    header = vt::make_header(req, source->info());
    cameras = vt::resolve_cameras(header.path(), req.path_spec);
    volume = std::make_unique<vt::BrickedVolume>(*source, req.subcube_edge);
    renderer = std::make_unique<vt::FrameRenderer>(*volume, header);
  }
  vt::RenderedFrame render(uint32_t frame, uint32_t threads = 1) const {
    vt::RenderOptions o;
    o.threads = threads;
    return renderer->render(frame, cameras[frame], o);
  }
};

inline vt::RecordRequest request(const std::string& volume, const std::string& path, uint32_t w, uint32_t h) {
  vt::RecordRequest r;
  r.volume_spec = volume;
  r.path_spec = path;
  r.width = w;
  r.height = h;
  r.quiet = true;
  return r;
}

// A directory `tag` inside the test process's temporary directory (removed at exit).
inline std::filesystem::path temp_dir(const std::string& tag) {
  auto d = volmem::testing::process_temp_dir() / tag;
  std::filesystem::create_directories(d);
  return d;
}

inline std::string read_bytes(const std::filesystem::path& p) { return volmem::testing::read_all(p.string()); }
using volmem::testing::write_text;

}  // namespace tgtest
