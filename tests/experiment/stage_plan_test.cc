#include "services/experiment/stage_plan.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "tests/experiment/protocol_fixture.h"

namespace msact::experiment {
namespace {

using StagePlanTest = testing::ProtocolFixture;
using testing::kProtocol;

TEST_F(StagePlanTest, PlanOrdersStagesSoEachVariantsCleanResultComesEarly) {
  const Protocol p = Parse(kProtocol);
  const std::vector<Stage> stages = PlanStages(p);
  std::vector<std::string> ids;
  for (const Stage& s : stages) ids.push_back(s.id);
  const std::vector<std::string> first_task(ids.begin(), ids.begin() + 13);
  EXPECT_EQ(first_task, (std::vector<std::string>{
                            "demos transfer_cube",
                            "train transfer_cube/act",
                            "eval transfer_cube/act/clean",
                            "train transfer_cube/msact",
                            "eval transfer_cube/msact/clean",
                            "train transfer_cube/msact_no_latt",
                            "eval transfer_cube/msact_no_latt/clean",
                            "eval transfer_cube/act/tint",
                            "eval transfer_cube/msact/tint",
                            "eval transfer_cube/act/step_00000010",
                            "eval transfer_cube/act/step_00000020",
                            "eval transfer_cube/msact/step_00000010",
                            "eval transfer_cube/msact/step_00000020",
                        }));
  EXPECT_EQ(ids[13], "eval transfer_cube/msact_no_latt/step_00000010");
  EXPECT_EQ(ids[15], "demos insertion");
  EXPECT_EQ(stages.size(), 30u);
  // Different stages never share a directory or an identity.
  for (size_t i = 0; i < stages.size(); ++i) {
    for (size_t j = i + 1; j < stages.size(); ++j) {
      EXPECT_NE(stages[i].dir, stages[j].dir);
      EXPECT_NE(stages[i].identity_hash, stages[j].identity_hash);
    }
  }
  const Stage& tint = stages[7];
  EXPECT_EQ(EvaluatedCheckpoint(tint),
            (dir_.path() / "out/train/transfer_cube/act/final").string());
  const std::vector<std::string> argv = StageCommand(p, tint, {"/bin", "udpm://x"});
  EXPECT_EQ(argv[0], "/bin/msact-sim");
  EXPECT_EQ(argv.back(), "tint");
  EXPECT_EQ(EvaluatedCheckpoint(stages[9]),
            (dir_.path() / "out/train/transfer_cube/act/checkpoints/step_00000010").string());
  const std::vector<std::string> train = StageCommand(p, stages[3], {"/bin", ""}, "/ck/step_1");
  EXPECT_EQ(train[train.size() - 2], "--resume");
  EXPECT_NE(std::find(train.begin(), train.end(), "0.0003"), train.end());
}

// The value after `flag` in argv, or "" when the flag is absent.
std::string FlagValue(const std::vector<std::string>& argv, const std::string& flag) {
  const auto it = std::find(argv.begin(), argv.end(), flag);
  return it == argv.end() || it + 1 == argv.end() ? "" : *(it + 1);
}

TEST_F(StagePlanTest, AnEvaluationServesItsCheckpointOnTheExperimentsBus) {
  const Protocol p = Parse(kProtocol);
  const std::vector<Stage> stages = PlanStages(p);
  const auto series = std::find_if(stages.begin(), stages.end(), [](const Stage& s) {
    return s.id == "eval transfer_cube/msact/step_00000020";
  });
  ASSERT_NE(series, stages.end());
  EXPECT_EQ(series->kind, StageKind::kEvaluation);
  EXPECT_EQ(series->checkpoint_step, 20);
  EXPECT_EQ(series->input_dir, (dir_.path() / "out/train/transfer_cube/msact").string());
  const std::vector<std::string> serve = ServeCommand(p, *series, {"/opt/msact", "udpm://y"});
  EXPECT_EQ(serve[0], "/opt/msact/msact-policy");
  EXPECT_EQ(serve[1], "serve");
  EXPECT_EQ(FlagValue(serve, "--checkpoint"), EvaluatedCheckpoint(*series));
  EXPECT_EQ(FlagValue(serve, "--lcm-url"), "udpm://y");
  const std::vector<std::string> eval = StageCommand(p, *series, {"/opt/msact", "udpm://y"});
  EXPECT_EQ(FlagValue(eval, "--lcm-url"), "udpm://y");
  EXPECT_EQ(series->episodes, p.evaluation.series_episodes);
  EXPECT_EQ(FlagValue(eval, "--episodes"), std::to_string(p.evaluation.series_episodes));
}

TEST_F(StagePlanTest, AVariantWithoutConditionsGetsNoDisturbanceStages) {
  const std::vector<Stage> stages = PlanStages(Parse(kProtocol));
  for (const Stage& s : stages) {
    if (s.variant == "msact_no_latt") {
      EXPECT_NE(s.condition, "tint") << s.id;
    }
  }
  const auto demos = std::count_if(stages.begin(), stages.end(), [](const Stage& s) {
    return s.kind == StageKind::kDemonstrations;
  });
  EXPECT_EQ(demos, 2);  // one per task
}

}  // namespace
}  // namespace msact::experiment
