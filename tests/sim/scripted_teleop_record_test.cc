// Records the sim over real LCM the way a lab records the real rig: msact-sim (lockstep),
// msact-sim scripted-teleop (the "operator", starting and stopping the recorder) and
// msact-recorder, each its own process. The episodes must hold exactly the ticks, commands and
// frames that went over the wire.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <map>

#include "services/common/episode_io.h"
#include "services/common/lcm_node.h"
#include "services/sim/scripted_demo.h"
#include "tests/common/test_support.h"

namespace msact::sim {
namespace {

namespace fs = std::filesystem;

using msact::testing::SpawnProcess;
using msact::testing::WaitProcess;

uint64_t Checksum(const uint8_t* data, size_t size) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (size_t i = 0; i < size; ++i) h = (h ^ data[i]) * 1099511628211ull;
  return h;
}

TEST(ScriptedTeleopRecordTest, RecorderRecordsTheSimLikeTheRealRig) {
  constexpr int kEpisodes = 2;
  constexpr int kTicks = 60;
  const std::string url = msact::testing::UniqueUdpmUrl(25000);
  const msact::testing::ScopedTempDir temp("msact_sim_record");
  const fs::path out = temp.path() / "demos";

  // Everything the sim publishes on CAMERA_TOP, by capture time.
  LcmNode node(url, "sim-record-test");
  std::map<int64_t, uint64_t> published_frames;
  node.Subscribe<image_t>(
      "CAMERA_TOP",
      [&](const image_t& m, const ReceiveInfo&) {
        published_frames[m.utime] = Checksum(m.data.data(), m.data.size());
      },
      1000);

  const pid_t sim = SpawnProcess({MSACT_SIM_BINARY, "run", "--lcm-url", url, "--mode", "lockstep",
                                  "--cameras", "top", "--image", "48x64", "--log-level", "warn"});
  const pid_t recorder = SpawnProcess({MSACT_RECORDER_BINARY, "--lcm-url", url, "--log-level",
                                       "warn", "run", "--out", out.string(), "--cameras", "top",
                                       "--image", "48x64", "--sim", "--task", "transfer_cube"});
  ASSERT_GT(sim, 0);
  ASSERT_GT(recorder, 0);
  // Give the recorder a moment to subscribe before the operator starts the first episode.
  const int64_t settle = node.clock().MonotonicNs() + 1'000'000'000;
  while (node.clock().MonotonicNs() < settle) node.HandleFor(20);
  const pid_t teleop = SpawnProcess(
      {MSACT_SIM_BINARY, "scripted-teleop", "--lcm-url", url, "--task", "transfer_cube",
       "--episodes", std::to_string(kEpisodes), "--episode-ticks", std::to_string(kTicks), "--seed",
       "10", "--control-recorder", "--log-level", "warn"});
  ASSERT_GT(teleop, 0);
  // Keep receiving frames while the operator works.
  int teleop_status = -1;
  for (;;) {
    node.HandleFor(10);
    teleop_status = msact::testing::PollProcess(teleop);
    if (teleop_status != -2) break;
  }
  EXPECT_EQ(teleop_status, 0);
  const fs::path last = out / ("episode_" + std::to_string(kEpisodes - 1) + ".hdf5");
  const int64_t deadline = node.clock().MonotonicNs() + 20'000'000'000LL;
  while (!fs::exists(last) && node.clock().MonotonicNs() < deadline) node.HandleFor(50);
  kill(recorder, SIGTERM);
  kill(sim, SIGTERM);
  EXPECT_EQ(WaitProcess(recorder), 0);
  EXPECT_EQ(WaitProcess(sim), 0);

  const RobotConfig robot = RobotConfig::OriginalAloha();
  for (int e = 0; e < kEpisodes; ++e) {
    SCOPED_TRACE("episode " + std::to_string(e));
    const fs::path path = out / ("episode_" + std::to_string(e) + ".hdf5");
    ASSERT_TRUE(fs::exists(path));
    EpisodeReader reader(path.string());
    EXPECT_TRUE(reader.metadata().sim);
    ASSERT_EQ(reader.num_ticks(), kTicks);
    // The actions are exactly the operator's commands, tick by tick.
    const std::vector<JointCommand> commands =
        ScriptedJointTrajectory(TaskId::kTransferCube, 10 + e, robot, kTicks);
    const std::vector<float> action = reader.ReadJointArray("action");
    for (int t = 0; t < kTicks; ++t) {
      for (int j = 0; j < aloha::kNumJoints; ++j) {
        ASSERT_FLOAT_EQ(action[t * aloha::kNumJoints + j], static_cast<float>(commands[t][j]))
            << "tick " << t << " joint " << j;
      }
    }
    // Every recorded frame is one the sim published, byte for byte.
    const std::vector<int64_t> frame_utime = reader.ReadImageUtime("top");
    const std::vector<uint8_t> dropped = reader.ReadFrameDropped("top");
    for (int t = 0; t < kTicks; ++t) {
      EXPECT_EQ(dropped[t], 0) << "tick " << t;
      const std::vector<uint8_t> stored = reader.ReadStoredFrame("top", t);
      const auto it = published_frames.find(frame_utime[t]);
      ASSERT_NE(it, published_frames.end()) << "tick " << t << ": frame never published";
      EXPECT_EQ(Checksum(stored.data(), stored.size()), it->second) << "tick " << t;
    }
  }
}

}  // namespace
}  // namespace msact::sim
