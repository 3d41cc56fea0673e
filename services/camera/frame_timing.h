#pragma once

#include <cstdint>

#include "services/common/clock.h"

namespace msact::camera {

/// [ns] the period of a rate, rounded to the microsecond like RateLoop's period_us, so the
/// publish loop and the synthetic sources tick on exactly the same grid. @pre rate_hz > 0.
int64_t PeriodNs(double rate_hz);

/// [us since epoch] of a Clock::MonotonicNs() time, through the clock's current offset between
/// its wall-clock and monotonic time (so an NTP step moves both by the same amount).
int64_t MonotonicToUtime(int64_t monotonic_ns, const Clock& clock);

/// A capture time and where it came from.
struct CaptureTime {
  int64_t utime = 0;         ///< [us since epoch]
  bool from_device = false;  ///< false: the host-side fallback estimate
};

/// Converts the V4L2 buffer timestamp that OpenCV reports as CAP_PROP_POS_MSEC ([ms], the
/// driver's `v4l2_buffer.timestamp`) into utime.
///
/// uvcvideo and most capture drivers stamp buffers with CLOCK_MONOTONIC (V4L2 flag
/// TIMESTAMP_MONOTONIC) when the first USB packet of the frame arrived, i.e. at the start of
/// the frame's transfer, which is the best capture time a host can get. It is converted with
/// MonotonicToUtime. A driver that stamps CLOCK_REALTIME instead is recognised (the value is
/// then already close to the wall clock) and used as is. A value that is neither plausible —
/// 0 (no frame grabbed, or a backend that lacks the property), later than the read returned, or
/// more than `max_age_us` before it — is replaced by the fallback estimate: the wall-clock time
/// at which the read returned (late by the transfer, i.e. about one frame period).
/// `read_monotonic_ns` is Clock::MonotonicNs() taken right after the read returned.
CaptureTime V4l2TimestampToUtime(double pos_msec, int64_t read_monotonic_ns, const Clock& clock,
                                 int64_t max_age_us = 1'000'000);

/// Paces a synthetic source like a free-running camera: frame k is taken at k + 1/2 frame
/// periods on the monotonic clock. The publish loop ticks at whole periods, so a synthetic
/// frame at the publish rate is taken half-way between two ticks: the capture thread may be
/// late by up to half a period (render + encode included), and so may the tick, before a frame
/// is dropped. (Taken on the tick itself, frames would race it: some ticks would find two
/// frames and drop one, the next none.) Every slot is delivered in order (none skipped): when
/// the reader falls behind it gets the late frames back to back, as from a driver's buffer
/// queue.
///
/// The clock is borrowed and must outlive the pacer. Not thread-safe: the capture thread.
class FramePacer {
 public:
  FramePacer(double rate_hz, Clock* clock);

  /// Continues at the next grid slot from now (at open and re-open).
  void Restart();
  /// Sleeps until the next slot and returns its time [monotonic ns]. Restart() first.
  int64_t WaitNextFrameNs();
  /// The slot number (time / period, rounded down) of the frame WaitNextFrameNs last returned.
  int64_t slot() const { return next_slot_ - 1; }
  /// The device frame counter of that frame: slots since the first frame this pacer delivered
  /// (0 for it). Kept across Restart(), so the time a re-opened source was away counts as lost
  /// frames, as a real camera's sequence number does.
  int64_t frame_index() const { return slot() - first_slot_; }

 private:
  int64_t period_ns_;
  Clock* clock_;
  int64_t next_slot_ = 0;
  bool delivered_ = false;
  int64_t first_slot_ = 0;
};

/// Infers a device frame counter from capture timestamps, for devices whose sequence number
/// OpenCV does not expose (V4L2's `v4l2_buffer.sequence`): each frame advances the counter by
/// the number of nominal frame periods since the previous frame (at least one), so a camera that
/// falls from 30 to 15 fps (auto-exposure in dim light) shows one gap per frame. The counter
/// keeps running across re-opens: the time a device was away counts as lost frames.
/// Not thread-safe.
class TimestampFrameCounter {
 public:
  explicit TimestampFrameCounter(double nominal_rate_hz);
  /// The index of a frame taken at `capture_utime` (0 for the first frame).
  int64_t Next(int64_t capture_utime);
  void SetNominalRate(double rate_hz);

 private:
  double period_us_;
  bool has_last_ = false;
  int64_t last_utime_ = 0;
  int64_t index_ = 0;
};

}  // namespace msact::camera
