// replay CLI: `replay run TRACE --config C.pbtxt ...` and `replay describe-config C.pbtxt`.
#include <cstdio>
#include <string>
#include <unistd.h>
#include <vector>

#include "cli_main.h"
#include "json_io.h"
#include "output_file.h"
#include "replay.h"
#include "report_text.h"
#include "status.h"
#include "text_config.h"

using namespace volmem;

int main(int argc, char** argv) {
  CLI::App app{"volmem replay: run a trace through a configured memory system (replay/MODEL.md)"};
  app.require_subcommand(1);
  std::string trace_path, config_path, frames, fidelity = "timing", image_dir, report_path;
  std::vector<std::string> sets, set_files;
  unsigned threads = 0;
  bool quiet = false, profile = false, allow_volume_mismatch = false;
  CLI::App* run = app.add_subcommand("run", "replay a trace and report cycles, stalls, fps, SRAM");
  run->add_option("trace", trace_path, "trace file")->required();
  run->add_option("--config", config_path,
                  "memory config: a text-format file or a built-in preset name (configs/memory/*.pbtxt): " +
                      join_words(replay::memory_preset_names()))
      ->required();
  run->add_option("--set", sets, "override one config field: field.path=value (repeatable; applied after --set-file)");
  run->add_option("--set-file", set_files,
                  "overrides file: a partial config in text format, e.g. cache { banks: 4 }, same as one --set per "
                  "field it sets (repeatable, in order; default none)");
  run->add_option("--frames", frames, "replay frames A:B (B exclusive), A:, :B or A; default all");
  run->add_option("--fidelity", fidelity, "data | timing | subcube | analytic (default timing)");
  run->add_option("--image-dir", image_dir, "data fidelity: write replayed frames here (frame_NNNNN.png + .exact; where a frame differs from the "
                  "reference also frame_NNNNN.reference.png and .difference.png, named in the report); default: none");
  run->add_option("--threads", threads, "frames replayed in parallel (default 0 = all cores)");
  run->add_option("--json,--report", report_path,
                  "write the JSON report here (- = stdout; the table then goes to stderr); a regular file is "
                  "replaced atomically, a symlink's target written, a device or FIFO streamed");
  run->add_flag("--profile", profile,
                "per-work-unit profile in the report: each frame's profile.units lists every slice or "
                "(segment, slice) with its cycles, stall cycles by cause, fills and rotations (not analytic; "
                "plot it with `analysis profile`)");
  std::string volume_spec;
  run->add_option("--volume", volume_spec,
                  "data fidelity: open this volume spec instead of the one in the trace header (a moved file); "
                  "still checked against the recorded content hash; default: the header's, as resolved at record time");
  run->add_flag("--allow-volume-mismatch", allow_volume_mismatch,
                "data fidelity: replay even if the volume's content hash differs from the one recorded in the "
                "trace (the report's volume_identity says MISMATCH); default: refuse");
  run->add_flag("--quiet", quiet, "no table and no progress on stdout/stderr");
  std::string describe_path;
  std::vector<std::string> describe_sets, describe_set_files;
  CLI::App* describe = app.add_subcommand("describe-config", "print the effective config with all defaults");
  describe->add_option("config", describe_path, "memory config: a file or a built-in preset name")->required();
  describe->add_option("--set", describe_sets, "override one config field (repeatable; applied after --set-file)");
  describe->add_option("--set-file", describe_set_files, "overrides file, as for run (repeatable; default none)");

  return run_cli(app, argc, argv, [&]() -> int {
    if (*describe) {
      pb::MemoryConfig c = replay::load_memory_config(describe_path, replay::with_set_files(describe_set_files, describe_sets));
      replay::fill_defaults(&c);
      std::fputs(to_text(c).c_str(), stdout);
      return 0;
    }
    replay::ReplayOptions o;
    o.fidelity = replay::parse_fidelity(fidelity);
    if (!frames.empty()) o.frames = parse_frame_range(frames);
    o.threads = threads;
    o.image_dir = image_dir;
    if (!image_dir.empty() && o.fidelity != replay::Fidelity::kData)  // a flag either takes effect or is refused
      throw Error("", "--image-dir " + image_dir,
                  std::string("only data fidelity renders images; --fidelity ") + replay::fidelity_name(o.fidelity) +
                      " writes none (add --fidelity data, or drop --image-dir)");
    if (!volume_spec.empty() && o.fidelity != replay::Fidelity::kData)
      throw Error("", "--volume " + volume_spec,
                  std::string("only data fidelity reads the volume; --fidelity ") + replay::fidelity_name(o.fidelity) +
                      " ignores it (add --fidelity data, or drop --volume)");
    o.volume_spec = volume_spec;
    o.profile = profile;
    o.allow_volume_mismatch = allow_volume_mismatch;
    if (!quiet && isatty(2)) {
      o.progress = [](const replay::Progress& p) {
        std::fprintf(stderr, "\rreplay: %u/%u frames, %.3g samples/s", p.frames_done, p.frames_total,
                     p.elapsed_seconds > 0 ? double(p.samples_done) / p.elapsed_seconds : 0.0);
        if (p.frames_done > 0 && p.frames_done < p.frames_total)
          std::fprintf(stderr, ", ETA %.0f s", p.elapsed_seconds / p.frames_done * (p.frames_total - p.frames_done));
        std::fprintf(stderr, "   ");
        std::fflush(stderr);
      };
    }
    pb::MemoryConfig config = replay::load_memory_config(config_path, replay::with_set_files(set_files, sets));
    TraceReader trace(trace_path);
    pb::ReplayReport report = replay::run_replay(trace, config, o);
    if (o.progress) std::fprintf(stderr, "\n");
    replay::fill_defaults(report.mutable_config());
    if (!report_path.empty()) write_json_file(report_path, report);
    if (!quiet) std::fputs(replay::report_table(report).c_str(), output_is_stdout(report_path) ? stderr : stdout);
    return 0;
  });
}
