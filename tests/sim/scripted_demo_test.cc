#include "services/sim/scripted_demo.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "services/common/episode_io.h"
#include "services/sim/scripted_recording.h"
#include "tests/common/test_support.h"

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

TEST(ScriptedDemoTest, RecordedEpisodeIsActFormatAndFlagged) {
  const testing::ScopedTempDir temp("msact_scripted");
  const std::string dir = temp.path().string();
  ScriptedRecordingConfig config;
  config.cameras = {"top", "front"};
  config.image_height_px = 48;
  config.image_width_px = 64;
  config.episode_ticks = 60;  // too short to succeed: must be flagged as a failure
  ScriptedRecorder dut(config, RobotConfig::OriginalAloha());
  const int stage = dut.Record(2, dir + "/episode_0.hdf5");
  EpisodeReader reader(dir + "/episode_0.hdf5");
  EXPECT_TRUE(reader.metadata().sim);
  EXPECT_EQ(reader.num_ticks(), 60);
  EXPECT_EQ(reader.layout().camera_names, config.cameras);
  EXPECT_EQ(reader.layout().image_width, 64);
  EXPECT_LT(stage, kMaxRewardStage);
  EXPECT_EQ(reader.metadata().numbers.at("scripted_success"), 0);
  EXPECT_EQ(reader.metadata().numbers.at("max_reward_stage"), stage);
  // The action is the command, the qpos the observation: they differ while the arm moves.
  const auto qpos = reader.ReadJointArray("qpos");
  const auto action = reader.ReadJointArray("action");
  EXPECT_NE(qpos, action);
}

}  // namespace
}  // namespace msact::sim
