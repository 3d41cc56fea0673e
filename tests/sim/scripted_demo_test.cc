#include "services/sim/scripted_demo.h"

#include <gtest/gtest.h>

namespace msact::sim {
namespace {

int Successes(TaskId task, int seeds) {
  const RobotConfig robot = RobotConfig::OriginalAloha();
  AlohaSim replay({}, task, robot);
  int successes = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    const auto commands = ScriptedJointTrajectory(task, seed, robot);
    successes += ReplayJointTrajectory(&replay, seed, commands) == kMaxRewardStage ? 1 : 0;
  }
  return successes;
}

// The benchmark's figures on a small fixed set of seeds: transfer >= 95%, insertion >= 85%.
TEST(ScriptedDemoTest, TransferCubeSucceeds) {
  EXPECT_GE(Successes(TaskId::kTransferCube, 10), 10);
}
TEST(ScriptedDemoTest, InsertionSucceeds) { EXPECT_GE(Successes(TaskId::kInsertion, 10), 9); }

TEST(ScriptedDemoTest, SameSeedGivesTheSameTrajectory) {
  const RobotConfig robot = RobotConfig::OriginalAloha();
  const auto a = ScriptedJointTrajectory(TaskId::kTransferCube, 5, robot, 120);
  const auto b = ScriptedJointTrajectory(TaskId::kTransferCube, 5, robot, 120);
  const auto c = ScriptedJointTrajectory(TaskId::kTransferCube, 6, robot, 120);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // And the replay is bit-identical too.
  AlohaSim sim({}, TaskId::kTransferCube, robot);
  std::vector<RigState> first, second;
  ReplayJointTrajectory(
      &sim, 5, a, [&](int64_t, const RigState& s, const JointCommand&) { first.push_back(s); });
  ReplayJointTrajectory(
      &sim, 5, a, [&](int64_t, const RigState& s, const JointCommand&) { second.push_back(s); });
  ASSERT_EQ(first.size(), second.size());
  for (size_t t = 0; t < first.size(); ++t) EXPECT_EQ(first[t].position, second[t].position);
}

}  // namespace
}  // namespace msact::sim
