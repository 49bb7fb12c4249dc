// Command-line options shared by `tracegen record` and `tracegen render`.
#pragma once
#include <CLI/CLI.hpp>
#include <string>

#include "recorder.h"

namespace volmem::tracegen {

struct SceneOptionText {
  std::string image = "256x256";
  std::string levels = "subcube,voxel";
  bool default_scene = false;
  bool image_given = false;  // --image on the command line
  std::string framing;       // --framing fit|paper; empty: the path's
};

void add_scene_options(CLI::App* cmd, RecordRequest* req, SceneOptionText* text);
// Applies --default-scene, --image and --levels; checks that volume and path were given.
void finish_scene_options(const SceneOptionText& text, RecordRequest* req);

}  // namespace volmem::tracegen
