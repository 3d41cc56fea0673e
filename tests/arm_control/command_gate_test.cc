#include "services/arm_control/command_gate.h"

#include <gtest/gtest.h>

#include <map>
#include <memory>

namespace msact::arm_control {
namespace {

constexpr int64_t kT0 = 1'700'000'000'000'000;  // [us]
constexpr int64_t kTickUs = aloha::kControlPeriodUs;

class CommandGateTest : public ::testing::Test {
 protected:
  CommandGateTest() { options_.filter.allowed_sources = {"policy"}; }

  CommandGate& Gate() {
    if (!gate_) {
      gate_ = std::make_unique<CommandGate>(options_, &robot_);
      gate_->Arm(robot_.start_pose);
    }
    return *gate_;
  }

  arm_command_t Command(const JointVector& position, int64_t utime) {
    arm_command_t msg{};
    msg.utime = utime;
    msg.seq = seq_++;
    msg.source = "policy";
    msg.num_joints = aloha::kNumJoints;
    msg.position.assign(position.begin(), position.end());
    msg.auth_size = 0;
    return msg;
  }

  // One 50 Hz tick at `now`: the watchdog, then a step toward the target.
  JointVector Tick(int64_t now) {
    Gate().UpdateHold(now, measured_);
    return Gate().Step(Gate().Target());
  }

  RobotConfig robot_ = RobotConfig::OriginalAloha();
  CommandGateOptions options_;
  std::unique_ptr<CommandGate> gate_;
  JointVector measured_ = robot_.start_pose;
  int64_t seq_ = 0;
  const int elbow_ = aloha::JointIndex(aloha::Side::kLeft, aloha::ArmJoint::kElbow);
};

TEST_F(CommandGateTest, HoldsUntilTheFirstValidCommandThenFollowsIt) {
  EXPECT_TRUE(Gate().holding());
  EXPECT_EQ(Gate().StatusDetail(kT0), "waiting for the first valid command");
  EXPECT_EQ(Tick(kT0), robot_.start_pose);  // nothing moves before a command

  JointVector target = robot_.start_pose;
  target[elbow_] += 0.05;  // within the start-up tolerance: no ramp
  ASSERT_FALSE(Gate().Offer(Command(target, kT0), kT0).has_value());
  EXPECT_EQ(Tick(kT0 + 1000)[elbow_], target[elbow_]);
  EXPECT_FALSE(Gate().holding());
  EXPECT_FALSE(Gate().ramping());
  EXPECT_EQ(Gate().StatusDetail(kT0 + 1000), "");
}

TEST_F(CommandGateTest, RejectedCommandsChangeNothing) {
  JointVector target = robot_.start_pose;
  target[elbow_] += 0.05;
  ASSERT_FALSE(Gate().Offer(Command(target, kT0), kT0).has_value());
  Tick(kT0);
  JointVector other = target;
  other[elbow_] -= 0.08;
  arm_command_t foreign = Command(other, kT0 + kTickUs);
  foreign.source = "intruder";
  EXPECT_EQ(Gate().Offer(foreign, kT0 + kTickUs), Rejection::kWrongSource);
  arm_command_t replayed = Command(other, kT0 + kTickUs);
  replayed.seq = 0;
  EXPECT_EQ(Gate().Offer(replayed, kT0 + kTickUs), Rejection::kOutOfOrder);
  EXPECT_EQ(Gate().Offer(Command(other, kT0 - 300'000), kT0 + kTickUs), Rejection::kStale);
  EXPECT_EQ(Gate().Target()[elbow_], target[elbow_]);
  EXPECT_EQ(Tick(kT0 + kTickUs)[elbow_], target[elbow_]);
}

TEST_F(CommandGateTest, WatchdogHoldsTheLastGoalAndResumesOnTheNextCommand) {
  JointVector target = robot_.start_pose;
  target[elbow_] += 0.05;
  ASSERT_FALSE(Gate().Offer(Command(target, kT0), kT0).has_value());
  Tick(kT0);
  // Far, then silence: the goal steps toward it until the watchdog fires, then stays.
  JointVector far = target;
  far[elbow_] += 1.0;
  ASSERT_FALSE(Gate().Offer(Command(far, kT0 + kTickUs), kT0 + kTickUs).has_value());
  const double first_step = Tick(kT0 + kTickUs)[elbow_];
  EXPECT_NEAR(first_step - target[elbow_], options_.limits.max_step_rad, 1e-12);
  const int64_t silent = kT0 + kTickUs + options_.watchdog_us + 1;
  EXPECT_TRUE(Gate().UpdateHold(silent, measured_));
  EXPECT_TRUE(Gate().holding());
  EXPECT_EQ(Gate().holds(), 1);
  EXPECT_EQ(Gate().Step(Gate().Target())[elbow_], first_step) << "a hold keeps the last goal";
  EXPECT_NE(Gate().StatusDetail(silent).find("no valid command for 60 ms"), std::string::npos);
  ASSERT_FALSE(Gate().Offer(Command(far, silent), silent).has_value());
  EXPECT_TRUE(Gate().UpdateHold(silent, measured_));
  EXPECT_FALSE(Gate().holding());
  EXPECT_GT(Gate().Step(Gate().Target())[elbow_], first_step);
}

TEST_F(CommandGateTest, CurrentPositionHoldFreezesWhereTheArmIs) {
  options_.hold_mode = HoldMode::kCurrentPosition;
  JointVector target = robot_.start_pose;
  target[elbow_] += 0.05;
  ASSERT_FALSE(Gate().Offer(Command(target, kT0), kT0).has_value());
  Tick(kT0);
  measured_[elbow_] = target[elbow_] - 0.03;  // the arm lags its goal
  Gate().UpdateHold(kT0 + options_.watchdog_us + 1, measured_);
  ASSERT_TRUE(Gate().holding());
  EXPECT_EQ(Gate().Target()[elbow_], measured_[elbow_]);
}

TEST_F(CommandGateTest, StartupGuardRampsToADistantFirstCommandAndSaysSo) {
  JointVector far = robot_.start_pose;
  far[elbow_] -= 0.5;  // inside the elbow's limits
  ASSERT_FALSE(Gate().Offer(Command(far, kT0), kT0).has_value());
  const double first = Tick(kT0)[elbow_];
  EXPECT_TRUE(Gate().ramping());
  EXPECT_EQ(Gate().startup_ramps(), 1);
  EXPECT_NEAR(robot_.start_pose[elbow_] - first, options_.startup.ramp_step_rad, 1e-12);
  EXPECT_NE(Gate().StatusDetail(kT0).find("ramping to the first command (0.50 rad away)"),
            std::string::npos);
  // It keeps the ramp's speed, fed by commands, until it arrives; then the normal limit.
  int64_t now = kT0;
  int ticks = 1;
  while (Gate().ramping() && ticks < 100) {
    now += kTickUs;
    ASSERT_FALSE(Gate().Offer(Command(far, now), now).has_value());
    Tick(now);
    ++ticks;
  }
  EXPECT_FALSE(Gate().ramping());
  EXPECT_EQ(ticks, 50);  // 0.5 rad at 0.01 rad/tick
  EXPECT_DOUBLE_EQ(Gate().last_goal()[elbow_], far[elbow_]);
  JointVector next = far;
  next[elbow_] += 0.5;
  now += kTickUs;
  ASSERT_FALSE(Gate().Offer(Command(next, now), now).has_value());
  EXPECT_NEAR(Tick(now)[elbow_] - far[elbow_], options_.limits.max_step_rad, 1e-12);
  EXPECT_EQ(Gate().startup_ramps(), 1) << "only the first command after Arm is guarded";
}

TEST_F(CommandGateTest, ArmStartsOverButRemembersTheCommandersSeq) {
  JointVector far = robot_.start_pose;
  far[elbow_] -= 0.5;
  ASSERT_FALSE(Gate().Offer(Command(far, kT0), kT0).has_value());
  for (int i = 0; i < 60; ++i) Tick(kT0 + i * 1000);
  Gate().Arm(robot_.start_pose);  // e.g. a new sim episode
  EXPECT_TRUE(Gate().holding());
  EXPECT_EQ(Gate().Target(), robot_.start_pose);
  arm_command_t replayed = Command(far, kT0 + 2000);
  replayed.seq = 0;
  EXPECT_EQ(Gate().Offer(replayed, kT0 + 2000), Rejection::kOutOfOrder);
  ASSERT_FALSE(Gate().Offer(Command(far, kT0 + 3000), kT0 + 3000).has_value());
  Tick(kT0 + 3000);
  EXPECT_TRUE(Gate().ramping()) << "the first command after Arm is guarded again";
}

TEST_F(CommandGateTest, MetricsNameEveryRejectionAndCountDroppedMalformedOnes) {
  arm_command_t foreign = Command(robot_.start_pose, kT0);
  foreign.source = "intruder";
  Gate().Offer(foreign, kT0);
  Gate().Offer(Command(robot_.start_pose, kT0), kT0);
  std::map<std::string, double> metrics;
  for (const auto& [name, value] : Gate().Metrics(3)) metrics[name] = value;
  EXPECT_EQ(metrics.at("rejected_wrong_source"), 1);
  EXPECT_EQ(metrics.at("rejected_malformed"), 3);
  EXPECT_EQ(metrics.at("commands_accepted"), 1);
  EXPECT_EQ(metrics.at("holding"), 1);
  EXPECT_EQ(metrics.count("rejected_out_of_order"), 1u);
  EXPECT_EQ(metrics.count("startup_ramps"), 1u);
}

TEST(CommandWatchdogTest, StartsExpiredAndExpiresAfterTheLimit) {
  CommandWatchdog dut(200'000);
  EXPECT_TRUE(dut.Expired(0));
  EXPECT_FALSE(dut.ever_fed());
  dut.Feed(1'000'000);
  EXPECT_FALSE(dut.Expired(1'150'000));
  EXPECT_FALSE(dut.Expired(1'200'000));
  EXPECT_TRUE(dut.Expired(1'200'001));
  EXPECT_EQ(dut.Age(1'250'000), 250'000);
}

TEST(HoldModeTest, Parses) {
  HoldMode mode;
  ASSERT_TRUE(ParseHoldMode("current_position", &mode));
  EXPECT_EQ(mode, HoldMode::kCurrentPosition);
  ASSERT_TRUE(ParseHoldMode("last_goal", &mode));
  EXPECT_EQ(mode, HoldMode::kLastGoal);
  EXPECT_FALSE(ParseHoldMode("limp", &mode));
}

TEST(CommandWatchdogTest, ResetStartsExpiredAgain) {
  CommandWatchdog dut(200'000);
  dut.Feed(1'000'000);
  dut.Reset();
  EXPECT_TRUE(dut.Expired(1'000'001));
  EXPECT_FALSE(dut.ever_fed());
}

}  // namespace
}  // namespace msact::arm_control
