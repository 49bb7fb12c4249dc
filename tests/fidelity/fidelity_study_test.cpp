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

}  // namespace
}  // namespace volmem
