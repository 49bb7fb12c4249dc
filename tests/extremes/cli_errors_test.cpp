// Command-line mistakes through the real CLIs (issue 18 item 6): a mistyped subcommand or option is
// named with the closest valid one, CLI11's counting messages read as words, every tool answers
// --version, and each refusal is one "error: ..." line with exit 2. Also the did-you-mean helper
// itself (formats/did_you_mean.h).
#include "did_you_mean.h"
#include "extremes_util.h"

namespace extremes {
namespace {

struct CliCase {
  std::vector<std::string> argv;
  std::string line;  // the whole expected output: one error line
};

std::string ci_trace() { return kSourceDir + "/tests/data/ci/scene.trace"; }
std::string paper() { return kSourceDir + "/configs/memory/paper.pbtxt"; }

TEST(CliErrors, EachMistakeIsNamedWithTheClosestValidWord) {
  const std::vector<CliCase> cases = {
      {{kReplay, "runn"}, "error: runn: unknown subcommand of 'replay' (did you mean run?) (valid: run, describe-config)"},
      {{kReplay, "run", ci_trace(), "--confg", paper()},
       "error: --confg: unknown option of 'replay run' (did you mean --config?) (see 'replay run --help')"},
      {{kReplay, "run", ci_trace(), "--fidelity=timing", "--confg=" + paper()},
       "error: --confg: unknown option of 'replay run' (did you mean --config?) (see 'replay run --help')"},
      {{kReplay, "run", ci_trace()}, "error: --config: required, not given (see 'replay run --help')"},
      {{kTracegen, "recrod"},
       "error: recrod: unknown subcommand of 'tracegen' (did you mean record?) (valid: record, render, info, export)"},
      {{kTracegen, "record", "--default-scene", "--imgae", "64x64"},
       "error: --imgae: unknown option of 'tracegen record' (did you mean --image?) (see 'tracegen record --help')"},
      {{kAnalysis, "sram", "--volume-edge"},
       "error: analysis sram: --volume-edge: needs a value (UINT) (see 'analysis sram --help')"},
      {{kAnalysis, "sweep", "--trace", "a", "--trace", "b", "--config", "c", "--vary", "x=1", "--out", "o"},
       "error: analysis sweep: --trace: takes at most 1 value(s), given 2 (see 'analysis sweep --help')"},
      {{kReplay, "run", ci_trace(), "--config", paper(), "--zzzzzzzz"},
       "error: --zzzzzzzz: unknown option of 'replay run' (see 'replay run --help')"},
  };
  for (const CliCase& c : cases) {
    const CliResult r = run_cli(c.argv);
    EXPECT_EQ(r.exit_code, 2) << c.line << "\n" << r.output;
    EXPECT_EQ(r.output, c.line + "\n");
  }
  const CliResult bare = run_cli({kAnalysis});
  EXPECT_EQ(bare.exit_code, 2);
  EXPECT_EQ(bare.output.rfind("error: analysis: a subcommand is required (valid: compare, sweep", 0), 0u) << bare.output;
}

// Every flag takes effect or is refused (issue 18 item 2).
TEST(CliErrors, FlagsTakeEffectOrAreRefused) {
  const CliResult images = run_cli({kReplay, "run", ci_trace(), "--config", paper(), "--image-dir", "never-written"});
  EXPECT_EQ(images.exit_code, 2) << images.output;
  EXPECT_EQ(images.output,
            "error: --image-dir never-written: only data fidelity renders images; --fidelity timing writes none (add "
            "--fidelity data, or drop --image-dir)\n");
  EXPECT_FALSE(fs::exists("never-written"));

  TempDir dir;
  const std::string trace = dir.file("small-default.trace");
  const CliResult rec = run_cli({kTracegen, "record", "--default-scene", "--path", "orbit:frames=1", "--image", "24x16",
                                 "--out", trace, "--quiet"});
  ASSERT_EQ(rec.exit_code, 0) << rec.output;
  const CliResult info = run_cli({kTracegen, "info", trace});
  EXPECT_NE(info.output.find("image 24x16"), std::string::npos) << info.output;  // not the default 320x320
}

TEST(CliErrors, EveryToolAnswersVersion) {
  for (const std::string& tool : {kTracegen, kReplay, kAnalysis}) {
    const CliResult r = run_cli({tool, "--version"});
    EXPECT_EQ(r.exit_code, 0) << tool;
    EXPECT_EQ(r.output, fs::path(tool).filename().string() + " (volmem) " + VOLMEM_VERSION + "\n");
  }
}

TEST(DidYouMean, AcceptsTyposAndRefusesUnrelatedWords) {
  const std::vector<std::string> presets = {"paper", "paper-blocking", "hbm2", "ddr4-3200", "conventional-dram"};
  EXPECT_EQ(volmem::closest_word("papr", presets), "paper");
  EXPECT_EQ(volmem::closest_word("hbm", presets), "hbm2");
  EXPECT_EQ(volmem::closest_word("paper-blokcing", presets), "paper-blocking");  // a swap is one edit
  EXPECT_EQ(volmem::closest_word("conventional", presets), "conventional-dram");  // an abbreviation
  EXPECT_EQ(volmem::closest_word("zzzz", presets), "");
  EXPECT_EQ(volmem::edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(volmem::edit_distance("", "abc"), 3u);
  EXPECT_EQ(volmem::did_you_mean("runn", {"run", "describe-config"}), " (did you mean run?)");
  EXPECT_EQ(volmem::did_you_mean("x", {}), "");
}

}  // namespace
}  // namespace extremes
