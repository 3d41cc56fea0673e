#include "services/sim/scripted_recording.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>

#include "services/common/episode_io.h"
#include "services/sim/scripted_demo.h"
#include "tests/common/test_support.h"

namespace msact::sim {
namespace {

class ScriptedRecordingTest : public ::testing::Test {
 protected:
  std::string Path(const std::string& name) const { return temp_ / name; }

  const testing::ScopedTempDir temp_{"msact_scripted"};
  const RobotConfig robot_ = RobotConfig::OriginalAloha();
};

TEST_F(ScriptedRecordingTest, RecordedEpisodeIsActFormatAndFlagged) {
  ScriptedRecordingConfig config;
  config.cameras = {"top", "front"};
  config.image_height_px = 48;
  config.image_width_px = 64;
  config.episode_ticks = 60;  // too short to succeed: must be flagged as a failure
  ScriptedRecorder dut(config, robot_);
  const int stage = dut.Record(2, Path("episode_0.hdf5"));
  EpisodeReader reader(Path("episode_0.hdf5"));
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

// A whole episode: flagged a success, the seed and task stored, the actions exactly pass 1's
// joint trajectory, the ticks 20 ms apart on the sim clock from zero.
TEST_F(ScriptedRecordingTest, AFullEpisodeIsFlaggedASuccessWithItsSeedAndTheScriptedActions) {
  ScriptedRecordingConfig config;
  config.image_height_px = 24;
  config.image_width_px = 32;
  ScriptedRecorder dut(config, robot_);
  EXPECT_EQ(dut.Record(0, Path("episode_0.hdf5")), kMaxRewardStage);
  const EpisodeReader reader(Path("episode_0.hdf5"));
  const int64_t ticks = ScriptedTrajectory::kEpisodeTicks;
  ASSERT_EQ(reader.num_ticks(), ticks);
  EXPECT_EQ(reader.metadata().task, "transfer_cube");
  EXPECT_EQ(reader.metadata().numbers.at("scripted_success"), 1);
  EXPECT_EQ(reader.metadata().numbers.at("max_reward_stage"), kMaxRewardStage);
  EXPECT_EQ(reader.metadata().numbers.at("seed"), 0);
  EXPECT_EQ(reader.layout().storage, ImageStorage::kRaw);
  EXPECT_EQ(reader.layout().camera_names, std::vector<std::string>{"top"});
  const std::vector<JointCommand> commands =
      ScriptedJointTrajectory(TaskId::kTransferCube, 0, robot_);
  const std::vector<float> action = reader.ReadJointArray("action");
  ASSERT_EQ(action.size(), static_cast<size_t>(ticks * aloha::kNumJoints));
  for (int64_t t = 0; t < ticks; t += 37) {
    for (int j = 0; j < aloha::kNumJoints; ++j) {
      EXPECT_FLOAT_EQ(action[t * aloha::kNumJoints + j], static_cast<float>(commands[t][j]))
          << "tick " << t << " joint " << j;
    }
  }
  const std::vector<int64_t> utime = reader.ReadTickUtime();
  ASSERT_EQ(utime.size(), static_cast<size_t>(ticks));
  EXPECT_EQ(utime[0], 0);
  EXPECT_EQ(utime[ticks - 1], (ticks - 1) * aloha::kControlPeriodUs);
  EXPECT_EQ(reader.ReadImageUtime("top"), utime) << "each frame rendered at its tick";
}

// One recorder records any number of seeds: each one starts from its own reset, so recording
// a seed again gives the same episode, whatever was recorded in between.
TEST_F(ScriptedRecordingTest, EachSeedIsRecordedFromItsOwnResetAndJpegStorageIsHonoured) {
  ScriptedRecordingConfig config;
  config.task = TaskId::kInsertion;
  config.image_height_px = 24;
  config.image_width_px = 32;
  config.episode_ticks = 20;
  config.storage = ImageStorage::kJpeg;
  ScriptedRecorder dut(config, robot_);
  dut.Record(4, Path("a.hdf5"));
  dut.Record(5, Path("b.hdf5"));
  dut.Record(4, Path("c.hdf5"));
  const EpisodeReader a(Path("a.hdf5")), b(Path("b.hdf5")), c(Path("c.hdf5"));
  EXPECT_EQ(a.metadata().task, "insertion");
  EXPECT_EQ(a.layout().storage, ImageStorage::kJpeg);
  EXPECT_EQ(a.ReadJointArray("qpos"), c.ReadJointArray("qpos"));
  EXPECT_EQ(a.ReadStoredFrame("top", 19), c.ReadStoredFrame("top", 19));
  EXPECT_NE(a.ReadJointArray("qpos"), b.ReadJointArray("qpos")) << "another seed";
  EXPECT_EQ(c.metadata().numbers.at("seed"), 4);
}

TEST_F(ScriptedRecordingTest, AnUnknownCameraIsRefusedWhenTheRecorderIsMade) {
  ScriptedRecordingConfig config;
  config.cameras = {"top", "ceiling"};
  config.image_height_px = 24;
  config.image_width_px = 32;
  try {
    ScriptedRecorder dut(config, robot_);
    FAIL() << "a recorder for a camera the scene lacks";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "the scene has no camera 'ceiling'");
  }
}

}  // namespace
}  // namespace msact::sim
