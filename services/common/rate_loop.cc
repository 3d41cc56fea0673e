#include "services/common/rate_loop.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace msact {
namespace {
constexpr size_t kJitterWindow = 4096;
}

RateLoop::RateLoop(int64_t period_us, Clock* clock) : period_us_(period_us), clock_(clock) {
  if (period_us <= 0) throw std::invalid_argument("RateLoop: period_us must be positive");
  if (clock == nullptr) throw std::invalid_argument("RateLoop: clock must not be null");
}

void RateLoop::Start() { StartAt(clock_->MonotonicNs() + period_us_ * 1000); }

void RateLoop::StartAt(int64_t first_deadline_ns) {
  next_deadline_ns_ = first_deadline_ns;
  last_tick_ns_ = -1;
  tick_ = 0;
}

int64_t RateLoop::Wait() {
  const int64_t period_ns = period_us_ * 1000;
  const int64_t now_ns = clock_->MonotonicNs();
  if (now_ns > next_deadline_ns_) {
    // The work since the last tick outlasted its period: skip the deadlines already missed.
    ++stats_.overruns;
    const int64_t missed = (now_ns - next_deadline_ns_) / period_ns;
    stats_.skipped_ticks += missed;
    next_deadline_ns_ += missed * period_ns;
    tick_ += missed;
  } else {
    clock_->SleepUntilNs(next_deadline_ns_);
  }
  const int64_t tick_ns = clock_->MonotonicNs();
  if (last_tick_ns_ >= 0) {
    const double period = (tick_ns - last_tick_ns_) / 1000.0;
    const double jitter = std::abs(period - period_us_);
    period_sum_us_ += period;
    jitter_sum_us_ += jitter;
    stats_.max_abs_jitter_us = std::max(stats_.max_abs_jitter_us, jitter);
    if (jitter_window_us_.size() < kJitterWindow) {
      jitter_window_us_.push_back(static_cast<float>(jitter));
    } else {
      jitter_window_us_[jitter_next_] = static_cast<float>(jitter);
      jitter_next_ = (jitter_next_ + 1) % kJitterWindow;
    }
  }
  last_tick_ns_ = tick_ns;
  ++stats_.ticks;
  next_deadline_ns_ += period_ns;
  return tick_++;
}

int64_t RateLoop::WaitHandling(const std::function<void(int timeout_ms)>& handle) {
  bool handled = false;
  for (;;) {
    const int64_t left_ms = (next_deadline_ns_ - clock_->MonotonicNs()) / 1'000'000 - 1;
    if (left_ms <= 0) break;
    handle(static_cast<int>(left_ms));
    handled = true;
  }
  if (!handled) handle(0);
  return Wait();
}

RateLoopStats RateLoop::stats() const {
  RateLoopStats stats = stats_;
  const int64_t intervals = stats.ticks - 1;
  if (intervals > 0) {
    stats.mean_period_us = period_sum_us_ / intervals;
    stats.mean_abs_jitter_us = jitter_sum_us_ / intervals;
  }
  stats.p99_abs_jitter_us = Percentile(jitter_window_us_, 99.0);
  return stats;
}

void RateLoop::ResetStats() {
  stats_ = RateLoopStats{};
  period_sum_us_ = 0;
  jitter_sum_us_ = 0;
  jitter_window_us_.clear();
  jitter_next_ = 0;
  last_tick_ns_ = -1;
}

}  // namespace msact
