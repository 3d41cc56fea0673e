#include "services/sim/scripted_teleop.h"

#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "msact/recorder_control_t.hpp"
#include "msact/sim_control_t.hpp"
#include "services/common/channels.h"

namespace msact::sim {
namespace {

// The sim side of the stack, played in process on the teleoperator's own memq node: answers a
// reset with the episode's tick 0 (state and task status) and each command with the next tick,
// 20 ms later on the fake clock, and records what it was sent, in order.
class FakeSim {
 public:
  FakeSim(LcmNode* node, FakeClock* clock) : node_(node), clock_(clock) {
    node->Subscribe<sim_control_t>(
        kSimControlChannel, [this](const sim_control_t& m, const ReceiveInfo&) { OnControl(m); });
    node->Subscribe<arm_command_t>(
        kCommandChannel, [this](const arm_command_t& m, const ReceiveInfo&) { OnCommand(m); });
    node->Subscribe<recorder_control_t>(
        kRecorderControlChannel, [this](const recorder_control_t& m, const ReceiveInfo&) {
          recorder.push_back(m);
          events.push_back(m.command == recorder_control_t::COMMAND_START ? "start" : "stop");
        });
  }

  bool answer_resets = true;
  int silent_after_commands = -1;  ///< >= 0: after this many commands the sim goes silent
  std::vector<sim_control_t> resets;
  std::vector<arm_command_t> commands;
  std::vector<arm_state_t> states;  ///< published, in order
  std::vector<recorder_control_t> recorder;
  std::vector<std::string> events;

 private:
  void OnControl(const sim_control_t& control) {
    resets.push_back(control);
    events.push_back("reset " + std::to_string(control.seed));
    if (!answer_resets) {
      clock_->AdvanceNs(1'000'000'000);  // a second passes without an answer
      return;
    }
    seed_ = control.seed;
    tick_ = 0;
    PublishTick();
  }
  void OnCommand(const arm_command_t& command) {
    commands.push_back(command);
    events.push_back("command");
    if (silent_after_commands >= 0 && static_cast<int>(commands.size()) > silent_after_commands) {
      clock_->AdvanceNs(11'000'000'000);  // stalled: no further tick
      return;
    }
    clock_->AdvanceNs(20'000'000);
    ++tick_;
    PublishTick();
  }
  void PublishTick() {
    arm_state_t state{};
    state.utime = clock_->NowUtime();
    state.num_joints = aloha::kNumJoints;
    state.joint_names.assign(aloha::JointNames().begin(), aloha::JointNames().end());
    state.position.assign(aloha::kNumJoints, 0.01 * static_cast<double>(tick_));
    state.velocity.assign(aloha::kNumJoints, 0);
    state.effort.assign(aloha::kNumJoints, 0);
    state.status = arm_state_t::STATUS_OK;
    node_->Publish(kStateChannel, &state);
    states.push_back(state);
    sim_task_status_t status{};
    status.utime = state.utime;
    status.task = "any";
    status.episode_seed = seed_;
    status.tick = tick_;
    status.step_mode = sim_control_t::STEP_MODE_LOCKSTEP;
    node_->Publish(kSimTaskStatusChannel, &status);
  }

  LcmNode* node_;
  FakeClock* clock_;
  int64_t seed_ = -1;
  int64_t tick_ = 0;
};

class ScriptedTeleopTest : public ::testing::Test {
 protected:
  ScriptedTeleopConfig Config(TaskId task, uint64_t first_seed, int episodes, int ticks) {
    ScriptedTeleopConfig config;
    config.task = task;
    config.first_seed = first_seed;
    config.episodes = episodes;
    config.episode_ticks = ticks;
    return config;
  }

  FakeClock clock_;
  LcmNode node_{"memq://", "msact-sim-scripted-teleop", &clock_};
  FakeSim sim_{&node_, &clock_};
  const RobotConfig robot_ = RobotConfig::OriginalAloha();
};

// For each episode: a reset to its seed, then every tick answered with the scripted joint
// command of that tick, naming the observation it answers, as a teleoperator's leader arms do.
TEST_F(ScriptedTeleopTest, AnswersEveryTickOfEachEpisodeWithTheScriptedCommand) {
  constexpr int kTicks = 6;
  ScriptedTeleop dut(Config(TaskId::kTransferCube, 3, 2, kTicks), robot_, &node_);
  EXPECT_EQ(dut.Run(nullptr), 0);
  ASSERT_EQ(sim_.resets.size(), 2u);
  for (int e = 0; e < 2; ++e) {
    EXPECT_EQ(sim_.resets[e].command, +sim_control_t::COMMAND_RESET);
    EXPECT_EQ(sim_.resets[e].seed, 3 + e);
    EXPECT_EQ(sim_.resets[e].task, "transfer_cube");
  }
  ASSERT_EQ(sim_.commands.size(), 2u * kTicks);
  for (int e = 0; e < 2; ++e) {
    const std::vector<JointCommand> script =
        ScriptedJointTrajectory(TaskId::kTransferCube, 3 + e, robot_, kTicks);
    for (int t = 0; t < kTicks; ++t) {
      const arm_command_t& command = sim_.commands[e * kTicks + t];
      EXPECT_EQ(command.source, "teleop");
      ASSERT_EQ(command.num_joints, aloha::kNumJoints);
      EXPECT_EQ(command.position, std::vector<double>(script[t].begin(), script[t].end()))
          << "episode " << e << " tick " << t;
      // The state published just before this command (each tick publishes one; the final
      // tick of an episode is answered by the next reset's).
      const arm_state_t& observed = sim_.states[e * (kTicks + 1) + t];
      EXPECT_EQ(command.observation_utime, observed.utime) << "episode " << e << " tick " << t;
      EXPECT_EQ(command.observation_seq, observed.seq);
    }
  }
  EXPECT_TRUE(sim_.recorder.empty()) << "the recorder is left alone";
}

// With control_recorder each episode is recorded: START (for exactly the episode's ticks),
// then a second reset so the recording begins at tick 0.
TEST_F(ScriptedTeleopTest, WithRecorderControlEachEpisodeIsStartedThenResetAgain) {
  ScriptedTeleopConfig config = Config(TaskId::kInsertion, 7, 1, 4);
  config.control_recorder = true;
  ScriptedTeleop dut(config, robot_, &node_);
  EXPECT_EQ(dut.Run(nullptr), 0);
  EXPECT_EQ(sim_.events, (std::vector<std::string>{"reset 7", "start", "reset 7", "command",
                                                   "command", "command", "command"}));
  ASSERT_EQ(sim_.recorder.size(), 1u);
  const recorder_control_t& start = sim_.recorder[0];
  EXPECT_EQ(start.command, +recorder_control_t::COMMAND_START);
  EXPECT_EQ(start.task, "insertion");
  EXPECT_EQ(start.episode_index, -1) << "the recorder's next free index";
  EXPECT_DOUBLE_EQ(start.duration_s, 4 * 0.02);
}

TEST_F(ScriptedTeleopTest, StoppingMidEpisodeStopsTheRecorderAndFails) {
  ScriptedTeleopConfig config = Config(TaskId::kTransferCube, 0, 3, 50);
  config.control_recorder = true;
  ScriptedTeleop dut(config, robot_, &node_);
  EXPECT_EQ(dut.Run([&] { return sim_.commands.size() >= 3; }), 1);
  node_.Drain();  // deliver what it published last
  EXPECT_EQ(sim_.commands.size(), 3u);
  ASSERT_EQ(sim_.recorder.size(), 2u);
  EXPECT_EQ(sim_.recorder.back().command, +recorder_control_t::COMMAND_STOP);
}

// A sim that does not confirm the reset is asked again every second, for 10 s, then given up.
TEST_F(ScriptedTeleopTest, ASimThatNeverConfirmsTheResetIsGivenUpAfterTenSeconds) {
  sim_.answer_resets = false;
  ScriptedTeleop dut(Config(TaskId::kTransferCube, 0, 2, 10), robot_, &node_);
  EXPECT_EQ(dut.Run(nullptr), 1);
  EXPECT_EQ(sim_.resets.size(), 10u);
  EXPECT_TRUE(sim_.commands.empty());
}

TEST_F(ScriptedTeleopTest, ASimThatStopsTickingMidEpisodeEndsTheRunWithAFailure) {
  sim_.silent_after_commands = 2;
  ScriptedTeleop dut(Config(TaskId::kTransferCube, 0, 2, 10), robot_, &node_);
  EXPECT_EQ(dut.Run(nullptr), 1);
  EXPECT_EQ(sim_.commands.size(), 3u);
  EXPECT_EQ(sim_.resets.size(), 1u) << "the second episode never starts";
}

}  // namespace
}  // namespace msact::sim
