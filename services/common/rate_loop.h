#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "services/common/clock.h"
#include "services/common/percentile.h"

namespace msact {

/// Statistics of a RateLoop since its start (or the last ResetStats()).
struct RateLoopStats {
  int64_t ticks = 0;
  int64_t overruns = 0;           ///< ticks whose work outlasted the period
  int64_t skipped_ticks = 0;      ///< deadlines abandoned after overruns (the loop does not burst)
  double mean_period_us = 0;      ///< [us] mean measured time between tick starts
  double mean_abs_jitter_us = 0;  ///< [us] mean |measured period - nominal period|
  double p99_abs_jitter_us = 0;   ///< [us]
  double max_abs_jitter_us = 0;   ///< [us]
};

/// A fixed-rate loop timer: Wait() returns at every multiple of the period from Start(), and
/// accounts for its own overruns and jitter. When work outlasts a period the missed deadlines
/// are skipped (counted), not executed in a burst, so a control loop never runs faster than its
/// rate to catch up.
///
/// The clock is borrowed and must outlive the loop. Not thread-safe: one loop thread.
class RateLoop {
 public:
  RateLoop(int64_t period_us, Clock* clock);

  /// Begins timing; the first Wait() returns one period later.
  void Start();
  /// Begins timing with the first Wait() returning at `first_deadline_ns` (monotonic), e.g. a
  /// grid instant shared with other loops.
  void StartAt(int64_t first_deadline_ns);
  /// Sleeps until the next deadline, records statistics, and returns the tick index.
  int64_t Wait();
  /// Wait(), spending the time before the deadline in `handle(timeout_ms)` (e.g.
  /// LcmNode::HandleFor) up to a millisecond before it, then sleeping the rest precisely.
  /// `handle` runs at least once, with timeout 0 after an overrun, so that a loop whose work
  /// outlasts its period still takes its input every tick.
  int64_t WaitHandling(const std::function<void(int timeout_ms)>& handle);

  RateLoopStats stats() const;
  void ResetStats();
  int64_t period_us() const { return period_us_; }

 private:
  int64_t period_us_;
  Clock* clock_;
  int64_t next_deadline_ns_ = 0;
  int64_t last_tick_ns_ = -1;
  int64_t tick_ = 0;
  RateLoopStats stats_;
  double period_sum_us_ = 0;
  double jitter_sum_us_ = 0;
  std::vector<float> jitter_window_us_;  // bounded ring of recent jitters for the p99
  size_t jitter_next_ = 0;
};

}  // namespace msact
