#include "services/arm_bridge/bridge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/arm_bridge/bridge_fixture.h"

namespace msact::arm_bridge {
namespace {

using aloha::ArmJoint;
using aloha::Side;

TEST_F(DynamixelBridgeTest, CeremoniesGoToTheStartPoseAndParkAtTheSafePoseBeforeTorqueOff) {
  options_.ceremonies = true;
  options_.ceremony_speed_rad_s = 3.0;
  options_.ceremony_min_duration_s = 0.3;
  Start();
  RunTicks(10);  // let the servos settle on the last goal
  const arm_state_t& started = states_.back();
  for (int j : {kLeftWaist, kLeftShoulder, aloha::JointIndex(Side::kRight, ArmJoint::kElbow)}) {
    EXPECT_NEAR(started.position[j], Pose()[j], 0.01) << j;
  }
  EXPECT_NEAR(rig_.EmulatedJoint(ArmRole::kFollower, Side::kLeft, 6),
              rig_.robot.gripper.follower_joint_close_rad, 0.01);  // gripper at rest: closed
  dut_->Stop();
  for (Side side : {Side::kLeft, Side::kRight}) {
    for (int j = 0; j < 6; ++j) {
      EXPECT_NEAR(rig_.EmulatedJoint(ArmRole::kFollower, side, j),
                  rig_.config.follower.safe_pose[j], 0.03)
          << j;
    }
    for (uint8_t id = 1; id <= 9; ++id) {
      EXPECT_FALSE(*rig_.chain(ArmRole::kFollower, side)->TorqueEnabled(id));
    }
  }
}

}  // namespace
}  // namespace msact::arm_bridge
