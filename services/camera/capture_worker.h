#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "msact/image_t.hpp"
#include "services/camera/camera_config.h"
#include "services/camera/camera_source.h"
#include "services/camera/frame_encoder.h"
#include "services/common/clock.h"
#include "services/common/logging.h"

namespace msact::camera {

/// The delay before each re-open attempt after a failure: min, 2 min, 4 min, ... up to max [us].
/// Not thread-safe.
class ReopenBackoff {
 public:
  ReopenBackoff(int64_t min_delay_us, int64_t max_delay_us)
      : min_us_(min_delay_us), max_us_(max_delay_us), next_us_(min_delay_us) {}
  /// The delay to wait now; doubles the following one.
  int64_t NextDelayUs() {
    const int64_t delay = next_us_;
    next_us_ = std::min(max_us_, next_us_ * 2);
    return delay;
  }
  /// After the device delivered again.
  void Reset() { next_us_ = min_us_; }

 private:
  int64_t min_us_;
  int64_t max_us_;
  int64_t next_us_;
};

/// A frame ready to publish: the image_t (without seq) and what it cost.
struct ReadyFrame {
  image_t msg;
  int64_t encode_us = 0;  ///< [us] FrameEncoder time (a check only, for MJPEG pass-through)
};

/// Totals of one camera's capture thread since it started.
struct CaptureCounters {
  int64_t captured = 0;              ///< frames the source delivered
  int64_t device_gap_frames = 0;     ///< frames missing from the device's frame_index sequence
  int64_t overwritten = 0;           ///< replaced in the slot before the publisher took them
  int64_t encode_failures = 0;       ///< good frames the encoder failed on (service drops)
  int64_t corrupt_frames = 0;        ///< unusable frames from the device (wrong size, bad JPEG)
  int64_t estimated_timestamps = 0;  ///< frames whose capture time is a host-side estimate
  int64_t device_errors = 0;         ///< failed reads and stalls that closed the device
  int64_t reopens = 0;               ///< successful re-opens after a failure
  int64_t cpu_ns = 0;                ///< [ns] CPU time of the capture thread
  int64_t last_frame_ns = 0;         ///< [monotonic ns] when the newest usable frame was read
};

/// Where the capture thread is.
enum class CaptureState {
  kStreaming,  ///< the source is open and reading
  kReopening,  ///< the source failed; waiting for the next re-open attempt
  kEnded,      ///< the source has no more frames (kEndOfStream); the thread has exited
};

struct CaptureStatus {
  CaptureState state = CaptureState::kStreaming;
  std::string detail;  ///< why it is not streaming (the last failure)
};

/// One camera's capture thread: reads its CameraSource as fast as the device delivers, encodes
/// each frame (FrameEncoder) and leaves it in a one-slot "newest wins" buffer for the publish
/// loop; a frame replaced before it was taken is counted (`overwritten`), never queued, so a
/// slow publisher never sees stale frames and memory stays bounded at one frame.
///
/// Failure handling, all inside the thread: a kDeviceError read, or kTimeout reads for longer
/// than `stall_timeout_us`, close the source and re-open it with ReopenBackoff until it
/// delivers again; a failed Open() is logged (rate limited) and retried. kEndOfStream ends the
/// thread (state kEnded). The thread never throws.
///
/// Threading: the constructor starts the thread; the destructor stops and joins it, waiting at
/// most for the Read() in progress to return (bounded by the source: a frame period for the
/// synthetic sources, the select timeout for V4L2). TakeNewest(), counters() and status() may be
/// called from any thread. The source is owned; the clock is borrowed and must outlive the
/// worker.
class CaptureWorker {
 public:
  struct Options {
    std::string camera_name;
    int width_px = 640;
    int height_px = 480;
    OutputEncoding encoding = OutputEncoding::kJpeg;
    int jpeg_quality = 90;
    int64_t stall_timeout_us = 500'000;
    int64_t reopen_min_delay_us = 250'000;
    int64_t reopen_max_delay_us = 4'000'000;
  };

  /// @pre `source` is open (the service opens every camera before starting any thread).
  CaptureWorker(const Options& options, std::unique_ptr<CameraSource> source, Clock* clock);
  ~CaptureWorker();
  CaptureWorker(const CaptureWorker&) = delete;
  CaptureWorker& operator=(const CaptureWorker&) = delete;

  /// The newest frame not yet taken, if any (moves it out of the slot).
  std::optional<ReadyFrame> TakeNewest();
  CaptureCounters counters() const;
  CaptureStatus status() const;

 private:
  void Run();
  void OnFrame(CapturedFrame* frame);
  void Fail(const std::string& reason);
  void TryReopen();
  void SetStatus(CaptureState state, const std::string& detail);

  const Options options_;
  std::unique_ptr<CameraSource> source_;
  Clock* clock_;
  FrameEncoder encoder_;          // capture thread only
  ReopenBackoff backoff_;         // capture thread only
  RateLimitedLog error_log_;      // capture thread only
  bool open_ = true;              // capture thread only
  int64_t next_open_ns_ = 0;      // capture thread only
  int64_t last_activity_ns_ = 0;  // capture thread only: last usable frame or (re-)open
  bool has_index_ = false;        // capture thread only
  int64_t last_index_ = 0;        // capture thread only

  mutable std::mutex mutex_;  // guards slot_ and status_
  std::optional<ReadyFrame> slot_;
  CaptureStatus status_;

  std::atomic<bool> stop_{false};
  std::atomic<int64_t> captured_{0};
  std::atomic<int64_t> device_gap_frames_{0};
  std::atomic<int64_t> overwritten_{0};
  std::atomic<int64_t> encode_failures_{0};
  std::atomic<int64_t> corrupt_frames_{0};
  std::atomic<int64_t> estimated_timestamps_{0};
  std::atomic<int64_t> device_errors_{0};
  std::atomic<int64_t> reopens_{0};
  std::atomic<int64_t> cpu_ns_{0};
  std::atomic<int64_t> last_frame_ns_{0};
  std::thread thread_;  // last: starts after every member above is constructed
};

}  // namespace msact::camera
