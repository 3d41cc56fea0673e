#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "services/arm_control/command_filter.h"
#include "services/arm_control/command_watchdog.h"
#include "services/arm_control/motion_limiter.h"
#include "services/common/robot_spec.h"

namespace msact::arm_control {

/// What a follower does when commands stop.
enum class HoldMode {
  kLastGoal,         ///< keep the last goal written (the arm settles there)
  kCurrentPosition,  ///< freeze where the arm is when the watchdog fires
};
/// "last_goal" / "current_position".
bool ParseHoldMode(const std::string& text, HoldMode* mode);

/// How the arm goes to a first command that is far from where it stands (after start-up or a
/// reset): slowly, as the iiwa driver refuses to jump to a distant first command. A policy
/// trained from another start pose, or a commander still sending the pose of a previous
/// session, then sweeps the arm at ramp speed instead of at the step limit.
struct StartupGuard {
  /// [rad] a first command farther than this from the present goal (any arm joint) is ramped.
  double tolerance_rad = 0.1;
  double ramp_step_rad = 0.01;      ///< [rad/tick] 0.5 rad/s at 50 Hz
  double ramp_step_gripper = 0.02;  ///< [normalised/tick]
};

struct CommandGateOptions {
  CommandFilterOptions filter;
  MotionLimits limits;
  /// [us] no valid command this long -> hold. 60 ms (three 50 Hz commands missed) keeps the
  /// first HOLDING state within 80 ms of the last command.
  int64_t watchdog_us = 60'000;
  HoldMode hold_mode = HoldMode::kLastGoal;
  StartupGuard startup;
};

/// The arm side's command contract, applied identically by msact-arm-bridge and msact-sim so
/// that a policy meets the same rules in simulation as on the rig: who may command, whether a
/// command is well formed, authentic, fresh and in order (CommandFilter); joint limits and the
/// per-tick step clamp (MotionLimiter); the start-up guard; and the watchdog that holds when
/// valid commands stop (HOLDING in arm_state_t).
///
/// Positions are in command units (arm joints [rad], grippers normalised 0..1). Times are
/// microseconds on the caller's clock, the clock commanders stamp `utime` with. Pure logic: no
/// I/O, no clock of its own; the caller writes the goals Step() returns. Not thread-safe.
class CommandGate {
 public:
  /// The robot config is borrowed and must outlive the gate. @throws ConfigError as
  /// CommandFilter does.
  CommandGate(const CommandGateOptions& options, const RobotConfig* robot);

  /// Starts over at `measured` after start-up or a reset of the arms: the goal is there, the
  /// gate holds until a first valid command, and that command passes the start-up guard. The
  /// filter keeps the commander's last seq (the commander did not restart).
  void Arm(const JointVector& measured);
  /// Checks a command received at `now_utime`. Accepted (nullopt): it becomes the target and
  /// feeds the watchdog. Rejected: the reason, counted by the filter; nothing else changes.
  std::optional<Rejection> Offer(const arm_command_t& msg, int64_t now_utime) {
    return Offer(msg, now_utime, now_utime);
  }
  /// As above, with the watchdog on the arms' own clock, `control_utime` (the sim's time in
  /// lockstep: waiting for a slow answer is not silence while the world waits too). Freshness
  /// stays on `now_utime`, the clock commanders stamp `utime` with.
  std::optional<Rejection> Offer(const arm_command_t& msg, int64_t now_utime,
                                 int64_t control_utime);
  /// Another valid input (a step of an action chunk) counts as a command now.
  void Feed(int64_t now_utime) { watchdog_.Feed(now_utime); }
  /// Evaluates the watchdog at `now_utime` (the clock Offer fed it on); `measured` is the pose a
  /// kCurrentPosition hold freezes. Returns true when holding started or ended.
  bool UpdateHold(int64_t now_utime, const JointVector& measured);
  /// The goal to write toward `target` (normally Target()): inside the joint limits, at most
  /// `fraction` (0..1] of a tick's step from the previous goal, slower while the start-up
  /// guard ramps. It becomes the new previous goal.
  JointVector Step(const JointVector& target, double fraction = 1.0);
  /// The 7 joints of one arm start over at `measured` (that arm recovered from a fault).
  void ResetArm(aloha::Side side, const JointVector& measured) {
    limiter_.ResetArm(side, measured);
  }

  /// Where the arms should go now: the hold target while holding, else the newest command.
  const JointVector& Target() const { return holding_ || !command_ ? hold_target_ : *command_; }
  /// True when the goal equals `target` clamped into the limits (nothing left to step).
  bool Reached(const JointVector& target) const { return limiter_.Reached(target); }
  bool holding() const { return holding_; }
  bool ramping() const { return ramping_; }
  /// Why the arm is not simply following commands, for arm_state_t.status_detail: the hold,
  /// or the start-up ramp. Empty otherwise.
  std::string StatusDetail(int64_t now_utime) const;
  const JointVector& last_goal() const { return limiter_.last_goal(); }
  int64_t holds() const { return holds_; }  ///< times the watchdog started a hold
  int64_t startup_ramps() const { return startup_ramps_; }
  const CommandFilter& filter() const { return filter_; }
  const MotionLimiter& limiter() const { return limiter_; }
  const CommandWatchdog& watchdog() const { return watchdog_; }
  const CommandGateOptions& options() const { return options_; }

  /// The heartbeat metrics every arm side publishes under the same names: commands_accepted,
  /// rejected_<reason> (`dropped_malformed` more, for commands the LCM node dropped before the
  /// gate saw them), publisher_restarts, clamped_to_limits, clamped_to_max_step, holding,
  /// watchdog_holds, startup_ramps.
  std::vector<std::pair<std::string, double>> Metrics(int64_t dropped_malformed) const;

 private:
  CommandGateOptions options_;
  const RobotConfig* robot_;
  CommandFilter filter_;
  MotionLimiter limiter_;
  CommandWatchdog watchdog_;
  std::optional<JointVector> command_;  // the newest accepted command
  JointVector hold_target_{};
  bool holding_ = true;
  bool first_pending_ = true;  // the start-up guard has yet to see the first command
  bool ramping_ = false;
  double ramp_distance_rad_ = 0;
  int64_t holds_ = 0;
  int64_t startup_ramps_ = 0;
};

}  // namespace msact::arm_control
