#pragma once

#include <cstdint>

namespace msact::stack {

/// How quickly a service that keeps exiting is restarted [ms].
struct BackoffConfig {
  int64_t initial_ms = 500;         ///< delay before the first restart
  int64_t max_ms = 30'000;          ///< the delay doubles up to this
  int64_t reset_after_ms = 30'000;  ///< a run at least this long counts as healthy: start over
};

/// The exponential restart schedule of one service: initial_ms, doubled after every run that
/// ended before reset_after_ms, capped at max_ms; a run that lasted reset_after_ms or longer
/// starts the schedule again, so a service that crashes once a day is back at once while one
/// that crashes at start-up does not spin. Pure arithmetic: the caller measures run lengths.
class RestartBackoff {
 public:
  /// @throws std::invalid_argument unless 0 < initial_ms <= max_ms and reset_after_ms >= 0.
  explicit RestartBackoff(const BackoffConfig& config);

  /// The delay [ms] before starting again a service whose last run lasted `run_duration_ms`;
  /// advances the schedule.
  int64_t NextDelayMs(int64_t run_duration_ms);
  /// Restarts in the current run of quick failures (0 after a healthy run).
  int consecutive_restarts() const { return consecutive_; }

 private:
  BackoffConfig config_;
  int64_t next_delay_ms_;
  int consecutive_ = 0;
};

}  // namespace msact::stack
