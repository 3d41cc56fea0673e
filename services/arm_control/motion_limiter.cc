#include "services/arm_control/motion_limiter.h"

#include <algorithm>
#include <cmath>

namespace msact::arm_control {

MotionLimiter::MotionLimiter(const RobotConfig* robot, const MotionLimits& limits)
    : robot_(robot), limits_(limits) {
  goal_ = robot_->start_pose;
}

double MotionLimiter::Step(const MotionLimits& limits, int joint) {
  return aloha::IsGripper(joint) ? limits.max_step_gripper : limits.max_step_rad;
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
  return Clamp(target, limits_, fraction);
}

JointVector MotionLimiter::LimitSlower(const JointVector& target, const MotionLimits& slower,
                                       double fraction) {
  const MotionLimits limits{std::min(slower.max_step_rad, limits_.max_step_rad),
                            std::min(slower.max_step_gripper, limits_.max_step_gripper)};
  return Clamp(target, limits, fraction);
}

JointVector MotionLimiter::Clamp(const JointVector& target, const MotionLimits& limits,
                                 double fraction) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  for (int j = 0; j < aloha::kNumJoints; ++j) {
    double value = target[j];
    const double clamped = std::clamp(value, robot_->lower_limit[j], robot_->upper_limit[j]);
    if (clamped != value) ++limit_clamps_;
    value = clamped;
    const double step = Step(limits, j) * fraction;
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

}  // namespace msact::arm_control
