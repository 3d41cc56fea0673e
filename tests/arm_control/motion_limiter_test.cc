#include "services/arm_control/motion_limiter.h"

#include <gtest/gtest.h>

namespace msact::arm_control {
namespace {

class MotionLimiterTest : public ::testing::Test {
 protected:
  RobotConfig robot_ = RobotConfig::OriginalAloha();
  MotionLimits limits_;
  MotionLimiter dut_{&robot_, limits_};
};

TEST_F(MotionLimiterTest, ClampsIntoJointLimits) {
  JointVector start = robot_.start_pose;
  dut_.Reset(start);
  JointVector target = start;
  const int shoulder = aloha::JointIndex(aloha::Side::kLeft, aloha::ArmJoint::kShoulder);
  const int gripper = aloha::JointIndex(aloha::Side::kRight, aloha::ArmJoint::kGripper);
  target[shoulder] = 5.0;  // far above its limit
  target[gripper] = 1.05;  // grippers are 0..1
  // Let it step until it settles.
  JointVector goal{};
  for (int i = 0; i < 200; ++i) goal = dut_.Limit(target);
  EXPECT_DOUBLE_EQ(goal[shoulder], robot_.upper_limit[shoulder]);
  EXPECT_DOUBLE_EQ(goal[gripper], 1.0);
  EXPECT_TRUE(dut_.Reached(target));
  EXPECT_GT(dut_.limit_clamps(), 0);
}

TEST_F(MotionLimiterTest, LimitsTheChangePerTickAndScalesWithTime) {
  dut_.Reset(robot_.start_pose);
  JointVector target = robot_.start_pose;
  const int waist = aloha::JointIndex(aloha::Side::kRight, aloha::ArmJoint::kWaist);
  const int gripper = aloha::JointIndex(aloha::Side::kLeft, aloha::ArmJoint::kGripper);
  target[waist] += 1.0;
  target[gripper] = 0.0;  // from 1.0
  JointVector goal = dut_.Limit(target);
  EXPECT_NEAR(goal[waist] - robot_.start_pose[waist], limits_.max_step_rad, 1e-12);
  EXPECT_NEAR(robot_.start_pose[gripper] - goal[gripper], limits_.max_step_gripper, 1e-12);
  EXPECT_FALSE(dut_.Reached(target));
  // Half a tick since the last write: half a step.
  const double before = goal[waist];
  goal = dut_.Limit(target, 0.5);
  EXPECT_NEAR(goal[waist] - before, 0.5 * limits_.max_step_rad, 1e-12);
  EXPECT_GE(dut_.rate_clamps(), 2);
  // Within a step it goes straight there.
  JointVector near = goal;
  near[waist] += 0.01;
  EXPECT_DOUBLE_EQ(dut_.Limit(near)[waist], near[waist]);
}

TEST_F(MotionLimiterTest, ResetArmTouchesOnlyThatArm) {
  dut_.Reset(robot_.start_pose);
  JointVector other = robot_.start_pose;
  for (double& v : other) v += 0.2;
  dut_.ResetArm(aloha::Side::kRight, other);
  const int left = aloha::JointIndex(aloha::Side::kLeft, aloha::ArmJoint::kElbow);
  const int right = aloha::JointIndex(aloha::Side::kRight, aloha::ArmJoint::kElbow);
  EXPECT_DOUBLE_EQ(dut_.last_goal()[left], robot_.start_pose[left]);
  EXPECT_DOUBLE_EQ(dut_.last_goal()[right], robot_.start_pose[right] + 0.2);
}

}  // namespace
}  // namespace msact::arm_control
