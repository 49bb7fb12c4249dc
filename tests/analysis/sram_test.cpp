// analysis sram: the SRAM formulas against values worked out by hand, and the minimum of the curve.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "sram.h"
#include "test_util.h"

namespace volmem::analysis {
namespace {

TEST(SramTest, CeilLog2) {
  EXPECT_EQ(ceil_log2(1), 0u);
  EXPECT_EQ(ceil_log2(2), 1u);
  EXPECT_EQ(ceil_log2(3), 2u);
  EXPECT_EQ(ceil_log2(65536), 16u);
  EXPECT_EQ(ceil_log2(65537), 17u);
}

// N = 512, n = 4, B = 3, bank from the analytic bound:
//   bank = N^2 * 4n = 262144 * 16 = 4194304 voxels (over 8 units; 524288 per unit)
//   cache = 3 * 4194304 * 16 bits = 201326592 bits
//   entries = 512^3 / 4^3 = 134217728 / 64 = 2097152
//   slots = 4194304 / 64 = 65536 -> 16 bits; bank id: ceil(log2 3) = 2 bits; valid 1 bit -> 19 bits
//   mapper = 2097152 * 19 = 39845888 bits; total = 201326592 + 39845888 = 241172480 bits
TEST(SramTest, PaperCaseByHand) {
  SramBreakdown s = sram_breakdown(512, 4, 3, 4194304);
  EXPECT_EQ(s.slots, 65536u);
  EXPECT_EQ(s.cache_bits, 201326592u);
  EXPECT_EQ(s.mapper_entries, 2097152u);
  EXPECT_EQ(s.mapper_entry_bits, 19u);
  EXPECT_EQ(s.mapper_bits, 39845888u);
  EXPECT_EQ(s.total_bits, 241172480u);
}

// N = 512, n = 2: bank = 262144 * 8 = 2097152 voxels; cache = 3 * 2097152 * 16 = 100663296 bits;
// entries = 256^3 = 16777216; slots = 2097152 / 8 = 262144 -> 18 bits, + 2 + 1 = 21 bits;
// mapper = 16777216 * 21 = 352321536; total = 452984832.
// n = 8: bank = 8388608; cache = 402653184; entries = 64^3 = 262144; slots = 16384 -> 14 + 3 = 17;
// mapper = 4456448; total = 407109632. Both exceed n = 4's 241172480: the minimum is at n = 4.
TEST(SramTest, CurveHasItsMinimumAtFour) {
  SramOptions o;
  o.volume_edge = 512;
  o.n = {2, 4, 8, 16, 32};
  o.simulate = false;
  std::vector<SramRow> rows = sram_curve(o);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0].analytic.total_bits, 452984832u);
  EXPECT_EQ(rows[1].analytic.total_bits, 241172480u);
  EXPECT_EQ(rows[2].analytic.total_bits, 407109632u);
  EXPECT_EQ(sram_minimum(rows, false), 1u);
  // the cache part grows with n, the table part shrinks
  for (size_t i = 1; i < rows.size(); ++i) {
    EXPECT_GT(rows[i].analytic.cache_bits, rows[i - 1].analytic.cache_bits);
    EXPECT_LT(rows[i].analytic.mapper_bits, rows[i - 1].analytic.mapper_bits);
  }
  EXPECT_NE(format_sram_text(o, rows).find("<- min"), std::string::npos);
}

// With the simulated bank-bound the banks shrink, so each total is smaller than the analytic one.
TEST(SramTest, SimulatedBanksAreSmaller) {
  SramOptions o;
  o.volume_edge = 64;
  o.n = {2, 4, 8};
  o.max_subcubes_per_axis = 16;  // n=2 runs at edge 32 and is scaled: keeps the test fast
  std::vector<SramRow> rows = sram_curve(o);
  for (const SramRow& r : rows) {
    ASSERT_TRUE(r.simulated_valid);
    EXPECT_LT(r.simulated.total_bits, r.analytic.total_bits) << r.n;
    EXPECT_EQ(r.simulated.bank_voxels % (r.n * r.n * r.n), 0u);
  }
  EXPECT_EQ(rows[0].simulated_edge, 32u);
  EXPECT_EQ(rows[1].simulated_edge, 64u);
}

// Both bank-bound criteria: the one-bank bound (whole slice in one bank) lies between the two-banks
// bound and the analytic N^2*4n, and the table, CSV and JSON carry it.
TEST(SramTest, ReportsBothBankBoundCriteria) {
  SramOptions o;
  o.volume_edge = 32;
  o.n = {2, 4};
  o.threads = 2;
  std::vector<SramRow> rows = sram_curve(o);
  for (const SramRow& r : rows) {
    EXPECT_GT(r.one_bank.bank_voxels, r.simulated.bank_voxels) << r.n;
    EXPECT_LT(r.one_bank.bank_voxels, r.analytic.bank_voxels) << r.n;
    EXPECT_EQ(r.one_bank.bank_voxels % (r.n * r.n * r.n), 0u);
    EXPECT_NEAR(r.one_bank_ratio, double(r.one_bank.bank_voxels) / r.analytic.bank_voxels, 1e-9);
    EXPECT_EQ(bank_in_n2n(32, r.n, r.analytic.bank_voxels), 4.0);
  }
  std::string text = format_sram_text(o, rows), csv = sram_csv(rows), json = sram_json(o, rows);
  EXPECT_NE(text.find("1-bank total KiB"), std::string::npos);
  EXPECT_NE(text.find("minimum (one-bank bound)"), std::string::npos);
  EXPECT_NE(csv.find("one_bank_total_bits"), std::string::npos);
  EXPECT_EQ(csv.substr(0, csv.find('\n')).find("sim_total_bits,one_bank_voxels"), csv.find("sim_total_bits"));
  EXPECT_NE(json.find("\"one_bank\": {\"bank_voxels\": " + std::to_string(rows[1].one_bank.bank_voxels)), std::string::npos);
  EXPECT_NE(json.find("\"bank_in_N2n\""), std::string::npos);
  EXPECT_NE(json.find("\"min_n_one_bank\""), std::string::npos);
}

// The plot has a tick at every n of the curve (16 included) and marks each total curve's own minimum,
// not only the analytic one.
TEST(SramTest, PlotTicksEveryNAndMarksEachMinimum) {
  SramOptions o;
  o.volume_edge = 512;
  std::vector<SramRow> rows;
  const uint64_t analytic[] = {900, 500, 700, 800}, two_banks[] = {800, 300, 200, 600}, one_bank[] = {850, 400, 650, 150};
  for (int i = 0; i < 4; ++i) {
    SramRow r;
    r.n = 2u << i;  // 2, 4, 8, 16
    r.analytic.total_bits = analytic[i] * 8192;
    r.simulated.total_bits = two_banks[i] * 8192;
    r.one_bank.total_bits = one_bank[i] * 8192;
    r.simulated_valid = true;
    rows.push_back(r);
  }
  o.simulate = true;
  const std::string gp = sram_gnuplot_script(o, rows);
  EXPECT_NE(gp.find("set xtics (2,4,8,16)"), std::string::npos) << gp;
  EXPECT_NE(gp.find("'minimum (analytic)' at 4,500 "), std::string::npos) << gp;
  EXPECT_NE(gp.find("'minimum (two banks)' at 8,200 "), std::string::npos) << gp;
  EXPECT_NE(gp.find("'minimum (one bank)' at 16,150 "), std::string::npos) << gp;
  o.simulate = false;
  EXPECT_EQ(sram_gnuplot_script(o, rows).find("two banks"), std::string::npos);
}

// `sram --out DIR` with a relative DIR: the files it generates name each other relative to DIR (the
// .gp reads sram.csv and writes sram.png), never the absolute path of the run; sram.txt is the
// printed table; the summary line names DIR as given.
TEST(SramTest, OutputNamesPathsAsGiven) {
  testing::TempDir dir;
  auto slurp = [](const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string cmd = "cd '" + dir.str() + "' && " + ANALYSIS_BIN +
                          " sram --volume-edge 32 --n 2,4 --analytic-only --out out/sram >stdout.txt 2>&1";
  int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp(dir.file("stdout.txt"));
  const std::string out = slurp(dir.file("stdout.txt")), gp = slurp(dir.file("out/sram/sram.gp")),
                    txt = slurp(dir.file("out/sram/sram.txt"));
  ASSERT_FALSE(gp.empty());
  ASSERT_FALSE(txt.empty());
  EXPECT_NE(gp.find("set output 'sram.png'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("plot 'sram.csv'"), std::string::npos) << gp;
  for (const std::string* f : {&gp, &txt, &out}) EXPECT_EQ(f->find(dir.str()), std::string::npos) << *f;
  EXPECT_EQ(out.find(txt), 0u);  // the file is the table printed
  EXPECT_NE(out.find("wrote out/sram: sram.txt, sram.csv, sram.json"), std::string::npos) << out;
  EXPECT_FALSE(slurp(dir.file("out/sram/sram.csv")).empty());
}

}  // namespace
}  // namespace volmem::analysis
