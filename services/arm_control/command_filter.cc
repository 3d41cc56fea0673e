#include "services/arm_control/command_filter.h"

#include <algorithm>
#include <cmath>

namespace msact::arm_control {

const char* RejectionMetric(Rejection reason) {
  switch (reason) {
    case Rejection::kWrongSource:
      return "rejected_wrong_source";
    case Rejection::kWrongLength:
      return "rejected_wrong_length";
    case Rejection::kNonFinite:
      return "rejected_malformed";
    case Rejection::kUnauthenticated:
      return "rejected_unauthenticated";
    case Rejection::kBadSignature:
      return "rejected_bad_signature";
    case Rejection::kStale:
      return "rejected_stale";
    case Rejection::kFromFuture:
      return "rejected_from_future";
    case Rejection::kOutOfOrder:
      return "rejected_out_of_order";
    case Rejection::kCount:
      break;
  }
  return "rejected_unknown";
}

std::string DescribeRejection(Rejection reason) {
  switch (reason) {
    case Rejection::kWrongSource:
      return "source is not an allowed commander";
    case Rejection::kWrongLength:
      return "not " + std::to_string(aloha::kNumJoints) + " joints";
    case Rejection::kNonFinite:
      return "a position is NaN or Inf";
    case Rejection::kUnauthenticated:
      return "no HMAC although authentication is on";
    case Rejection::kBadSignature:
      return "HMAC does not match (forged or altered)";
    case Rejection::kStale:
      return "too old";
    case Rejection::kFromFuture:
      return "utime is in the future";
    case Rejection::kOutOfOrder:
      return "seq not increasing (reordered or replayed)";
    case Rejection::kCount:
      break;
  }
  return "unknown";
}

CommandFilter::CommandFilter(const CommandFilterOptions& options) : options_(options) {
  if (options_.key && options_.max_age_us <= 0) {
    throw ConfigError(
        "command authentication needs a freshness window (max age > 0), or "
        "recorded commands could be replayed");
  }
}

int64_t CommandFilter::rejected_total() const {
  int64_t total = 0;
  for (int64_t n : rejected_) total += n;
  return total;
}

std::optional<Rejection> CommandFilter::Check(const arm_command_t& msg, int64_t now_utime) {
  const std::optional<Rejection> reason = Evaluate(msg, now_utime);
  if (reason) {
    ++rejected_[static_cast<int>(*reason)];
    return reason;
  }
  ++accepted_;
  has_last_ = true;
  last_seq_ = msg.seq;
  last_utime_ = msg.utime;
  last_accept_utime_ = now_utime;
  return std::nullopt;
}

std::optional<Rejection> CommandFilter::Evaluate(const arm_command_t& msg, int64_t now_utime) {
  const auto& sources = options_.allowed_sources;
  if (!sources.empty() && std::find(sources.begin(), sources.end(), msg.source) == sources.end()) {
    return Rejection::kWrongSource;
  }
  if (msg.num_joints != aloha::kNumJoints ||
      msg.position.size() != static_cast<size_t>(aloha::kNumJoints)) {
    return Rejection::kWrongLength;
  }
  for (double p : msg.position) {
    if (!std::isfinite(p)) return Rejection::kNonFinite;
  }
  // The MAC first: seq and utime mean nothing until they are known to be authentic.
  if (options_.key) {
    if (msg.auth_size == 0) return Rejection::kUnauthenticated;
    if (!VerifyCommand(msg, *options_.key)) return Rejection::kBadSignature;
  }
  if (options_.max_age_us > 0 && now_utime - msg.utime > options_.max_age_us) {
    return Rejection::kStale;
  }
  if (msg.utime - now_utime > options_.max_future_us) return Rejection::kFromFuture;
  if (has_last_ && msg.seq <= last_seq_) {
    const bool silent_long_enough =
        now_utime - last_accept_utime_ >= options_.restart_after_silence_us;
    if (!(silent_long_enough && msg.utime > last_utime_)) return Rejection::kOutOfOrder;
    ++restarts_;
  }
  return std::nullopt;
}

}  // namespace msact::arm_control
