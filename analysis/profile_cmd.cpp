// `analysis profile REPORT --out DIR`: flags for run_profile (profile.h).
#include <memory>

#include "commands.h"
#include "profile.h"

namespace volmem::analysis {

void register_profile_command(CLI::App& app) {
  auto opt = std::make_shared<ProfileOptions>();
  CLI::App* sub = app.add_subcommand(
      "profile", "where a frame loses time: the per-work-unit profile of a report made with `replay run --profile`, "
                 "stall causes stacked over the work units (gnuplot PNG) and the worst units by stall");
  sub->add_option("report", opt->report, "replay report (JSON) made with --profile")->required();
  sub->add_option("--out", opt->out, "write profile_frameK.png, .dat and .gp here")->required();
  sub->add_option("--frame", opt->frame, "frame number K as in the report (default: its first frame)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--top", opt->top, "worst work units listed")->capture_default_str();
  set_command_action(sub, [opt] { return run_profile(*opt); });
}

}  // namespace volmem::analysis
