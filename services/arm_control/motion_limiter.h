#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "services/common/robot_spec.h"

namespace msact::arm_control {

/// Limits of the motion the arm side lets through, per tick of the 50 Hz loop.
struct MotionLimits {
  double max_step_rad = 0.1;      ///< [rad/tick] arm joints: 0.1 rad at 50 Hz = 5 rad/s
  double max_step_gripper = 0.2;  ///< [normalised/tick] grippers
};

/// Turns a target 14-vector into the goal actually written: clamped into the robot's joint
/// limits, then to at most a step per tick from the previous goal, so that no command — a
/// policy's wild output, a stale pose after a pause — can make a joint jump. Counts each kind
/// of clamp. Not thread-safe.
class MotionLimiter {
 public:
  /// The robot config is borrowed and must outlive the limiter.
  MotionLimiter(const RobotConfig* robot, const MotionLimits& limits);

  /// Starts from `goal` (clamped into the limits), e.g. the measured pose at torque-on.
  void Reset(const JointVector& goal);
  /// Resets the 7 joints of one arm only (after it recovered from a fault).
  void ResetArm(aloha::Side side, const JointVector& goal);
  /// The goal toward `target`; becomes the new baseline. `fraction` (0..1] of a tick's step is
  /// allowed: writes closer together than a tick move proportionally less.
  JointVector Limit(const JointVector& target, double fraction = 1.0);
  /// As Limit, with steps no larger than `slower`'s (the start-up guard's ramp).
  JointVector LimitSlower(const JointVector& target, const MotionLimits& slower, double fraction);

  const JointVector& last_goal() const { return goal_; }
  /// True when the last goal is `target` clamped into the limits (nothing left to step).
  bool Reached(const JointVector& target) const;
  int64_t limit_clamps() const { return limit_clamps_; }  ///< joints clamped into limits
  int64_t rate_clamps() const { return rate_clamps_; }    ///< joints slowed to the max step
  double max_step(int joint) const { return Step(limits_, joint); }

 private:
  static double Step(const MotionLimits& limits, int joint);
  JointVector Clamp(const JointVector& target, const MotionLimits& limits, double fraction);

  const RobotConfig* robot_;
  MotionLimits limits_;
  JointVector goal_{};
  int64_t limit_clamps_ = 0;
  int64_t rate_clamps_ = 0;
};

}  // namespace msact::arm_control
