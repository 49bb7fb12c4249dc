// `tracegen export TRACE --format din|dinero-binary|csv [--level voxel|subcube] [--frames A:B]
// [--layout linear|bricked] [--per-unit [--unit U]] [--out FILE|-] [--quiet]`: the trace's reference
// streams for other simulators (export.h; docs/interop.md). `--out -` (the default) streams to stdout
// so the export pipes straight into DineroIV or another tool.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "export.h"
#include "status.h"

void register_export_command(CLI::App& app) {
  struct State {
    std::string trace, format = "din", level = "voxel", layout = "linear", frames, out = "-";
    bool per_unit = false, quiet = false;
    int unit = -1;
  };
  auto st = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "export", "export a trace's references to DineroIV din / binary input or CSV (to a file or stdout)");
  cmd->add_option("trace", st->trace, "trace file")->required();
  cmd->add_option("--format", st->format, "din (DineroIV text), dinero-binary (DineroIV 8-byte records) or csv")
      ->capture_default_str();
  cmd->add_option("--level", st->level, "voxel: 8 references per sample; subcube: one per sub-cube first touch")
      ->capture_default_str();
  cmd->add_option("--layout", st->layout, "volume layout of the addresses: linear (x fastest) or bricked "
                                          "(sub-cube-major with the trace's n)")
      ->capture_default_str();
  cmd->add_option("--frames", st->frames, "frames A:B (half-open), A:, :B or A; default all");
  cmd->add_flag("--per-unit", st->per_unit,
                "addresses in each memory unit's own address space (8 units by voxel parity), "
                "references in unit order; din/binary fold the unit into the address above the unit span");
  cmd->add_option("--unit", st->unit, "with --per-unit: only this unit's references (0..7), one per sample");
  cmd->add_option("--out", st->out, "output file (written to a temporary name, renamed when complete) or - for stdout")
      ->capture_default_str();
  cmd->add_flag("--quiet", st->quiet, "no summary on stderr");
  cmd->callback([st] {
    using namespace volmem::interop;
    ExportOptions o;
    o.format = parse_export_format(st->format);
    o.level = parse_export_level(st->level);
    o.layout = parse_volume_layout(st->layout);
    o.per_unit = st->per_unit;
    o.unit = st->unit;
    if (!st->frames.empty()) o.frames = volmem::parse_frame_range(st->frames);
    volmem::TraceReader reader(st->trace);
    reader.require_intact();
    // progress on a terminal only (DESIGN §5): samples done of the selected frames, rate and ETA
    const bool show = !st->quiet && ::isatty(STDERR_FILENO);
    uint64_t total = 0;
    if (show) {
      const volmem::FrameRange frames = volmem::resolve_frame_range(o.frames, reader.frame_count(), reader.path());
      for (uint32_t f = frames.first; f < frames.end; ++f) total += reader.read_frame_info(f).sample_count();
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (show && total)
      o.progress = [total, t0](uint64_t done) {
        const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double rate = sec > 0 ? double(done) / sec : 0;
        std::fprintf(stderr, "\rexport: %5.1f%% of %llu samples, %.3g samples/s, ETA %.0f s   ",
                     100.0 * double(done) / double(total), (unsigned long long)total, rate,
                     rate > 0 ? double(total - std::min(done, total)) / rate : 0.0);
      };
    OutputSink out(st->out);
    const ExportStats s = export_trace(reader, o, out);
    out.commit();
    if (show && total) std::fputc('\n', stderr);
    if (!st->quiet)
      std::fprintf(stderr, "export: %u frames, %llu samples, %llu references, %llu bytes in %.3f s (%.3g references/s)\n",
                   s.frames, (unsigned long long)s.samples, (unsigned long long)s.references,
                   (unsigned long long)s.bytes, s.seconds, s.seconds > 0 ? double(s.references) / s.seconds : 0.0);
  });
}
