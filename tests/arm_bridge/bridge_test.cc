#include "services/arm_bridge/bridge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/arm_bridge/bridge_fixture.h"

namespace msact::arm_bridge {
namespace {

using aloha::ArmJoint;
using aloha::Side;

TEST_F(BridgeTest, FollowsCommandsAndPublishesTheActLayoutAt50Hz) {
  Start();
  RunTicks(3);
  ASSERT_FALSE(states_.empty());
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_HOLDING);
  EXPECT_NE(states_.back().status_detail.find("first valid command"), std::string::npos);

  JointVector target = Pose();
  target[kLeftWaist] += 0.3;
  target[kRightWaist] -= 0.2;
  target[kLeftShoulder] += 0.1;
  RunTicks(75, [&](int) { Send(Command(target)); });
  const arm_state_t& state = states_.back();
  EXPECT_EQ(+state.status, +arm_state_t::STATUS_OK) << state.status_detail;
  ASSERT_EQ(state.num_joints, aloha::kNumJoints);
  EXPECT_EQ(state.joint_names[kLeftWaist], "left_waist");
  EXPECT_EQ(state.joint_names[kLeftGripper], "left_gripper");
  EXPECT_NEAR(state.position[kLeftWaist], target[kLeftWaist], 0.01);
  EXPECT_NEAR(state.position[kRightWaist], target[kRightWaist], 0.01);
  EXPECT_NEAR(state.position[kLeftShoulder], target[kLeftShoulder], 0.01);
  // seq counts ticks; utime is when the servos were read.
  EXPECT_EQ(states_.back().seq - states_.front().seq, static_cast<int64_t>(states_.size()) - 1);
  EXPECT_GT(states_.back().utime, states_.front().utime);
  EXPECT_EQ(dut_->gate().filter().accepted(), 75);
}

TEST_F(BridgeTest, StartupGuardRampsToAFarFirstCommandAndSaysSo) {
  power_up_pose_[aloha::JointIndex(Side::kLeft, ArmJoint::kElbow)] -= 0.8;
  Start();
  const JointVector standing = dut_->last_goal();
  double distance = 0;
  for (int j = 0; j < aloha::kNumJoints; ++j) {
    if (!aloha::IsGripper(j)) distance = std::max(distance, std::abs(Pose()[j] - standing[j]));
  }
  ASSERT_GT(distance, 0.5) << "the test needs a first command far from where the arms stand";
  constexpr int kTicks = 10;
  RunTicks(kTicks, [&](int) { Send(Command(Pose())); });
  double moved = 0;
  for (int j = 0; j < aloha::kNumJoints; ++j) {
    if (!aloha::IsGripper(j)) moved = std::max(moved, std::abs(dut_->last_goal()[j] - standing[j]));
  }
  // At the ramp's 0.01 rad per tick, not the step limit's 0.1.
  EXPECT_LE(moved, kTicks * options_.gate.startup.ramp_step_rad + 1e-9);
  EXPECT_GT(moved, 0.5 * kTicks * options_.gate.startup.ramp_step_rad);
  EXPECT_EQ(dut_->gate().startup_ramps(), 1);
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_OK);
  EXPECT_NE(states_.back().status_detail.find("ramping to the first command"), std::string::npos)
      << states_.back().status_detail;
  dut_->UpdateMetrics();
  EXPECT_EQ(MetricOf(Heartbeat(), "startup_ramps"), 1);
}

TEST_F(BridgeTest, WatchdogHoldsWhenCommandsStopAndResumes) {
  options_.gate.watchdog_us = 100'000;
  Start();
  JointVector target = Pose();
  target[kLeftWaist] += 0.2;
  RunTicks(30, [&](int) { Send(Command(target)); });
  ASSERT_EQ(+states_.back().status, +arm_state_t::STATUS_OK);
  const double goal_before = Goal(Side::kLeft, 0);
  RunTicks(10);  // 200 ms of silence
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_HOLDING);
  EXPECT_NE(states_.back().status_detail.find("watchdog limit 100 ms"), std::string::npos)
      << states_.back().status_detail;
  EXPECT_TRUE(dut_->holding());
  EXPECT_EQ(Goal(Side::kLeft, 0), goal_before);  // held at the last goal
  dut_->UpdateMetrics();
  service_heartbeat_t beat = Heartbeat();
  EXPECT_EQ(MetricOf(beat, "watchdog_holds"), 1);
  EXPECT_EQ(+beat.state, +service_heartbeat_t::STATE_DEGRADED);
  EXPECT_NE(beat.state_detail.find("holding"), std::string::npos);

  target[kLeftWaist] += 0.1;
  RunTicks(20, [&](int) { Send(Command(target)); });
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_OK);
  EXPECT_FALSE(dut_->holding());
  EXPECT_NEAR(states_.back().position[kLeftWaist], target[kLeftWaist], 0.01);
}

// #15.7: at the default setting the arms hold, and ALOHA_STATE and the heartbeat say so, within
TEST_F(BridgeTest, HoldAtCurrentPositionStopsAMoveHalfway) {
  options_.gate.watchdog_us = 60'000;
  options_.gate.hold_mode = arm_control::HoldMode::kCurrentPosition;
  options_.gate.limits.max_step_rad = 0.02;  // 1 rad/s: the move below takes 1.5 s
  Start();
  JointVector target = Pose();
  target[kRightWaist] += 1.5;
  RunTicks(20, [&](int) { Send(Command(target)); });  // 0.4 s of commands
  RunTicks(30);
  const double held = states_.back().position[kRightWaist];
  EXPECT_TRUE(dut_->holding());
  EXPECT_GT(held, Pose()[kRightWaist] + 0.2);
  EXPECT_LT(held, target[kRightWaist] - 0.5);
  RunTicks(10);
  EXPECT_NEAR(states_.back().position[kRightWaist], held, 0.01);
}

TEST_F(BridgeTest, CommandsAreClampedToJointLimitsAndToTheMaxStep) {
  Start();
  JointVector target = Pose();
  target[kLeftShoulder] = 10.0;  // far beyond the shoulder's upper limit
  target[kLeftGripper] = 1.5;
  RunTicks(1, [&](int) { Send(Command(Pose())); });  // the first command: where the arms stand
  const double before = dut_->last_goal()[kLeftShoulder];  // the measured pose at start
  RunTicks(1, [&](int) { Send(Command(target)); });
  EXPECT_NEAR(dut_->last_goal()[kLeftShoulder], before + options_.gate.limits.max_step_rad, 1e-9);
  RunTicks(40, [&](int) { Send(Command(target)); });
  EXPECT_DOUBLE_EQ(dut_->last_goal()[kLeftShoulder], robot_.upper_limit[kLeftShoulder]);
  EXPECT_DOUBLE_EQ(dut_->last_goal()[kLeftGripper], 1.0);
  dut_->UpdateMetrics();
  const service_heartbeat_t beat = Heartbeat();
  EXPECT_GT(MetricOf(beat, "clamped_to_limits"), 0);
  EXPECT_GT(MetricOf(beat, "clamped_to_max_step"), 0);
}

TEST_F(BridgeTest, MalformedStaleReplayedAndForeignCommandsAreRejectedAndCounted) {
  Start();
  RunTicks(2);
  const double goal_before = Goal(Side::kLeft, 0);
  JointVector target = Pose();
  target[kLeftWaist] += 0.5;

  arm_command_t nan = Command(target);
  nan.position[3] = std::numeric_limits<double>::quiet_NaN();
  arm_command_t short_one = Command(target);
  short_one.num_joints = 7;
  short_one.position.resize(7);
  arm_command_t stale = Command(target);
  stale.utime -= 2'000'000;
  arm_command_t future = Command(target);
  future.utime += 2'000'000;
  const arm_command_t foreign = Command(target, "someone_else");
  RunTicks(1, [&](int) {
    Send(nan);
    Send(short_one);
    Send(stale);
    Send(future);
    Send(foreign);
  });
  RunTicks(2);
  EXPECT_EQ(Goal(Side::kLeft, 0), goal_before);           // nothing moved
  EXPECT_EQ(node_.counters(kCommandChannel).invalid, 1);  // NaN: dropped at decode
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kWrongLength), 1);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kStale), 1);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kFromFuture), 1);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kWrongSource), 1);

  const arm_command_t good = Command(target);
  RunTicks(1, [&](int) {
    Send(good);
    Send(good);  // replayed
  });
  EXPECT_EQ(dut_->gate().filter().accepted(), 1);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kOutOfOrder), 1);
  dut_->UpdateMetrics();
  const service_heartbeat_t beat = Heartbeat();
  EXPECT_EQ(MetricOf(beat, "rejected_out_of_order"), 1);
  EXPECT_EQ(MetricOf(beat, "rejected_stale"), 1);
  EXPECT_EQ(MetricOf(beat, "commands_accepted"), 1);
}

TEST_F(BridgeTest, WithAKeyOnlyAuthenticCommandsMoveTheArms) {
  const arm_control::CommandKey key = arm_control::CommandKey::Generate();
  options_.gate.filter.key = key;
  Start();
  RunTicks(2);
  const double goal_before = Goal(Side::kRight, 0);
  JointVector target = Pose();
  target[kRightWaist] += 0.4;

  arm_command_t unsigned_msg = Command(target);
  arm_command_t forged = Command(target);
  arm_control::SignCommand(&forged, arm_control::CommandKey::Generate());
  arm_command_t altered = Command(Pose());
  arm_control::SignCommand(&altered, key);
  altered.position[kRightWaist] += 0.4;  // changed after signing
  arm_command_t stale = Command(target);
  stale.utime -= 1'000'000;
  arm_control::SignCommand(&stale, key);
  RunTicks(1, [&](int) {
    Send(unsigned_msg);
    Send(forged);
    Send(altered);
    Send(stale);
  });
  RunTicks(2);
  EXPECT_EQ(Goal(Side::kRight, 0), goal_before);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kUnauthenticated), 1);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kBadSignature), 2);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kStale), 1);

  arm_command_t genuine = Command(target);
  arm_control::SignCommand(&genuine, key);
  RunTicks(1, [&](int) {
    Send(genuine);
    Send(genuine);  // a replay, byte for byte
  });
  EXPECT_EQ(dut_->gate().filter().accepted(), 1);
  EXPECT_EQ(dut_->gate().filter().rejected(arm_control::Rejection::kOutOfOrder), 1);
  RunTicks(60, [&](int) {  // 0.4 rad away: the start-up guard's ramp takes 40 ticks
    arm_command_t next = Command(target);
    arm_control::SignCommand(&next, key);
    Send(next);
  });
  EXPECT_NEAR(states_.back().position[kRightWaist], target[kRightWaist], 0.01);
}

TEST_F(DynamixelBridgeTest, AServoFaultHoldsThatArmWhileTheOtherKeepsGoing) {
  Start();
  JointVector target = Pose();
  RunTicks(5, [&](int) { Send(Command(target)); });
  rig_.chain(ArmRole::kFollower, Side::kLeft)
      ->LatchHardwareError(9, dxl::hardware_error::kOverload);
  RunTicks(2, [&](int) { Send(Command(target)); });
  const int32_t left_goal = EmulatedGoal(Side::kLeft, 0);
  target[kLeftWaist] += 0.3;
  target[kRightWaist] += 0.3;
  RunTicks(50, [&](int) { Send(Command(target)); });
  const arm_state_t& state = states_.back();
  EXPECT_EQ(+state.status, +arm_state_t::STATUS_FAULT);
  EXPECT_NE(state.status_detail.find("left follower"), std::string::npos) << state.status_detail;
  EXPECT_NE(state.status_detail.find("gripper (ID 9)"), std::string::npos) << state.status_detail;
  EXPECT_NE(state.status_detail.find("overload"), std::string::npos) << state.status_detail;
  EXPECT_EQ(EmulatedGoal(Side::kLeft, 0), left_goal);                   // the left arm holds
  EXPECT_NEAR(state.position[kRightWaist], target[kRightWaist], 0.01);  // the right one moves
  dut_->UpdateMetrics();
  const service_heartbeat_t beat = Heartbeat();
  EXPECT_EQ(+beat.state, +service_heartbeat_t::STATE_DEGRADED);
  EXPECT_EQ(MetricOf(beat, "arms_faulted"), 1);
}

TEST_F(DynamixelBridgeTest, AnUnpluggedArmFaultsAndRecoversWhenItAnswersAgain) {
  Start();
  JointVector target = Pose();
  RunTicks(3, [&](int) { Send(Command(target)); });
  dxl::EmulatedServoChain* left = rig_.chain(ArmRole::kFollower, Side::kLeft);
  for (uint8_t id = 1; id <= 9; ++id) left->Unplug(id);
  RunTicks(5, [&](int) { Send(Command(target)); });
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_FAULT);
  EXPECT_NE(states_.back().status_detail.find("not answering"), std::string::npos);
  for (uint8_t id = 1; id <= 9; ++id) left->Replug(id);
  RunTicks(40, [&](int) { Send(Command(target)); });  // 25 good reads, then recovery
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_OK) << states_.back().status_detail;
  EXPECT_EQ(dut_->stats().recoveries, 1);
  EXPECT_TRUE(*left->TorqueEnabled(2));
}

// Its requests cannot be written any more: the bridge must not go on publishing the last
// positions read as a healthy arm's.
TEST_F(DynamixelBridgeTest, AnArmWhoseAdapterIsPulledOutFaultsAndItsStateSaysSo) {
  Start();
  JointVector target = Pose();
  RunTicks(3, [&](int) { Send(Command(target)); });
  ASSERT_EQ(+states_.back().status, +arm_state_t::STATUS_OK);
  rig_.emulated->UnplugAdapter(ArmRole::kFollower, Side::kLeft);
  RunTicks(5, [&](int) { Send(Command(target)); });
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_FAULT);
  EXPECT_NE(states_.back().status_detail.find("left follower"), std::string::npos)
      << states_.back().status_detail;
  dut_->UpdateMetrics();
  EXPECT_EQ(+Heartbeat().state, +service_heartbeat_t::STATE_DEGRADED);
}

TEST_F(BridgeTest, ExecutesPolicyChunksAgainstItsOwnTicks) {
  options_.accept_chunks = true;
  options_.chunks.temporal_ensemble = false;
  Start();
  RunTicks(2);
  const arm_state_t observation = states_.back();
  action_chunk_t chunk;
  chunk.utime = DefaultClock().NowUtime();
  chunk.seq = 0;
  chunk.observation_utime = observation.utime;
  chunk.observation_seq = observation.seq;
  chunk.step_period_us = aloha::kControlPeriodUs;
  chunk.num_steps = 60;
  chunk.num_joints = aloha::kNumJoints;
  for (int i = 0; i < chunk.num_steps; ++i) {
    JointVector step = Pose();
    step[kLeftWaist] += 0.005 * i;  // 0.25 rad/s ramp
    chunk.actions.emplace_back(step.begin(), step.end());
  }
  action_chunk_t foreign = chunk;
  foreign.observation_seq += 1000;  // answers an observation we never published
  node_.PublishAsIs(kChunkChannel, foreign);
  node_.PublishAsIs(kChunkChannel, chunk);
  RunTicks(40);
  const int64_t ticks_since = states_.back().seq - observation.seq;
  EXPECT_NEAR(states_.back().position[kLeftWaist], Pose()[kLeftWaist] + 0.005 * ticks_since, 0.03);
  EXPECT_EQ(dut_->stats().chunks_accepted, 1);
  EXPECT_EQ(dut_->stats().chunks_rejected, 1);
}

TEST_F(BridgeTest, ChunksAndAKeyDoNotGoTogether) {
  options_.accept_chunks = true;
  options_.gate.filter.key = arm_control::CommandKey::Generate();
  EXPECT_THROW(MakeBridge(), BridgeError);
}

class TeleopTest : public DynamixelBridgeTest {
 protected:
  TeleopTest() : DynamixelBridgeTest(true) { options_.mode = BridgeMode::kTeleop; }
  void MoveLeaderByHand(Side side, int joint, double command_value) {
    const ArmHardwareSpec& spec = rig_.config.leader;
    const ArmCodec codec(ArmRole::kLeader, &spec, &rig_.robot);
    const int32_t ticks = codec.TicksFromJoint(joint, codec.JointFromCommand(joint, command_value));
    rig_.chain(ArmRole::kLeader, side)->MoveByHand(spec.joints[joint].id, ticks);
    if (spec.joints[joint].shadow_id) {
      rig_.chain(ArmRole::kLeader, side)->MoveByHand(*spec.joints[joint].shadow_id, ticks);
    }
  }
};

TEST_F(TeleopTest, LeaderMotionReachesTheFollowerAndLcmWithTheGripperMapping) {
  std::vector<arm_command_t> commands;
  node_.Subscribe<arm_command_t>(
      kCommandChannel, [&](const arm_command_t& m, const ReceiveInfo&) { commands.push_back(m); });
  Start();
  // After start-up the leaders are limp, so a person can move them.
  for (uint8_t id = 1; id <= 9; ++id) {
    EXPECT_FALSE(*rig_.chain(ArmRole::kLeader, Side::kLeft)->TorqueEnabled(id));
  }
  EXPECT_TRUE(*rig_.chain(ArmRole::kFollower, Side::kLeft)->TorqueEnabled(1));
  const double waist = rig_.robot.start_pose[kLeftWaist] + 0.4;
  MoveLeaderByHand(Side::kLeft, 0, waist);
  MoveLeaderByHand(Side::kLeft, 6, 0.5);  // leader gripper half open (normalised joint)
  RunTicks(60);

  ASSERT_FALSE(leader_states_.empty());
  EXPECT_NEAR(leader_states_.back().position[kLeftWaist], waist, 0.01);
  EXPECT_NEAR(leader_states_.back().position[kLeftGripper], 0.5, 0.01);
  ASSERT_FALSE(commands.empty());
  const arm_command_t& action = commands.back();
  EXPECT_EQ(action.source, "teleop");
  EXPECT_EQ(action.num_joints, aloha::kNumJoints);
  EXPECT_NEAR(action.position[kLeftWaist], waist, 0.01);
  EXPECT_NEAR(action.position[kLeftGripper], 0.5, 0.01);  // the recorded action: leader joint
  EXPECT_EQ(action.observation_seq, states_.back().seq);
  // The follower copies the leader: same joint angle, gripper through the normalisation.
  EXPECT_NEAR(states_.back().position[kLeftWaist], waist, 0.02);
  EXPECT_NEAR(rig_.EmulatedJoint(ArmRole::kFollower, Side::kLeft, 6),
              rig_.robot.FollowerJointFromNormalized(0.5), 0.02);
  // What the follower reports for its gripper is its finger position, normalised.
  EXPECT_GT(states_.back().position[kLeftGripper], 0.2);
  EXPECT_LT(states_.back().position[kLeftGripper], 0.8);
}

TEST_F(TeleopTest, WithAKeyTheTeleopCommandsAreSigned) {
  const arm_control::CommandKey key = arm_control::CommandKey::Generate();
  options_.gate.filter.key = key;
  std::vector<arm_command_t> commands;
  node_.Subscribe<arm_command_t>(
      kCommandChannel, [&](const arm_command_t& m, const ReceiveInfo&) { commands.push_back(m); });
  Start();
  RunTicks(5);
  ASSERT_GE(commands.size(), 4u);
  for (const arm_command_t& command : commands) {
    EXPECT_TRUE(arm_control::VerifyCommand(command, key));
    EXPECT_FALSE(arm_control::VerifyCommand(command, arm_control::CommandKey::Generate()));
  }
  EXPECT_GT(commands.back().seq, commands.front().seq);  // increasing, as receivers require
}

class PassiveTest : public DynamixelBridgeTest {
 protected:
  PassiveTest() { options_.mode = BridgeMode::kPassive; }
};

TEST_F(PassiveTest, PublishesStateWithoutTouchingTorqueOrGoals) {
  dxl::EmulatedServoChain* left = rig_.chain(ArmRole::kFollower, Side::kLeft);
  const int32_t goal = *left->GoalPosition(1);
  Start();
  RunTicks(5, [&](int) {
    JointVector target = Pose();
    target[kLeftWaist] += 0.5;
    Send(Command(target));
  });
  EXPECT_EQ(states_.size(), 5u);
  EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_OK);
  EXPECT_NEAR(states_.back().position[kLeftWaist], rig_.config.follower.safe_pose[0], 0.01);
  EXPECT_EQ(*left->GoalPosition(1), goal);
  EXPECT_FALSE(*left->TorqueEnabled(1));
  EXPECT_EQ(dut_->gate().filter().accepted(), 0);  // passive does not even listen
  dut_->Stop();
  EXPECT_FALSE(*left->TorqueEnabled(1));
}

}  // namespace
}  // namespace msact::arm_bridge
