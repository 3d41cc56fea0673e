#include "services/arm_bridge/motion_limiter.h"

#include <algorithm>
#include <cmath>

namespace msact::arm_bridge {

MotionLimiter::MotionLimiter(const RobotConfig* robot, const MotionLimits& limits)
    : robot_(robot), limits_(limits) {
  goal_ = robot_->start_pose;
}

double MotionLimiter::max_step(int joint) const {
  return aloha::IsGripper(joint) ? limits_.max_step_gripper : limits_.max_step_rad;
}

void MotionLimiter::Reset(const JointVector& goal) {
  goal_ = goal;
  robot_->ClampToLimits(goal_.data());
}

void MotionLimiter::ResetArm(aloha::Side side, const JointVector& goal) {
  const int first = aloha::JointIndex(side, aloha::ArmJoint::kWaist);
  for (int j = first; j < first + aloha::kJointsPerArm; ++j) {
    goal_[j] = std::clamp(goal[j], robot_->lower_limit[j], robot_->upper_limit[j]);
  }
}

JointVector MotionLimiter::Limit(const JointVector& target, double fraction) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  for (int j = 0; j < aloha::kNumJoints; ++j) {
    double value = target[j];
    const double clamped = std::clamp(value, robot_->lower_limit[j], robot_->upper_limit[j]);
    if (clamped != value) ++limit_clamps_;
    value = clamped;
    const double step = max_step(j) * fraction;
    const double limited = std::clamp(value, goal_[j] - step, goal_[j] + step);
    if (limited != value) ++rate_clamps_;
    goal_[j] = limited;
  }
  return goal_;
}

bool MotionLimiter::Reached(const JointVector& target) const {
  for (int j = 0; j < aloha::kNumJoints; ++j) {
    if (std::clamp(target[j], robot_->lower_limit[j], robot_->upper_limit[j]) != goal_[j])
      return false;
  }
  return true;
}

bool ParseHoldMode(const std::string& text, HoldMode* mode) {
  if (text == "last_goal") {
    *mode = HoldMode::kLastGoal;
  } else if (text == "current_position") {
    *mode = HoldMode::kCurrentPosition;
  } else {
    return false;
  }
  return true;
}

}  // namespace msact::arm_bridge
