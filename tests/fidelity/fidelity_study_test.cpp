// `analysis fidelity`: the study runs the four levels, measures their errors against data and writes
// the table and JSON.
#include <gtest/gtest.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <unistd.h>

#include <filesystem>

#include "temp_dir.h"
#include "fidelity.h"
#include "synthetic_scene.h"

namespace volmem {
namespace {

namespace fs = std::filesystem;

TEST(FidelityStudy, RunsAllLevelsAndReportsErrorsAgainstData) {
  volmem::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const std::string trace_path = (dir / "orbit.vtr").string();
  const uint32_t dims[3] = {32, 32, 32};
  testscene::write_synthetic_trace(trace_path, "marschner-lobb:size=32", dims, 4,
                                   testscene::make_path(testscene::PathKind::kOrbit, true, 32, 2, 24));
  TraceReader trace(trace_path);
  pb::MemoryConfig config = replay::load_memory_config(
      (fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string(), {});
  auto results = analysis::run_fidelity_study(trace, config, 0, UINT32_MAX, 1,
                                              {replay::Fidelity::kData, replay::Fidelity::kTiming,
                                               replay::Fidelity::kSubcube, replay::Fidelity::kAnalytic});
  ASSERT_EQ(results.size(), 4u);
  EXPECT_EQ(results[0].report.totals().cycles(), results[1].report.totals().cycles());
  for (const auto& r : results) EXPECT_GT(r.report.totals().cycles(), 0u);

  const std::string text = analysis::fidelity_table_text(results, false);
  for (const char* word : {"data", "timing", "subcube", "analytic", "port_contention", "speed-up"}) {
    EXPECT_NE(text.find(word), std::string::npos) << word;
  }
  google::protobuf::Struct json;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(analysis::fidelity_json(results, trace_path, "paper"), &json).ok());
  const auto& levels = json.fields().at("levels").list_value();
  ASSERT_EQ(levels.values_size(), 4);
  const auto& timing = levels.values(1).struct_value().fields();
  EXPECT_EQ(timing.at("fidelity").string_value(), "timing");
  EXPECT_EQ(timing.at("cycles_error_pct").number_value(), 0);
  const auto& analytic = levels.values(3).struct_value().fields();
  const double expected = (double(results[3].report.totals().cycles()) - double(results[0].report.totals().cycles())) /
                          double(results[0].report.totals().cycles()) * 100;
  EXPECT_NEAR(analytic.at("cycles_error_pct").number_value(), expected, 1e-9);
  EXPECT_EQ(analytic.at("stall_cycles").struct_value().fields().size(), 5u);
  fs::remove_all(dir);
}

// A level made of its time and figures (the Pareto rows need nothing else of a report).
analysis::FidelityLevelResult level_with(replay::Fidelity f, double cpu_seconds, uint64_t cycles, uint64_t contention) {
  analysis::FidelityLevelResult r;
  r.level = f;
  r.cpu_seconds = cpu_seconds;
  r.report.set_frame_count(2);
  r.report.mutable_totals()->set_cycles(cycles);
  r.report.mutable_totals()->mutable_stall_cycles()->set_port_contention(contention);
  return r;
}

TEST(FidelityStudy, ParetoTableMarksALevelThatAnotherIsNoSlowerAndNoLessAccurateThan) {
  // data is the reference; timing exact and faster; subcube slower than timing and wrong (the ladder
  // of issue 13 before the fix): dominated by timing; analytic faster than timing but wrong: optimal.
  std::vector<analysis::FidelityLevelResult> results;
  results.push_back(level_with(replay::Fidelity::kData, 4.0, 1000, 100));
  results.push_back(level_with(replay::Fidelity::kTiming, 1.0, 1000, 100));
  results.push_back(level_with(replay::Fidelity::kSubcube, 1.25, 1680, 780));
  results.push_back(level_with(replay::Fidelity::kAnalytic, 0.5, 1110, 210));
  const std::vector<analysis::ParetoRow> rows = analysis::fidelity_pareto(results);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].dominated_by, "timing");  // as accurate, 4x slower
  EXPECT_EQ(rows[1].dominated_by, "");
  EXPECT_EQ(rows[2].dominated_by, "timing");
  EXPECT_EQ(rows[3].dominated_by, "");
  EXPECT_DOUBLE_EQ(rows[1].cpu_ms_per_frame, 500);  // 1 s over 2 frames
  EXPECT_DOUBLE_EQ(rows[3].speedup_vs_timing, 2);
  EXPECT_DOUBLE_EQ(rows[2].speedup_vs_timing, 0.8);
  EXPECT_NEAR(rows[2].cycles_error_pct, 68, 1e-9);
  EXPECT_NEAR(rows[2].stall_error_pct[4], 68, 1e-9);  // port_contention: (780 - 100) / 1000
  EXPECT_NEAR(rows[3].error_pct, 11, 1e-9);
  const std::string text = analysis::fidelity_pareto_text(results, false);
  EXPECT_NE(text.find("dominated by timing"), std::string::npos) << text;
  EXPECT_NE(text.find("optimal"), std::string::npos) << text;
  // subcube made accurate and fast: no longer dominated
  results[2] = level_with(replay::Fidelity::kSubcube, 0.75, 1003, 103);
  EXPECT_EQ(analysis::fidelity_pareto(results)[2].dominated_by, "");
  google::protobuf::Struct json;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(analysis::fidelity_json(results, "t", "paper"), &json).ok());
  const auto& data = json.fields().at("levels").list_value().values(0).struct_value().fields();
  EXPECT_EQ(data.at("pareto").string_value(), "dominated");
  EXPECT_EQ(data.at("dominated_by").string_value(), "timing");
  EXPECT_DOUBLE_EQ(data.at("cpu_ms_per_frame").number_value(), 2000);
}

}  // namespace
}  // namespace volmem
