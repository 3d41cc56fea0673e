#include "services/arm_control/command_gate.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace msact::arm_control {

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

CommandGate::CommandGate(const CommandGateOptions& options, const RobotConfig* robot)
    : options_(options),
      robot_(robot),
      filter_(options.filter),
      limiter_(robot, options.limits),
      watchdog_(options.watchdog_us) {
  Arm(robot->start_pose);
}

void CommandGate::Arm(const JointVector& measured) {
  limiter_.Reset(measured);
  hold_target_ = limiter_.last_goal();
  command_.reset();
  watchdog_.Reset();
  holding_ = true;
  first_pending_ = true;
  ramping_ = false;
}

std::optional<Rejection> CommandGate::Offer(const arm_command_t& msg, int64_t now_utime,
                                            int64_t control_utime) {
  const std::optional<Rejection> rejection = filter_.Check(msg, now_utime);
  if (rejection) return rejection;
  JointVector target{};
  std::copy_n(msg.position.begin(), aloha::kNumJoints, target.begin());
  command_ = target;
  watchdog_.Feed(control_utime);
  return std::nullopt;
}

bool CommandGate::UpdateHold(int64_t now_utime, const JointVector& measured) {
  const bool expired = watchdog_.Expired(now_utime);
  if (expired == holding_) return false;
  holding_ = expired;
  if (holding_) {
    ++holds_;
    if (options_.hold_mode == HoldMode::kCurrentPosition) {
      hold_target_ = measured;
      robot_->ClampToLimits(hold_target_.data());
    } else {
      hold_target_ = limiter_.last_goal();
    }
  }
  return true;
}

JointVector CommandGate::Step(const JointVector& target, double fraction) {
  if (first_pending_ && !holding_) {
    // The first target after Arm: how far is it from where the arm stands?
    first_pending_ = false;
    ramp_distance_rad_ = 0;
    int farthest = 0;
    for (int j = 0; j < aloha::kNumJoints; ++j) {
      if (aloha::IsGripper(j)) continue;
      const double clamped = std::clamp(target[j], robot_->lower_limit[j], robot_->upper_limit[j]);
      const double distance = std::abs(clamped - limiter_.last_goal()[j]);
      if (distance > ramp_distance_rad_) {
        ramp_distance_rad_ = distance;
        farthest = j;
      }
    }
    if (ramp_distance_rad_ > options_.startup.tolerance_rad) {
      ramping_ = true;
      ++startup_ramps_;
      spdlog::warn(
          "the first command is {:.2f} rad from the present pose ({}): ramping there at {:.2f} "
          "rad/s instead of jumping",
          ramp_distance_rad_, aloha::JointNames()[farthest],
          options_.startup.ramp_step_rad * 1e6 / aloha::kControlPeriodUs);
    }
  }
  if (!ramping_) return limiter_.Limit(target, fraction);
  const MotionLimits ramp{options_.startup.ramp_step_rad, options_.startup.ramp_step_gripper};
  const JointVector goal = limiter_.LimitSlower(target, ramp, fraction);
  if (limiter_.Reached(target)) {
    ramping_ = false;
    spdlog::info("reached the first command: following commands at the normal step limit");
  }
  return goal;
}

std::string CommandGate::StatusDetail(int64_t now_utime) const {
  if (holding_) {
    if (!watchdog_.ever_fed()) return "waiting for the first valid command";
    return "no valid command for " + std::to_string(watchdog_.Age(now_utime) / 1000) +
           " ms (watchdog limit " + std::to_string(watchdog_.limit_us() / 1000) + " ms)";
  }
  if (ramping_) {
    char detail[96];
    std::snprintf(detail, sizeof(detail), "start-up: ramping to the first command (%.2f rad away)",
                  ramp_distance_rad_);
    return detail;
  }
  return "";
}

std::vector<std::pair<std::string, double>> CommandGate::Metrics(int64_t dropped_malformed) const {
  std::vector<std::pair<std::string, double>> metrics = {
      {"commands_accepted", static_cast<double>(filter_.accepted())},
      {"publisher_restarts", static_cast<double>(filter_.publisher_restarts())},
      {"clamped_to_limits", static_cast<double>(limiter_.limit_clamps())},
      {"clamped_to_max_step", static_cast<double>(limiter_.rate_clamps())},
      {"holding", holding_ ? 1.0 : 0.0},
      {"watchdog_holds", static_cast<double>(holds_)},
      {"startup_ramps", static_cast<double>(startup_ramps_)},
  };
  for (int r = 0; r < static_cast<int>(Rejection::kCount); ++r) {
    const Rejection reason = static_cast<Rejection>(r);
    int64_t count = filter_.rejected(reason);
    if (reason == Rejection::kNonFinite) count += dropped_malformed;
    metrics.emplace_back(RejectionMetric(reason), static_cast<double>(count));
  }
  return metrics;
}

}  // namespace msact::arm_control
