#include "services/sim/evaluation.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace msact::sim {
namespace {

TEST(EvaluationTest, SummaryCountsEpisodesPerPaperColumn) {
  std::vector<EpisodeOutcome> outcomes;
  for (int stage : {0, 1, 2, 4, 4, 3}) outcomes.push_back({0, stage, 400, 400, 12.5});
  const EvalReport report = Summarize(TaskId::kTransferCube, outcomes);
  ASSERT_EQ(report.columns.size(), 3u);
  EXPECT_EQ(report.columns[0].successes, 5);  // touch: stage >= 1
  EXPECT_EQ(report.columns[1].successes, 4);  // lift: stage >= 2
  EXPECT_EQ(report.columns[2].successes, 2);  // transfer: stage 4
  EXPECT_DOUBLE_EQ(report.mean_response_ms, 12.5);
  EXPECT_NE(FormatTable(report).find("transfer"), std::string::npos);
  const auto json = nlohmann::json::parse(ToJson(report));
  EXPECT_EQ(json["stages"][2]["successes"], 2);
  EXPECT_EQ(json["per_episode"].size(), 6u);
}

}  // namespace
}  // namespace msact::sim
