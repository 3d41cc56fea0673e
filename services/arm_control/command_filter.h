#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "services/arm_control/command_auth.h"
#include "services/common/robot_spec.h"

namespace msact::arm_control {

/// Why a command was refused. Each reason has its own counter in the heartbeat.
enum class Rejection {
  kWrongSource = 0,  ///< `source` is not the configured commander
  kWrongLength,      ///< not the 14 joints of ALOHA
  /// NaN or Inf in a position. Over LCM the node's validation drops these first, with every
  /// other malformed ALOHA_COMMAND; the bridge's "rejected_malformed" metric counts both.
  kNonFinite,
  kUnauthenticated,  ///< a key is configured and the command carries no MAC
  kBadSignature,     ///< MAC does not match: forged, altered, or signed with another key
  kStale,            ///< utime older than the freshness window
  kFromFuture,       ///< utime ahead of this host's clock by more than allowed
  kOutOfOrder,       ///< seq not above the last accepted one: reordered or replayed
  kCount,
};
/// Heartbeat metric name: "rejected_wrong_source", ..., "rejected_out_of_order".
const char* RejectionMetric(Rejection reason);
std::string DescribeRejection(Rejection reason);

struct CommandFilterOptions {
  /// Commands are accepted only from these `source` values; empty accepts any source.
  std::vector<std::string> allowed_sources = {"policy"};
  /// With a key, only commands carrying a valid HMAC-SHA256 are accepted.
  std::optional<CommandKey> key;
  /// [us] freshness window: a command older than this (by its utime against this host's clock)
  /// is stale. 0 turns the check off (only without a key: replay protection needs it).
  int64_t max_age_us = 250'000;
  /// [us] how far a command's utime may be ahead of this host's clock.
  int64_t max_future_us = 50'000;
  /// [us] after this long without an accepted command, a seq at or below the last one is taken
  /// as the publisher having restarted, provided the command is fresh and newer than the last.
  int64_t restart_after_silence_us = 1'000'000;
};

/// Decides whether an arm_command_t may move the arm: who sent it, whether it is well formed,
/// authentic, fresh and in order. Knows nothing of joint limits or rates (see MotionLimiter) and
/// does not subscribe to anything: the bridge hands it each decoded message.
/// Not thread-safe: call from the loop thread.
class CommandFilter {
 public:
  /// @throws ConfigError for a key without a freshness window.
  explicit CommandFilter(const CommandFilterOptions& options);

  /// Checks `msg` received at `now_utime` [us since epoch]. Returns nullopt when accepted (and
  /// then remembers its seq/utime), else the reason; either way counted.
  std::optional<Rejection> Check(const arm_command_t& msg, int64_t now_utime);

  int64_t accepted() const { return accepted_; }
  int64_t rejected(Rejection reason) const { return rejected_[static_cast<int>(reason)]; }
  int64_t rejected_total() const;
  int64_t publisher_restarts() const { return restarts_; }
  bool authenticating() const { return options_.key.has_value(); }

 private:
  std::optional<Rejection> Evaluate(const arm_command_t& msg, int64_t now_utime);

  CommandFilterOptions options_;
  bool has_last_ = false;
  int64_t last_seq_ = 0;
  int64_t last_utime_ = 0;
  int64_t last_accept_utime_ = 0;
  int64_t accepted_ = 0;
  int64_t restarts_ = 0;
  std::array<int64_t, static_cast<int>(Rejection::kCount)> rejected_{};
};

}  // namespace msact::arm_control
