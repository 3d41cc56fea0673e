#pragma once
// The fixtures of the bridge loop's tests (bridge_test.cc, bridge_ceremonies_test.cc,
// bridge_metrics_test.cc).

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <thread>

#include "services/arm_bridge/bridge.h"
#include "services/arm_bridge/mirror_arm.h"
#include "tests/arm_bridge/emulated_rig_fixture.h"

namespace msact::arm_bridge {

using aloha::ArmJoint;
using aloha::Side;
inline constexpr int kLeftWaist = aloha::JointIndex(Side::kLeft, ArmJoint::kWaist);
inline constexpr int kRightWaist = aloha::JointIndex(Side::kRight, ArmJoint::kWaist);
inline constexpr int kLeftShoulder = aloha::JointIndex(Side::kLeft, ArmJoint::kShoulder);
inline constexpr int kLeftGripper = aloha::JointIndex(Side::kLeft, ArmJoint::kGripper);

inline double MetricOf(const service_heartbeat_t& beat, const std::string& name) {
  for (int i = 0; i < beat.num_metrics; ++i) {
    if (beat.metric_names[i] == name) return beat.metric_values[i];
  }
  ADD_FAILURE() << "no metric " << name;
  return -1;
}

// The bridge's loop with an in-process LCM (memq): the test publishes commands and reads
// ALOHA_STATE on the same node the bridge uses, and drives the 50 Hz ticks itself. Which arms
// and which clock is the subclass's: mirror arms on a fake clock (BridgeTest) or emulated
// Dynamixel chains behind ptys in real time (DynamixelBridgeTest).
class BridgeLoopTest : public ::testing::Test {
 protected:
  explicit BridgeLoopTest(Clock* clock) : node_("memq://", "msact-arm-bridge"), clock_(clock) {
    node_.Subscribe<arm_state_t>(
        kStateChannel, [this](const arm_state_t& m, const ReceiveInfo&) { states_.push_back(m); });
    node_.Subscribe<arm_state_t>(
        kLeaderStateChannel,
        [this](const arm_state_t& m, const ReceiveInfo&) { leader_states_.push_back(m); });
    options_.ceremonies = false;
  }

  virtual std::array<ArmInterface*, 2> Followers() = 0;
  virtual std::array<ArmInterface*, 2> Leaders() = 0;
  /// Until the next 20 ms tick is due.
  virtual void WaitForNextTick(std::chrono::steady_clock::time_point due) = 0;

  void MakeBridge() {
    dut_ = std::make_unique<ArmBridge>(options_, &robot_, Followers(), Leaders(), &node_, clock_);
  }
  void Start() {
    MakeBridge();
    dut_->Start();
  }
  // `n` ticks of 20 ms; `each` runs after every tick's publish (e.g. to send a command).
  void RunTicks(int n, const std::function<void(int)>& each = nullptr) {
    for (int i = 0; i < n; ++i) {
      const auto due = std::chrono::steady_clock::now() + std::chrono::milliseconds(20);
      dut_->Tick();
      dut_->HandleMessages();
      if (each) each(i);
      dut_->HandleMessages();
      WaitForNextTick(due);
    }
  }
  arm_command_t Command(const JointVector& position, const std::string& source = "policy") {
    arm_command_t msg;
    msg.utime = clock_->NowUtime();
    msg.seq = command_seq_++;
    msg.source = source;
    msg.observation_utime = states_.empty() ? 0 : states_.back().utime;
    msg.observation_seq = states_.empty() ? 0 : states_.back().seq;
    msg.num_joints = aloha::kNumJoints;
    msg.position.assign(position.begin(), position.end());
    msg.auth_size = 0;
    return msg;
  }
  void Send(const arm_command_t& msg) { node_.PublishAsIs(kCommandChannel, msg); }
  JointVector Pose() const { return robot_.start_pose; }
  service_heartbeat_t Heartbeat() { return node_.MakeHeartbeat(); }

  RobotConfig robot_ = RobotConfig::OriginalAloha();
  ArmBridgeConfig arm_config_ = ArmBridgeConfig::Aloha();
  LcmNode node_;
  Clock* clock_;
  BridgeOptions options_;
  std::unique_ptr<ArmBridge> dut_;
  std::vector<arm_state_t> states_;
  std::vector<arm_state_t> leader_states_;
  int64_t command_seq_ = 0;
};

// The loop's safety on mirror arms and a fake clock: deterministic, and a second of the loop
// takes milliseconds.
class BridgeTest : public BridgeLoopTest {
 protected:
  BridgeTest() : BridgeLoopTest(&fake_clock_) {}

  std::array<ArmInterface*, 2> Followers() override {
    mirrors_ = std::make_unique<MirrorRig>(&arm_config_, &robot_, /*with_leaders=*/false,
                                           &fake_clock_, power_up_pose_);
    return {Follower(Side::kLeft), Follower(Side::kRight)};
  }
  std::array<ArmInterface*, 2> Leaders() override { return {nullptr, nullptr}; }
  void WaitForNextTick(std::chrono::steady_clock::time_point) override {
    fake_clock_.AdvanceNs(aloha::kControlPeriodUs * 1000);
  }
  MirrorArm* Follower(Side side) const { return mirrors_->arm(ArmRole::kFollower, side); }
  /// The goal last written to joint `joint` of a follower [rad].
  double Goal(Side side, int joint) const { return Follower(side)->goal_rad()[joint]; }

  FakeClock fake_clock_;
  /// Where the mirror arms stand at power-up [command units]: the start pose the tests command,
  /// so that the start-up guard stays out of the way except where a test moves this.
  JointVector power_up_pose_ = robot_.start_pose;
  std::unique_ptr<MirrorRig> mirrors_;
};

// The loop on the Dynamixel path: emulated servo chains behind ptys, in real time (the emulator
// paces the bytes at 1 Mbps), for what only servos show (faults, torque, ceremonies, teleop).
class DynamixelBridgeTest : public BridgeLoopTest {
 protected:
  explicit DynamixelBridgeTest(bool leaders = false)
      : BridgeLoopTest(&DefaultClock()), rig_(leaders) {
    // Without the ceremonies the arms stand where the emulator powers up, ~1 rad from the start
    // pose most tests command: the start-up guard (BridgeTest.StartupGuard...) would ramp there.
    options_.gate.startup.tolerance_rad = 10.0;
  }
  std::array<ArmInterface*, 2> Followers() override {
    return {rig_.arm(ArmRole::kFollower, Side::kLeft), rig_.arm(ArmRole::kFollower, Side::kRight)};
  }
  std::array<ArmInterface*, 2> Leaders() override {
    return {rig_.arm(ArmRole::kLeader, Side::kLeft), rig_.arm(ArmRole::kLeader, Side::kRight)};
  }
  void WaitForNextTick(std::chrono::steady_clock::time_point due) override {
    std::this_thread::sleep_until(due);
  }
  int32_t EmulatedGoal(Side side, int joint) {
    return *rig_.chain(ArmRole::kFollower, side)
                ->GoalPosition(rig_.config.follower.joints[joint].id);
  }

  EmulatedRigFixture rig_;
};

}  // namespace msact::arm_bridge
