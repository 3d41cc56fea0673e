#include "services/policy/train/training_log.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "tests/common/test_support.h"

namespace msact::policy {
namespace {

std::vector<std::string> Lines(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(TrainingLogTest, TrainRowsAverageTheirStepsAndAResumedRunAppendsAfterItsStep) {
  testing::ScopedTempDir dir("msact_training_log");
  {
    TrainingLog dut(dir.path(), std::nullopt);
    dut.AddStep({1.0, 0.5, 0.25, 0.0});
    dut.AddStep({3.0, 1.5, 0.75, 2.0});
    const LossValues mean = dut.WriteTrainRow(2, 10.0);
    EXPECT_DOUBLE_EQ(mean.total, 2.0);
    EXPECT_DOUBLE_EQ(mean.attention, 1.0);
    dut.WriteValidationRow(2, {4.0, 3.0, 0.5, 0.5}, 11.0);
    dut.AddStep({6.0, 6.0, 0.0, 0.0});
    EXPECT_DOUBLE_EQ(dut.WriteTrainRow(3, 12.0).total, 6.0) << "a row averages its own steps";
  }
  EXPECT_EQ(Lines(dir.path() / "metrics.csv"),
            (std::vector<std::string>{"step,split,total,reconstruction,kl,attention,elapsed_s",
                                      "2,train,2,1,0.5,1,10", "2,val,4,3,0.5,0.5,11",
                                      "3,train,6,6,0,0,12"}));
  {
    TrainingLog resumed(dir.path(), /*resumed_at_step=*/3);
    resumed.AddStep({1.0, 1.0, 0.0, 0.0});
    resumed.WriteTrainRow(4, 13.0);
    resumed.Plot();
  }
  const std::vector<std::string> lines = Lines(dir.path() / "metrics.csv");
  ASSERT_EQ(lines.size(), 5u) << "the resumed run keeps the history";
  EXPECT_EQ(lines.back(), "4,train,1,1,0,0,13");
  EXPECT_GT(std::filesystem::file_size(dir.path() / "loss_curve.png"), 100u);

  // Resumed at an earlier checkpoint, the rows its killed successor wrote after it go.
  { TrainingLog earlier(dir.path(), /*resumed_at_step=*/2); }
  EXPECT_EQ(Lines(dir.path() / "metrics.csv"),
            (std::vector<std::string>{"step,split,total,reconstruction,kl,attention,elapsed_s",
                                      "2,train,2,1,0.5,1,10", "2,val,4,3,0.5,0.5,11"}));

  TrainingLog fresh(dir.path(), std::nullopt);
  EXPECT_EQ(Lines(dir.path() / "metrics.csv").size(), 1u) << "a new run starts a new CSV";
}

TEST(TrainingLogTest, AResumedRunDropsARowThatAKillCutShortAndPlotsTheRest) {
  testing::ScopedTempDir dir("msact_training_log_torn");
  {
    TrainingLog dut(dir.path(), std::nullopt);
    dut.AddStep({1.0, 0.5, 0.25, 0.0});
    dut.WriteTrainRow(1, 10.0);
  }
  // Killed while writing step 2's row "2,train,0.5,0.25,0,0,11.5": every field there, the last
  // one cut short, and no newline.
  std::ofstream(dir.path() / "metrics.csv", std::ios::app) << "2,train,0.5,0.25,0,0,1";
  {
    TrainingLog resumed(dir.path(), /*resumed_at_step=*/2);
    resumed.AddStep({2.0, 1.0, 0.0, 0.5});
    resumed.WriteTrainRow(3, 12.0);
    resumed.Plot();
  }
  EXPECT_EQ(Lines(dir.path() / "metrics.csv"),
            (std::vector<std::string>{"step,split,total,reconstruction,kl,attention,elapsed_s",
                                      "1,train,1,0.5,0.25,0,10", "3,train,2,1,0,0.5,12"}));
  EXPECT_GT(std::filesystem::file_size(dir.path() / "loss_curve.png"), 100u);
}

}  // namespace
}  // namespace msact::policy
