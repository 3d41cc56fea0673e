#include "services/arm_bridge/dynamixel_arm.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include "tests/arm_bridge/emulated_rig_fixture.h"

namespace msact::arm_bridge {
namespace {

constexpr int kGripper = static_cast<int>(aloha::ArmJoint::kGripper);
using dxl::OperatingMode;

// The arm's present pose in command units (gripper as a normalised joint).
std::array<double, 7> CommandOf(DynamixelArm& arm) {
  arm.Read();
  std::array<double, 7> command = arm.state().joint_rad;
  command[kGripper] = arm.codec().CommandFromJoint(kGripper, command[kGripper]);
  return command;
}

class DynamixelArmTest : public ::testing::Test {
 protected:
  DynamixelArmTest() : rig_(false, Options()) {}
  static ArmOptions Options() {
    ArmOptions options;
    options.recover_after_good_reads = 3;
    return options;
  }
  DynamixelArm& dut() { return *rig_.arm(ArmRole::kFollower, aloha::Side::kLeft); }
  dxl::EmulatedServoChain& chain() { return *rig_.chain(ArmRole::kFollower, aloha::Side::kLeft); }
  // Reads for `ms` milliseconds at 50 Hz, as the bridge would.
  void ReadFor(int ms) {
    for (int t = 0; t < ms; t += 20) {
      dut().Read();
      usleep(20'000);
    }
  }

  EmulatedRigFixture rig_;
};

TEST_F(DynamixelArmTest, ConfigureSetsModesAndTheGripperCurrentLimit) {
  ASSERT_TRUE(dut().Configure()) << dut().last_error();
  EXPECT_TRUE(dut().warnings().empty());
  for (uint8_t id : {1, 2, 3, 4, 5, 6, 7, 8})
    EXPECT_EQ(*chain().Mode(id), OperatingMode::kPosition);
  EXPECT_EQ(*chain().Mode(9), OperatingMode::kCurrentBasedPosition);
  EXPECT_EQ(*chain().CurrentLimit(9), 300);  // 807 mA / 2.69 mA
  EXPECT_EQ(dut().servo_ids(), (std::vector<uint8_t>{1, 2, 4, 6, 7, 8, 9, 3, 5}));
}

TEST_F(DynamixelArmTest, TorqueOnHoldsThePresentPoseWithoutAJump) {
  ASSERT_TRUE(dut().Configure());
  const int32_t before = *chain().PresentPosition(2);
  ASSERT_TRUE(dut().Activate()) << dut().last_error();
  for (uint8_t id = 1; id <= 9; ++id) EXPECT_TRUE(*chain().TorqueEnabled(id)) << int(id);
  EXPECT_EQ(*chain().GoalPosition(2), before);
  EXPECT_EQ(*chain().GoalPosition(3), *chain().PresentPosition(3));
  ReadFor(200);
  EXPECT_NEAR(*chain().PresentPosition(2), before, 1);
}

TEST_F(DynamixelArmTest, ReadsAllSevenJointsInLcmUnits) {
  ASSERT_TRUE(dut().Configure());
  ASSERT_TRUE(dut().Read());
  const ArmState& state = dut().state();
  ASSERT_TRUE(state.valid);
  for (int j = 0; j < kGripper; ++j) {
    EXPECT_NEAR(state.position[j], rig_.config.follower.safe_pose[j], 2e-3) << j;
  }
  // Safe-pose gripper command 0 = closed joint; its observed finger position is ~0 as well.
  EXPECT_NEAR(state.joint_rad[kGripper], rig_.robot.gripper.follower_joint_close_rad, 2e-3);
  EXPECT_NEAR(state.position[kGripper], 0.0, 0.02);
}

TEST_F(DynamixelArmTest, GoalsMoveJointsShadowsAndTheGripper) {
  ASSERT_TRUE(dut().Configure());
  ASSERT_TRUE(dut().Activate());
  std::array<double, 7> goal = {0.3, -0.5, 0.9, 0.1, -0.2, 0.4, 1.0};
  ASSERT_TRUE(dut().Write(goal));
  ReadFor(1500);
  const ArmState& state = dut().state();
  for (int j = 0; j < kGripper; ++j) EXPECT_NEAR(state.position[j], goal[j], 3e-3) << j;
  // The shadows followed their primaries through the Secondary ID.
  EXPECT_NEAR(*chain().PresentPosition(3), *chain().PresentPosition(2), 2);
  EXPECT_NEAR(*chain().PresentPosition(5), *chain().PresentPosition(4), 2);
  EXPECT_NEAR(state.joint_rad[kGripper], rig_.robot.gripper.follower_joint_open_rad, 3e-3);
  EXPECT_NEAR(state.position[kGripper], 1.0, 0.02);  // finger fully open
  EXPECT_FALSE(dut().faulted());
}

TEST_F(DynamixelArmTest, AGripperOverloadFaultsTheArmInWords) {
  ASSERT_TRUE(dut().Configure());
  ASSERT_TRUE(dut().Activate());
  chain().LatchHardwareError(9, dxl::hardware_error::kOverload);
  dut().Read();
  ASSERT_TRUE(dut().faulted());
  EXPECT_TRUE(dut().hardware_fault());
  EXPECT_NE(dut().fault().find("gripper (ID 9)"), std::string::npos) << dut().fault();
  EXPECT_NE(dut().fault().find("overload"), std::string::npos) << dut().fault();
  EXPECT_FALSE(dut().Write({0, 0, 0, 0, 0, 0, 0.5}));  // holds: no more goals
  EXPECT_FALSE(dut().recoverable());
  ASSERT_TRUE(dut().RebootFaultedServos()) << dut().last_error();
  EXPECT_FALSE(dut().faulted());
  EXPECT_TRUE(*chain().TorqueEnabled(9));
}

TEST_F(DynamixelArmTest, AnUnpluggedShadowFaultsAfterMissedReadsAndRecoversWhenBack) {
  ASSERT_TRUE(dut().Configure());
  ASSERT_TRUE(dut().Activate());
  chain().Unplug(3);
  EXPECT_FALSE(dut().Read());
  EXPECT_FALSE(dut().faulted());  // one missed read is not a fault yet
  dut().Read();
  dut().Read();
  ASSERT_TRUE(dut().faulted());
  EXPECT_FALSE(dut().hardware_fault());
  EXPECT_NE(dut().fault().find("shoulder shadow (ID 3)"), std::string::npos) << dut().fault();
  chain().Replug(3);  // powers up with torque off
  EXPECT_FALSE(*chain().TorqueEnabled(3));
  ReadFor(100);
  ASSERT_TRUE(dut().recoverable());
  ASSERT_TRUE(dut().Recover()) << dut().last_error();
  EXPECT_FALSE(dut().faulted());
  EXPECT_TRUE(*chain().TorqueEnabled(3));
}

// A USB adapter pulled out: the request cannot even be written. Each read is a missed one, the
// arm faults as for silent servos, and its state keeps the time of the last read that came
// back, so that nobody takes the last positions for current ones.
TEST_F(DynamixelArmTest, AnUnpluggedAdapterFaultsTheArmAndItsStateStaysAsLastRead) {
  ASSERT_TRUE(dut().Configure());
  ASSERT_TRUE(dut().Activate());
  ASSERT_TRUE(dut().Read());
  const int64_t last_read_utime = dut().state().utime;
  rig_.emulated->UnplugAdapter(ArmRole::kFollower, aloha::Side::kLeft);
  for (int i = 0; i < Options().fault_after_missed_reads; ++i) {
    usleep(1000);
    EXPECT_FALSE(dut().Read());
  }
  ASSERT_TRUE(dut().faulted());
  EXPECT_NE(dut().fault().find("not answering"), std::string::npos) << dut().fault();
  EXPECT_EQ(dut().state().utime, last_read_utime);
  EXPECT_GE(dut().bus_counters().port_errors, 1);
}

TEST_F(DynamixelArmTest, ASingleLostReplyIsRetriedWithoutAFault) {
  ASSERT_TRUE(dut().Configure());
  chain().DropReplies(7, 1);
  chain().CorruptReplies(8, 1);
  EXPECT_TRUE(dut().Read());
  EXPECT_FALSE(dut().faulted());
  EXPECT_GE(dut().bus_counters().retries, 1);
}

TEST_F(DynamixelArmTest, AMissingServoStopsConfigureWithItsName) {
  chain().Unplug(6);
  EXPECT_FALSE(dut().Configure());
  EXPECT_NE(dut().last_error().find("forearm_roll (ID 6)"), std::string::npos)
      << dut().last_error();
}

TEST_F(DynamixelArmTest, AShadowThatDisagreesIsAFault) {
  ASSERT_TRUE(dut().Configure());
  ASSERT_TRUE(dut().Activate());
  chain().SetObstacle(5, *chain().PresentPosition(5));  // the elbow shadow is stuck
  std::array<double, 7> goal = CommandOf(dut());
  goal[2] += 0.6;  // ~390 ticks
  dut().Write(goal);
  ReadFor(600);
  ASSERT_TRUE(dut().faulted());
  EXPECT_NE(dut().fault().find("elbow shadow (ID 5)"), std::string::npos) << dut().fault();
}

}  // namespace
}  // namespace msact::arm_bridge
