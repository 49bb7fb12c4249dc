// `tracegen render`: render along a camera path and write the frames as PNG (no trace unless --out).
#include <cstdio>
#include <memory>

#include "commands.h"
#include "recorder.h"
#include "scene_options.h"

namespace volmem::tracegen {

void register_render_command(CLI::App& app) {
  struct State {
    RecordRequest req;
    SceneOptionText text;
  };
  auto st = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand("render", "render a volume along a camera path and write the frames as PNG");
  add_scene_options(cmd, &st->req, &st->text);
  cmd->add_option("--png-dir", st->req.png_dir, "directory for frame_00000.png, frame_00001.png, ...")->required();
  cmd->add_option("--out", st->req.out, "also write the trace to this file");
  cmd->callback([st] {
    finish_scene_options(st->text, &st->req);
    const RecordSummary s = run_recording(st->req);
    if (!st->req.quiet)
      std::printf("rendered %u frames (%llu samples) into %s in %.2f s\n", s.frames, (unsigned long long)s.samples,
                  st->req.png_dir.c_str(), s.seconds);
  });
}

}  // namespace volmem::tracegen
