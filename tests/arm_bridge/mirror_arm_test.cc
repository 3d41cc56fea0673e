#include "services/arm_bridge/mirror_arm.h"

#include <gtest/gtest.h>

#include <cmath>

namespace msact::arm_bridge {
namespace {

constexpr int64_t kTickNs = 20'000'000;

class MirrorArmTest : public ::testing::Test {
 protected:
  MirrorArm& Arm() {
    if (!arm_) {
      arm_ = std::make_unique<MirrorArm>("left follower", ArmRole::kFollower, &config_.follower,
                                         &robot_, &clock_, power_up_, options_);
    }
    return *arm_;
  }
  void Tick() {
    clock_.AdvanceNs(kTickNs);
    Arm().StartRead();
    Arm().FinishRead();
  }

  RobotConfig robot_ = RobotConfig::OriginalAloha();
  ArmBridgeConfig config_ = ArmBridgeConfig::Aloha();
  FakeClock clock_;
  MirrorArmOptions options_;
  std::array<double, aloha::kJointsPerArm> power_up_ = {0.0, -1.7, 1.55, 0.12, 0.65, 0.0, 0.0};
  std::unique_ptr<MirrorArm> arm_;
};

TEST_F(MirrorArmTest, FollowsItsGoalWithAFirstOrderLagOnlyWhileActive) {
  ASSERT_TRUE(Arm().Configure());
  std::array<double, aloha::kJointsPerArm> goal = {0.5, -1.7, 1.55, 0.12, 0.65, 0.0, 0.5};
  EXPECT_FALSE(Arm().Write(goal)) << "torque off refuses goals";
  ASSERT_TRUE(Arm().Activate());
  Tick();
  EXPECT_DOUBLE_EQ(Arm().state().joint_rad[0], 0.0) << "torque on where it stands: no jump";
  ASSERT_TRUE(Arm().Write(goal));
  Tick();  // 20 ms of a 30 ms lag: 1 - e^(-2/3) of the way
  EXPECT_NEAR(Arm().state().position[0], 0.5 * (1 - std::exp(-20.0 / 30.0)), 1e-9);
  EXPECT_GT(Arm().state().velocity[0], 0);
  for (int i = 0; i < 30; ++i) Tick();
  EXPECT_NEAR(Arm().state().position[0], 0.5, 1e-6);
  // The gripper goal is in command units (normalised joint); the follower reports its normalised
  // finger position, as the real follower does.
  EXPECT_NEAR(Arm().state().joint_rad[6], robot_.FollowerJointFromNormalized(0.5), 1e-6);
  EXPECT_GT(Arm().state().position[6], 0.2);
  EXPECT_LT(Arm().state().position[6], 0.8);
  EXPECT_TRUE(Arm().Deactivate());
  const double parked = Arm().state().joint_rad[0];
  Tick();
  EXPECT_DOUBLE_EQ(Arm().state().joint_rad[0], parked);
}

TEST_F(MirrorArmTest, AnUnpluggedArmFaultsAndRecoversAfterGoodReads) {
  ASSERT_TRUE(Arm().Activate());
  Arm().Unplug();
  for (int i = 0; i < options_.fault_after_missed_reads; ++i) Tick();
  EXPECT_TRUE(Arm().faulted());
  EXPECT_NE(Arm().fault().find("not answering"), std::string::npos);
  EXPECT_FALSE(Arm().hardware_fault());
  EXPECT_FALSE(Arm().Write(power_up_));
  Arm().Replug();
  Tick();
  EXPECT_FALSE(Arm().recoverable()) << "one good read is not enough";
  for (int i = 0; i < options_.recover_after_good_reads; ++i) Tick();
  ASSERT_TRUE(Arm().recoverable());
  ASSERT_TRUE(Arm().Recover());
  EXPECT_FALSE(Arm().faulted());
  EXPECT_TRUE(Arm().Write(power_up_));
}

TEST_F(MirrorArmTest, AHardwareFaultStaysLatchedUntilAReboot) {
  ASSERT_TRUE(Arm().Activate());
  Arm().LatchHardwareFault("gripper reports overload");
  EXPECT_TRUE(Arm().hardware_fault());
  EXPECT_FALSE(Arm().active());
  for (int i = 0; i < 40; ++i) Tick();
  EXPECT_FALSE(Arm().recoverable());
  EXPECT_FALSE(Arm().Recover());
  ASSERT_TRUE(Arm().RebootFaultedServos());
  EXPECT_FALSE(Arm().faulted());
  EXPECT_TRUE(Arm().active());
}

// --bus mirror powers the arms up where a rig's rest, in the safe pose; the loop tests give a
// pose of their own. Leaders exist only for teleop.
TEST_F(MirrorArmTest, AMirrorRigPowersUpInTheSafePoseOrTheGivenOne) {
  const MirrorRig follower_only(&config_, &robot_, /*with_leaders=*/false, &clock_);
  EXPECT_EQ(follower_only.arm(ArmRole::kLeader, aloha::Side::kLeft), nullptr);
  for (aloha::Side side : {aloha::Side::kLeft, aloha::Side::kRight}) {
    MirrorArm* arm = follower_only.arm(ArmRole::kFollower, side);
    ASSERT_NE(arm, nullptr);
    EXPECT_EQ(arm->name(), ArmName(ArmRole::kFollower, side));
    ASSERT_TRUE(arm->FinishRead());
    for (int j = 0; j < aloha::kJointsPerArm; ++j) {
      EXPECT_NEAR(arm->state().joint_rad[j],
                  arm->codec().JointFromCommand(j, config_.follower.safe_pose[j]), 1e-9)
          << j;
    }
  }
  JointVector pose = robot_.start_pose;
  pose[aloha::JointIndex(aloha::Side::kRight, aloha::ArmJoint::kElbow)] += 0.3;
  const MirrorRig teleop(&config_, &robot_, /*with_leaders=*/true, &clock_, pose);
  MirrorArm* leader = teleop.arm(ArmRole::kLeader, aloha::Side::kRight);
  ASSERT_NE(leader, nullptr);
  ASSERT_TRUE(leader->FinishRead());
  const int elbow = static_cast<int>(aloha::ArmJoint::kElbow);
  EXPECT_NEAR(leader->state().joint_rad[elbow],
              leader->codec().JointFromCommand(
                  elbow, pose[aloha::JointIndex(aloha::Side::kRight, aloha::ArmJoint::kElbow)]),
              1e-9);
}

}  // namespace
}  // namespace msact::arm_bridge
