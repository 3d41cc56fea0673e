#pragma once
// The warning every arm side logs for a command its CommandGate rejected.

#include <cstdint>

#include "msact/arm_command_t.hpp"
#include "services/arm_control/command_filter.h"
#include "services/common/logging.h"

namespace msact::arm_control {

/// Warns about rejected ALOHA_COMMAND messages (seq, source, reason) at most once per interval,
/// saying how many it left out, so that a commander flooding the bus with bad commands cannot
/// flood the log. msact-arm-bridge and msact-sim use the same one, so an operator reads the
/// same line from either. Not thread-safe: the thread that offers commands to the gate.
class RejectionLog {
 public:
  explicit RejectionLog(int64_t interval_us = 1'000'000) : limiter_(interval_us) {}
  /// `msg`, received at `now_utime` [us], was rejected for `reason`.
  void Report(const arm_command_t& msg, Rejection reason, int64_t now_utime);

 private:
  RateLimitedLog limiter_;
};

}  // namespace msact::arm_control
