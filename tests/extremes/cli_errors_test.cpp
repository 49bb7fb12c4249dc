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

// A mistyped volume kind or key, shipped path, transfer preset or memory preset is named with the
// closest valid one; a bare file name is told how to write it; no internal function names.
TEST(CliErrors, SpecsAndPresetsSayDidYouMean) {
  struct SpecCase {
    std::vector<std::string> argv;
    std::string needle;
  };
  const std::string rec_tail = "--out";
  const std::vector<SpecCase> cases = {
      {{kTracegen, "info", "--volume", "sheep-logan:size=8"},
       "error: sheep-logan:size=8: kind 'sheep-logan': unknown volume kind (did you mean shepp-logan?); valid kinds "
       "and keys: file:PATH (format, dims, type, endian, header, spacing), marschner-lobb (size, dims, fm, alpha), "
       "shepp-logan (size, dims), spheres (size, dims, shells)\n"},
      {{kTracegen, "info", "--volume", "brainsmall.den"},
       "error: brainsmall.den: kind 'brainsmall.den': unknown volume kind (a volume file is given as "
       "file:brainsmall.den); valid kinds"},
      {{kTracegen, "info", "--volume", "marschner-lobb:sise=8"},
       "key 'sise': unknown key for marschner-lobb (did you mean size?); valid keys: size, dims, fm, alpha\n"},
      {{kTracegen, "record", "--default-scene", "--path", "flythrogh", "--out", "never.trace"},
       "error: flythrogh: no such camera path file or shipped path (did you mean flythrough?) (shipped: "},
      {{kTracegen, "record", "--default-scene", "--path", "flythrough:elevation=10", "--out", "never.trace"},
       "key 'elevation': unknown key for path 'flythrough' (a fly-through); valid keys: frames, framing\n"},
      {{kTracegen, "record", "--default-scene", "--path", "orbit:frmaes=2", "--out", "never.trace"},
       "key 'frmaes': unknown key for path 'orbit' (did you mean frames?); valid keys: frames, framing, elevation"},
      {{kTracegen, "record", "--default-scene", "--transfer", "ct-bnoe", "--out", "never.trace"},
       "no such transfer function file or preset (did you mean ct-bone?)"},
      {{kReplay, "run", ci_trace(), "--config", kSourceDir + "/configs/memory/papr.pbtxt"},
       "error: " + kSourceDir + "/configs/memory/papr.pbtxt: cannot open: No such file or directory (did you mean " +
           kSourceDir + "/configs/memory/paper.pbtxt?); built-in presets: conventional-dram, "},
      {{kReplay, "describe-config", "hbm"},
       "error: hbm: no such memory config file or built-in preset (did you mean hbm2?) (presets: conventional-dram, "},
  };
  for (const SpecCase& c : cases) {
    const CliResult r = run_cli(c.argv);
    EXPECT_EQ(r.exit_code, 2) << c.needle << "\n" << r.output;
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << "want: " << c.needle << "\ngot:  " << r.output;
    EXPECT_EQ(r.output.find("volume_spec_help"), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << "one error line: " << r.output;
  }
  EXPECT_FALSE(fs::exists("never.trace"));
}

// A shipped path takes inline overrides; the trace has the overridden frame count and the path's own
// keyframes (a fly-through).
TEST(CliErrors, ShippedPathsTakeInlineOverrides) {
  TempDir dir;
  const std::string trace = dir.file("fly.trace");
  const CliResult rec = run_cli({kTracegen, "record", "--volume", "marschner-lobb:size=8", "--path",
                                 "flythrough:frames=2", "--image", "8x8", "--out", trace, "--quiet"});
  ASSERT_EQ(rec.exit_code, 0) << rec.output;
  const CliResult info = run_cli({kTracegen, "info", trace});
  EXPECT_NE(info.output.find("path:       flythrough (fly-through)"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("frames:     2"), std::string::npos) << info.output;
}

// Help lists every shipped path, transfer preset and memory preset, and states defaults.
TEST(CliErrors, HelpListsShippedPresetsAndDefaults) {
  const CliResult record = run_cli({kTracegen, "record", "--help"});
  ASSERT_EQ(record.exit_code, 0);
  for (const char* kind : {"paths", "transfer"})
    for (const auto& e : fs::directory_iterator(kSourceDir + "/configs/" + kind))
      EXPECT_NE(record.output.find(e.path().stem().string()), std::string::npos)
          << kind << " " << e.path().stem() << " missing from tracegen record --help";
  EXPECT_NE(record.output.find("brain-front"), std::string::npos);
  EXPECT_NE(record.output.find("without size= or dims= is 64^3"), std::string::npos) << record.output;
  EXPECT_NE(record.output.find("flythrough:frames=8"), std::string::npos) << record.output;
  const CliResult replay = run_cli({kReplay, "run", "--help"});
  for (const auto& e : fs::directory_iterator(kSourceDir + "/configs/memory"))
    EXPECT_NE(replay.output.find(e.path().stem().string()), std::string::npos)
        << e.path().stem() << " missing from replay run --help";
  const CliResult report = run_cli({kAnalysis, "report", "--help"});
  for (const char* d : {"(default 2,3,4,6)", "(default 30,60,120,240,480,960)", "(default 2,4,8)"})
    EXPECT_NE(report.output.find(d), std::string::npos) << d << " missing from analysis report --help";
}

// Output directories: every directory flag creates its directory with its parents; a path that is a
// file is refused (docs/output-paths.md).
TEST(CliErrors, OutputDirectoriesAreCreatedTheSameWay) {
  TempDir dir;
  const std::string images = dir.file("deep/images");
  const CliResult d = run_cli({kReplay, "run", ci_trace(), "--config", paper(), "--fidelity", "data", "--frames", "0",
                               "--image-dir", images, "--quiet"});
  EXPECT_EQ(d.exit_code, 0) << d.output;
  EXPECT_TRUE(fs::is_directory(images));
  const std::string pngs = dir.file("a/b/png");
  const CliResult p = run_cli({kTracegen, "render", "--volume", "marschner-lobb:size=8", "--path", "orbit:frames=1",
                               "--image", "8x8", "--png-dir", pngs, "--quiet"});
  EXPECT_EQ(p.exit_code, 0) << p.output;
  EXPECT_TRUE(fs::is_directory(pngs));
  const std::string file = dir.file("plain-file");
  std::ofstream(file) << "x";
  const CliResult f = run_cli({kReplay, "run", ci_trace(), "--config", paper(), "--fidelity", "data", "--frames", "0",
                               "--image-dir", file, "--quiet"});
  EXPECT_EQ(f.exit_code, 2) << f.output;
  EXPECT_EQ(f.output, "error: " + file + ": is a file, not a directory (an output directory is needed here)\n");
  const CliResult s = run_cli({kAnalysis, "sram", "--volume-edge", "16", "--n", "4", "--out", file + "/sub"});
  EXPECT_EQ(s.exit_code, 2) << s.output;
  EXPECT_NE(s.output.find(file + ": is a file, not a directory"), std::string::npos) << s.output;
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
