#include "services/camera/frame_timing.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace msact::camera {

int64_t PeriodNs(double rate_hz) {
  return static_cast<int64_t>(std::llround(1e6 / rate_hz)) * 1000;
}

int64_t MonotonicToUtime(int64_t monotonic_ns, const Clock& clock) {
  // The offset between the clocks, from the tightest of a few bracketed reads: a pre-emption
  // between two reads would shift it by as long as the thread was away.
  constexpr int kTries = 3;
  constexpr int64_t kGoodBracketNs = 20'000;
  int64_t best_bracket_ns = std::numeric_limits<int64_t>::max();
  int64_t offset_us = 0;
  for (int i = 0; i < kTries && best_bracket_ns > kGoodBracketNs; ++i) {
    const int64_t before_ns = clock.MonotonicNs();
    const int64_t utime = clock.NowUtime();
    const int64_t after_ns = clock.MonotonicNs();
    if (after_ns - before_ns < best_bracket_ns) {
      best_bracket_ns = after_ns - before_ns;
      offset_us = utime - (before_ns + after_ns) / 2000;
    }
  }
  return offset_us + monotonic_ns / 1000;
}

CaptureTime V4l2TimestampToUtime(double pos_msec, int64_t read_monotonic_ns, const Clock& clock,
                                 int64_t max_age_us) {
  const int64_t read_utime = MonotonicToUtime(read_monotonic_ns, clock);
  const auto plausible = [&](int64_t utime) {
    return utime <= read_utime && read_utime - utime <= max_age_us;
  };
  if (std::isfinite(pos_msec) && pos_msec > 0) {
    const int64_t stamp_us = static_cast<int64_t>(std::llround(pos_msec * 1000.0));
    const int64_t monotonic_utime = MonotonicToUtime(stamp_us * 1000, clock);
    if (plausible(monotonic_utime)) return {monotonic_utime, true};
    if (plausible(stamp_us)) return {stamp_us, true};  // a CLOCK_REALTIME driver
  }
  return {read_utime, false};
}

FramePacer::FramePacer(double rate_hz, Clock* clock)
    : period_ns_(PeriodNs(rate_hz)), clock_(clock) {}

void FramePacer::Restart() { next_slot_ = clock_->MonotonicNs() / period_ns_ + 1; }

int64_t FramePacer::WaitNextFrameNs() {
  const int64_t frame_ns = next_slot_ * period_ns_ + period_ns_ / 2;
  clock_->SleepUntilNs(frame_ns);
  if (!delivered_) {
    delivered_ = true;
    first_slot_ = next_slot_;
  }
  ++next_slot_;
  return frame_ns;
}

TimestampFrameCounter::TimestampFrameCounter(double nominal_rate_hz)
    : period_us_(1e6 / nominal_rate_hz) {}

void TimestampFrameCounter::SetNominalRate(double rate_hz) { period_us_ = 1e6 / rate_hz; }

int64_t TimestampFrameCounter::Next(int64_t capture_utime) {
  if (has_last_) {
    const double periods = static_cast<double>(capture_utime - last_utime_) / period_us_;
    index_ += std::max<int64_t>(1, std::llround(periods));
  }
  has_last_ = true;
  last_utime_ = capture_utime;
  return index_;
}

}  // namespace msact::camera
