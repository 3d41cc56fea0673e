// msact-sim as its own process in lockstep mode, driven by this test over real udpm: one tick
// per answered command, a missing answer times out and holds, malformed commands are counted
// and ignored.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <limits>
#include <map>

#include "services/common/lcm_node.h"
#include "services/sim/scene_xml.h"
#include "services/sim/sim_service.h"
#include "tests/common/test_support.h"

namespace msact {
namespace {

constexpr int kLockstepTimeoutMs = 400;

class SimServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    url_ = testing::UniqueUdpmUrl(50000, 10000);
    node_ = std::make_unique<LcmNode>(url_, "sim-service-test");
    node_->Subscribe<arm_state_t>("ALOHA_STATE",
                                  [this](const arm_state_t& m, const ReceiveInfo&) { state_ = m; });
    node_->Subscribe<sim_task_status_t>(
        "SIM_TASK_STATUS",
        [this](const sim_task_status_t& m, const ReceiveInfo&) { statuses_.push_back(m); }, 100);
    node_->Subscribe<image_t>("CAMERA_TOP", [this](const image_t& m, const ReceiveInfo&) {
      ++frames_;
      last_frame_size_ = m.size;
    });
    node_->Subscribe<service_heartbeat_t>("SERVICE_HEARTBEAT",
                                          [this](const service_heartbeat_t& m, const ReceiveInfo&) {
                                            if (m.service == "msact-sim") heartbeat_ = m;
                                          });
    sim_pid_ =
        testing::SpawnProcess({MSACT_SIM_BINARY, "run", "--lcm-url", url_, "--mode", "lockstep",
                               "--cameras", "top", "--image", "48x64", "--lockstep-timeout",
                               std::to_string(kLockstepTimeoutMs) + "ms", "--log-level", "warn"});
    ASSERT_GT(sim_pid_, 0);
  }

  void TearDown() override {
    kill(sim_pid_, SIGTERM);
    EXPECT_EQ(testing::WaitProcess(sim_pid_), 0) << "msact-sim did not exit cleanly";
  }

  // Waits for the next SIM_TASK_STATUS; returns it and how long it took [s].
  std::optional<sim_task_status_t> NextStatus(double timeout_s, double* waited_s = nullptr) {
    const int64_t start = node_->clock().MonotonicNs();
    while ((node_->clock().MonotonicNs() - start) / 1e9 < timeout_s) {
      if (!statuses_.empty()) {
        sim_task_status_t s = statuses_.front();
        statuses_.erase(statuses_.begin());
        if (waited_s) *waited_s = (node_->clock().MonotonicNs() - start) / 1e9;
        return s;
      }
      node_->HandleFor(10);
    }
    return std::nullopt;
  }

  void Answer(double waist_rad = 0.0) {
    arm_command_t command;
    command.utime = node_->clock().NowUtime();
    command.source = "policy";
    command.observation_utime = state_.utime;
    command.observation_seq = state_.seq;
    command.num_joints = 14;
    command.position = state_.position;
    command.position[0] = waist_rad;
    command.auth_size = 0;
    node_->Publish("ALOHA_COMMAND", &command);
  }

  std::string url_;
  std::unique_ptr<LcmNode> node_;
  pid_t sim_pid_ = -1;
  arm_state_t state_;
  std::vector<sim_task_status_t> statuses_;
  int frames_ = 0;
  int32_t last_frame_size_ = 0;
  service_heartbeat_t heartbeat_;
};

TEST_F(SimServiceTest, LockstepAdvancesOneTickPerAnswerAndHoldsOnTimeout) {
  auto first = NextStatus(20.0);
  ASSERT_TRUE(first.has_value()) << "msact-sim published nothing";
  statuses_.clear();
  // Answer ten ticks: each answer releases exactly the next tick, well before the timeout.
  int64_t tick = -1;
  for (int i = 0; i < 10; ++i) {
    auto status = NextStatus(5.0);
    ASSERT_TRUE(status.has_value());
    if (tick >= 0) {
      EXPECT_EQ(status->tick, tick + 1);
    }
    tick = status->tick;
    Answer(0.2);
  }
  double waited_s = 0;
  auto answered = NextStatus(5.0, &waited_s);
  ASSERT_TRUE(answered.has_value());
  EXPECT_EQ(answered->tick, tick + 1);
  EXPECT_LT(waited_s, 0.75 * kLockstepTimeoutMs / 1000.0)
      << "an answered tick waited for the timeout";
  EXPECT_EQ(answered->step_mode, 1);
  const int64_t held_before = answered->held_ticks;

  // No answer: the sim waits for the timeout, then holds and advances one tick.
  auto held = NextStatus(5.0, &waited_s);
  ASSERT_TRUE(held.has_value());
  EXPECT_EQ(held->tick, answered->tick + 1);
  EXPECT_EQ(held->held_ticks, held_before + 1);
  EXPECT_GT(waited_s, 0.75 * kLockstepTimeoutMs / 1000.0);
  // One missed tick is no hold yet: the watchdog allows 60 ms of the arms' time, as on the rig.
  EXPECT_EQ(+state_.status, +arm_state_t::STATUS_OK) << state_.status_detail;

  // Malformed commands answering the current tick: counted, ignored (the tick still times out).
  arm_command_t wrong_length;
  wrong_length.utime = node_->clock().NowUtime();
  wrong_length.source = "policy";
  wrong_length.observation_utime = state_.utime;
  wrong_length.observation_seq = state_.seq;
  wrong_length.num_joints = 3;
  wrong_length.position = {0, 0, 0};
  wrong_length.auth_size = 0;
  node_->Publish("ALOHA_COMMAND", &wrong_length);
  arm_command_t not_a_number = wrong_length;
  not_a_number.num_joints = 14;
  not_a_number.position.assign(14, std::numeric_limits<double>::quiet_NaN());
  node_->Publish("ALOHA_COMMAND", &not_a_number);
  const uint8_t garbage[] = {0xde, 0xad, 0xbe, 0xef};
  node_->lcm().publish("ALOHA_COMMAND", garbage, sizeof(garbage));
  auto after_garbage = NextStatus(5.0, &waited_s);
  ASSERT_TRUE(after_garbage.has_value());
  EXPECT_EQ(after_garbage->held_ticks, held_before + 2);
  EXPECT_GT(waited_s, 0.75 * kLockstepTimeoutMs / 1000.0);
  // Three missed ticks are 60 ms of sim time, the limit; after the fourth ALOHA_STATE says HOLDING.
  EXPECT_EQ(+state_.status, +arm_state_t::STATUS_OK) << state_.status_detail;
  auto holding = NextStatus(5.0);
  ASSERT_TRUE(holding.has_value());
  EXPECT_EQ(holding->held_ticks, held_before + 3);
  EXPECT_EQ(+state_.status, +arm_state_t::STATUS_HOLDING);
  EXPECT_NE(state_.status_detail.find("no valid command for 80 ms"), std::string::npos)
      << state_.status_detail;

  // Answered again: the arms move, and ALOHA_STATE no longer says they hold.
  Answer();
  auto resumed = NextStatus(5.0);
  ASSERT_TRUE(resumed.has_value());
  EXPECT_EQ(resumed->held_ticks, held_before + 3);
  EXPECT_EQ(+state_.status, +arm_state_t::STATUS_OK);

  // The heartbeat reports them under the bridge's names (invalid: NaN and garbage; rejected:
  // wrong length).
  const int64_t deadline = node_->clock().MonotonicNs() + 5'000'000'000LL;
  auto metric = [this](const std::string& name) {
    for (int i = 0; i < heartbeat_.num_metrics; ++i) {
      if (heartbeat_.metric_names[i] == name) return heartbeat_.metric_values[i];
    }
    return -1.0;
  };
  while (node_->clock().MonotonicNs() < deadline &&
         (heartbeat_.invalid < 2 || metric("rejected_wrong_length") < 1)) {
    node_->HandleFor(50);
    if (!statuses_.empty()) {
      statuses_.clear();
      Answer();  // keep the sim moving so it keeps heartbeating promptly
    }
  }
  EXPECT_GE(heartbeat_.invalid, 2);
  EXPECT_GE(metric("rejected_wrong_length"), 1);
  EXPECT_GE(metric("rejected_malformed"), 1) << "NaN dropped by the node counts as on the rig";
  EXPECT_GT(frames_, 10);
  EXPECT_EQ(last_frame_size_, 48 * 64 * 3);
}

// #15.11: in realtime mode a tick whose rendering outlasted the 20 ms period went on without
// handling LCM at all, so a loaded host's sim took no commands, resets or heartbeats. In-process
// (memq, one node for both sides): the test plays the slow renderer by sleeping between ticks.
// In process, on memq and a fake clock that never moves: only the stop predicate ends a wait.
TEST(SimServiceInProcessTest, TheStopPredicateEndsAnEpisodeAndCutsALockstepWaitShort) {
  FakeClock clock;
  LcmNode node("memq://", "msact-sim", &clock);
  sim::SimServiceConfig config;
  config.cameras = {};
  config.mode = sim::StepMode::kFast;
  sim::SimService dut(config, RobotConfig::OriginalAloha(), &node, &clock);
  int asked = 0;
  const sim::EpisodeOutcome outcome = dut.RunEpisode(1, 100, [&] { return ++asked > 7; });
  EXPECT_EQ(outcome.ticks, 7);

  // Lockstep with nobody answering: the fake clock never reaches the timeout, so the tick
  // returns only because the predicate asked it to, and holds.
  dut.set_mode(sim::StepMode::kLockstep);
  const int64_t held_before = dut.held_ticks();
  asked = 0;
  const sim::TickReport report = dut.RunTick([&] { return ++asked > 3; });
  EXPECT_FALSE(report.answered);
  EXPECT_EQ(asked, 4);
  EXPECT_EQ(dut.held_ticks(), held_before + 1);
}

// A --scene file holds one task's objects: a SIM_CONTROL reset to the other task is refused
// and counted, and the sim goes on with the scene it has; a reset within the task still works.
TEST(SimServiceInProcessTest, AResetToATaskTheSceneFileCannotHoldIsRefusedAndTheSimGoesOn) {
  testing::ScopedTempDir dir("msact_sim_scene");
  const std::string scene = (dir.path() / "transfer_cube.xml").string();
  std::ofstream(scene) << sim::AlohaSceneXml(sim::TaskId::kTransferCube,
                                             sim::ArmDrive::kJointPosition);
  FakeClock clock;
  LcmNode node("memq://", "msact-sim", &clock);
  std::optional<sim_task_status_t> status;
  node.Subscribe<sim_task_status_t>(
      "SIM_TASK_STATUS", [&](const sim_task_status_t& m, const ReceiveInfo&) { status = m; });
  sim::SimServiceConfig config;
  config.cameras = {};
  config.mode = sim::StepMode::kFast;
  config.scene_file = scene;
  sim::SimService dut(config, RobotConfig::OriginalAloha(), &node, &clock);
  const auto reset = [&](const std::string& task, int64_t seed) {
    sim_control_t control{};
    control.utime = clock.NowUtime();
    control.command = sim_control_t::COMMAND_RESET;
    control.task = task;
    control.seed = seed;
    node.Publish("SIM_CONTROL", &control);
    clock.AdvanceNs(20'000'000);
    dut.RunTick();
    dut.RunTick();
  };
  reset("insertion", 5);
  EXPECT_EQ(dut.ignored_controls(), 1);
  ASSERT_TRUE(status);
  EXPECT_EQ(status->task, "transfer_cube");
  EXPECT_NE(status->episode_seed, 5);
  reset("transfer_cube", 6);
  EXPECT_EQ(dut.ignored_controls(), 1);
  EXPECT_EQ(status->task, "transfer_cube");
  EXPECT_EQ(status->episode_seed, 6);
}

// On a fake clock: each tick takes 30 ms of the 20 ms period (slow rendering, say).
TEST(SimServiceRealtimeTest, TicksThatOverrunStillTakeTheCommandsThatArrived) {
  constexpr int64_t kTickNs = 30'000'000;
  FakeClock clock;
  LcmNode node("memq://", "msact-sim", &clock);
  std::optional<arm_state_t> state;
  node.Subscribe<arm_state_t>("ALOHA_STATE",
                              [&](const arm_state_t& m, const ReceiveInfo&) { state = m; });
  sim::SimServiceConfig config;
  config.cameras = {};
  config.mode = sim::StepMode::kRealtime;
  sim::SimService dut(config, RobotConfig::OriginalAloha(), &node, &clock);
  clock.AdvanceNs(kTickNs);
  dut.RunTick();  // nothing to answer yet: held
  const int64_t held_before = dut.held_ticks();
  int answered = 0;
  constexpr int kTicks = 40;  // 1.2 s: the heartbeat's rate window is 1 s
  for (int t = 0; t < kTicks; ++t) {
    ASSERT_TRUE(state) << "tick " << t;
    arm_command_t command;
    command.utime = clock.NowUtime();
    command.source = "policy";
    command.observation_utime = state->utime;
    command.observation_seq = state->seq;
    command.num_joints = aloha::kNumJoints;
    command.position = state->position;
    command.auth_size = 0;
    node.Publish("ALOHA_COMMAND", &command);
    clock.AdvanceNs(kTickNs);  // the tick overran
    answered += dut.RunTick().answered ? 1 : 0;
  }
  EXPECT_EQ(answered, kTicks);
  EXPECT_EQ(dut.held_ticks(), held_before);
  const service_heartbeat_t beat = node.MakeHeartbeat();
  std::map<std::string, double> metrics;
  for (int i = 0; i < beat.num_metrics; ++i) metrics[beat.metric_names[i]] = beat.metric_values[i];
  // The heartbeat's figures are those of its last 1 s window (33 ticks in).
  EXPECT_GE(metrics["tick_overruns"], 30) << "the heartbeat counts the overruns";
  EXPECT_NEAR(metrics["tick_rate_hz"], 1e9 / kTickNs, 1.0)
      << "and reports the rate achieved, not the nominal 50";
}

}  // namespace
}  // namespace msact
