// `tracegen record`: render along a camera path and write the trace.
#include <cstdio>
#include <memory>
#include <string>

#include "output_file.h"
#include "commands.h"
#include "recorder.h"
#include "scene_options.h"
#include "status.h"

namespace volmem::tracegen {

void register_record_command(CLI::App& app) {
  struct State {
    RecordRequest req;
    SceneOptionText text;
  };
  auto st = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand("record", "render a volume along a camera path and record its access trace");
  add_scene_options(cmd, &st->req, &st->text);
  cmd->add_option("--out", st->req.out, "trace file to write (- = stdout; the summary then goes to stderr)")->required();
  cmd->add_option("--png-dir", st->req.png_dir, "also write the frames as PNG into this directory");
  cmd->add_flag("--no-image", [st](int64_t) { st->req.reference_image = false; },
                "store no reference image (data-mode replay then has nothing to compare with); without "
                "--early-termination or --png-dir nothing is shaded, only the access streams are recorded");
  cmd->add_option("--segment-summaries", st->req.segment_summaries,
                  "segment_rows values (comma-separated, each > 0) to also record the analytic level's FRAME_INFO "
                  "summary for, e.g. 128 (the paper's S_z, configs/memory/paper-segments-128.pbtxt); a value at least "
                  "the slice grid's height needs none (its segments are the slices). Default: none (whole slices "
                  "only: each cut adds to every frame's FRAME_INFO, which every replay reads)")
      ->delimiter(',');
  cmd->callback([st] {
    finish_scene_options(st->text, &st->req);
    for (size_t i = 0; i < st->req.segment_summaries.size(); ++i) {
      const uint32_t rows = st->req.segment_summaries[i];
      if (rows == 0) throw Error("", "--segment-summaries", "0 is not a segment height (whole slices are always recorded)");
      for (size_t k = 0; k < i; ++k)
        if (st->req.segment_summaries[k] == rows)
          throw Error("", "--segment-summaries", std::to_string(rows) + " is given twice");
    }
    const RecordSummary s = run_recording(st->req);
    if (!st->req.quiet)
      std::fprintf(volmem::output_is_stdout(st->req.out) ? stderr : stdout, "recorded %u frames, %llu samples, %llu sub-cube touches to %s in %.2f s (%.1f M samples/s)\n",
                  s.frames, (unsigned long long)s.samples, (unsigned long long)s.touches, st->req.out.c_str(),
                  s.seconds, s.seconds > 0 ? s.samples / s.seconds / 1e6 : 0.0);
  });
}

}  // namespace volmem::tracegen
