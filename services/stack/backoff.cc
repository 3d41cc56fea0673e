#include "services/stack/backoff.h"

#include <algorithm>
#include <stdexcept>

namespace msact::stack {

RestartBackoff::RestartBackoff(const BackoffConfig& config)
    : config_(config), next_delay_ms_(config.initial_ms) {
  if (config.initial_ms <= 0 || config.max_ms < config.initial_ms || config.reset_after_ms < 0) {
    throw std::invalid_argument("restart backoff needs 0 < initial <= max and reset_after >= 0");
  }
}

int64_t RestartBackoff::NextDelayMs(int64_t run_duration_ms) {
  if (run_duration_ms >= config_.reset_after_ms) {
    next_delay_ms_ = config_.initial_ms;
    consecutive_ = 0;
  }
  const int64_t delay = next_delay_ms_;
  next_delay_ms_ = std::min(next_delay_ms_ * 2, config_.max_ms);
  ++consecutive_;
  return delay;
}

}  // namespace msact::stack
