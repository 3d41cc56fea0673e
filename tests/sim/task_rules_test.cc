#include "services/sim/task_rules.h"

#include <gtest/gtest.h>

namespace msact::sim {
namespace {

const char* kLeft = "vx300s_left/10_left_gripper_finger";
const char* kRight = "vx300s_right/10_right_gripper_finger";

ContactSet Contacts(std::initializer_list<std::pair<const char*, const char*>> pairs) {
  ContactSet set;
  for (const auto& [a, b] : pairs) set.Add(a, b);
  return set;
}

TEST(TaskRulesTest, TransferCubeStages) {
  const TaskId t = TaskId::kTransferCube;
  EXPECT_EQ(RewardStage(t, Contacts({{"red_box", "table"}})), 0);
  EXPECT_EQ(RewardStage(t, Contacts({{"red_box", "table"}, {"red_box", kRight}})), 1);
  EXPECT_EQ(RewardStage(t, Contacts({{kRight, "red_box"}})), 2);  // order does not matter
  EXPECT_EQ(RewardStage(t, Contacts({{"red_box", kLeft}, {"red_box", "table"}})), 3);
  EXPECT_EQ(RewardStage(t, Contacts({{"red_box", kLeft}, {"red_box", kRight}})), 4);
  EXPECT_EQ(RewardStage(t, Contacts({{"red_box", kLeft}})), 4);
  // The right arm's *other* finger does not count (ACT checks one finger per arm).
  EXPECT_EQ(RewardStage(t, Contacts({{"red_box", "vx300s_right/10_left_gripper_finger"}})), 0);
}

TEST(TaskRulesTest, InsertionStages) {
  const TaskId t = TaskId::kInsertion;
  const ContactSet on_table = Contacts({{"red_peg", "table"}, {"socket-1", "table"}});
  EXPECT_EQ(RewardStage(t, on_table), 0);
  EXPECT_EQ(
      RewardStage(t, Contacts({{"red_peg", kRight}, {"socket-3", kLeft}, {"red_peg", "table"}})),
      1);
  EXPECT_EQ(RewardStage(t, Contacts({{"red_peg", kRight}, {"socket-3", kLeft}})), 2);
  EXPECT_EQ(
      RewardStage(t, Contacts({{"red_peg", kRight}, {"socket-2", kLeft}, {"socket-4", "table"}})),
      1);
  EXPECT_EQ(RewardStage(t, Contacts({{"red_peg", "socket-2"}})), 3);
  EXPECT_EQ(RewardStage(t, Contacts({{"red_peg", "socket-2"}, {"red_peg", "table"}})), 0);
  EXPECT_EQ(RewardStage(t, Contacts({{"red_peg", "pin"}, {"red_peg", "table"}})), 4);
}

TEST(TaskRulesTest, PaperColumnsMapToStages) {
  ASSERT_EQ(PaperColumns(TaskId::kTransferCube).size(), 3u);
  EXPECT_STREQ(PaperColumns(TaskId::kTransferCube)[1].name, "lift");
  EXPECT_EQ(PaperColumns(TaskId::kTransferCube)[2].min_stage, 4);
  EXPECT_STREQ(PaperColumns(TaskId::kInsertion)[0].name, "grasp");
  EXPECT_EQ(PaperColumns(TaskId::kInsertion)[0].min_stage, 2);
  EXPECT_EQ(StageName(TaskId::kInsertion, 3), "contact");
}

TEST(TaskRulesTest, SamplingIsSeededAndWithinActRanges) {
  EXPECT_EQ(SampleObjectPoses(TaskId::kTransferCube, 7),
            SampleObjectPoses(TaskId::kTransferCube, 7));
  EXPECT_NE(SampleObjectPoses(TaskId::kTransferCube, 7),
            SampleObjectPoses(TaskId::kTransferCube, 8));
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const ObjectPose box = SampleObjectPoses(TaskId::kTransferCube, seed)[0];
    EXPECT_GE(box[0], 0.0);
    EXPECT_LE(box[0], 0.2);
    EXPECT_GE(box[1], 0.4);
    EXPECT_LE(box[1], 0.6);
    EXPECT_DOUBLE_EQ(box[2], 0.05);
    const auto insertion = SampleObjectPoses(TaskId::kInsertion, seed);
    EXPECT_GE(insertion[0][0], 0.1);   // peg right of centre
    EXPECT_LE(insertion[1][0], -0.1);  // socket left of centre
  }
}

}  // namespace
}  // namespace msact::sim
