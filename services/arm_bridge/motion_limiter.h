#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "services/common/robot_spec.h"

namespace msact::arm_bridge {

using JointVector = std::array<double, aloha::kNumJoints>;  ///< [rad; grippers 0..1]

/// Limits of the motion the bridge lets through, per tick of the 50 Hz loop.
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

  const JointVector& last_goal() const { return goal_; }
  /// True when the last goal is `target` clamped into the limits (nothing left to step).
  bool Reached(const JointVector& target) const;
  int64_t limit_clamps() const { return limit_clamps_; }  ///< joints clamped into limits
  int64_t rate_clamps() const { return rate_clamps_; }    ///< joints slowed to the max step
  double max_step(int joint) const;

 private:
  const RobotConfig* robot_;
  MotionLimits limits_;
  JointVector goal_{};
  int64_t limit_clamps_ = 0;
  int64_t rate_clamps_ = 0;
};

/// What a follower does when commands stop.
enum class HoldMode {
  kLastGoal,         ///< keep the last goal written (the arm settles there)
  kCurrentPosition,  ///< freeze where the arm is when the watchdog fires
};
/// "last_goal" / "current_position".
bool ParseHoldMode(const std::string& text, HoldMode* mode);

/// No valid command within `limit_us` -> expired. Starts expired: nothing moves the arm until
/// a first valid command. Pure bookkeeping on the caller's clock.
class CommandWatchdog {
 public:
  explicit CommandWatchdog(int64_t limit_us) : limit_us_(limit_us) {}
  void Feed(int64_t now_utime) {
    fed_ = true;
    last_utime_ = now_utime;
  }
  bool Expired(int64_t now_utime) const { return !fed_ || now_utime - last_utime_ > limit_us_; }
  /// [us] since the last valid command (0 before the first).
  int64_t Age(int64_t now_utime) const { return fed_ ? now_utime - last_utime_ : 0; }
  bool ever_fed() const { return fed_; }
  int64_t limit_us() const { return limit_us_; }

 private:
  int64_t limit_us_;
  bool fed_ = false;
  int64_t last_utime_ = 0;
};

}  // namespace msact::arm_bridge
