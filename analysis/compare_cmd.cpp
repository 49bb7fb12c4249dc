// `analysis compare BASE NEW`: flags, output streams and exit status (0 within tolerance, 1 a
// regression); the comparison is compare.h's.
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "commands.h"
#include "compare.h"
#include "json_io.h"
#include "output_file.h"
#include "status.h"

namespace volmem::analysis {

void register_compare_command(CLI::App& app) {
  struct Options {
    std::string base, next, markdown, json, junit;
    std::vector<std::string> tolerances;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "compare", "Compare two replay reports metric by metric. Exit 0: every metric within tolerance; "
                 "1: a metric regressed beyond it (named in the output); 2: bad input.");
  sub->add_option("base", opt->base, "baseline report (JSON written by replay run --report)")->required();
  sub->add_option("new", opt->next, "new report to check against the baseline")->required();
  sub->add_option("--tolerance", opt->tolerances,
                  "METRIC=PCT allowed worsening in percent (repeatable; defaults below)");
  sub->add_option("--markdown", opt->markdown, "also write the comparison as a Markdown file (- = stdout; the text then goes to stderr)");
  sub->add_option("--json", opt->json,
                  "also write the comparison as JSON (- = stdout; the text then goes to stderr); default: none");
  sub->add_option("--junit", opt->junit,
                  "also write the comparison as JUnit XML, one test case per metric (- = stdout); default: none");
  sub->footer(volmem::analysis::tolerance_help());
  volmem::analysis::set_command_action(sub, [opt] {
    using namespace volmem::analysis;
    ToleranceTable tol = ToleranceTable::parse(opt->tolerances);
    volmem::pb::ReplayReport base = load_report(opt->base);
    volmem::pb::ReplayReport next = load_report(opt->next);
    Comparison c = compare_reports(base, next, tol);
    const std::vector<std::pair<std::string, std::string>> outputs = {{"--markdown", opt->markdown},
                                                                      {"--json", opt->json},
                                                                      {"--junit", opt->junit}};
    int to_stdout = 0;
    for (const auto& [flag, path] : outputs) to_stdout += !path.empty() && volmem::output_is_stdout(path);
    if (to_stdout > 1)
      throw volmem::Error("", "--markdown/--json/--junit -", "only one of them can go to stdout");
    std::fputs(format_comparison_text(c, opt->base, opt->next).c_str(), to_stdout ? stderr : stdout);
    if (!opt->markdown.empty())
      volmem::write_file_atomically(opt->markdown, format_comparison_markdown(c, opt->base, opt->next));
    if (!opt->json.empty())
      volmem::write_file_atomically(opt->json, format_comparison_json(c, opt->base, opt->next));
    if (!opt->junit.empty())
      volmem::write_file_atomically(opt->junit, format_comparison_junit(c, opt->base, opt->next));
    return c.regressions().empty() ? 0 : 1;
  });
}

}  // namespace volmem::analysis
