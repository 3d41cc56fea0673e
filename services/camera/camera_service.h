#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "services/camera/camera_config.h"
#include "services/camera/camera_source.h"
#include "services/camera/camera_stats.h"
#include "services/camera/capture_worker.h"
#include "services/common/channels.h"
#include "services/common/lcm_node.h"
#include "services/common/rate_loop.h"
#include "services/common/stop_predicate.h"

namespace msact::camera {

/// One frame the publish loop sent (for benchmarks; see SetPublishObserver).
struct PublishRecord {
  size_t camera = 0;          ///< index into CameraServiceConfig::cameras
  int64_t capture_utime = 0;  ///< [us since epoch]
  int64_t publish_utime = 0;  ///< [us since epoch] just before LCM sent it
  int64_t encode_us = 0;      ///< [us]
  size_t bytes = 0;           ///< image_t data size
};

/// One camera's accounting since start (what its heartbeat metrics are made of).
struct CameraReport {
  std::string name;
  int64_t published = 0;
  int64_t publish_failures = 0;          ///< LCM refused to send (counted as service drops)
  int64_t overwritten_before_start = 0;  ///< replaced before Run() began publishing: not drops
  CaptureCounters capture;
  bool stalled = false;
  /// Frames captured but never published because of the service: overwritten (after publishing
  /// began) + encode_failures + publish_failures. So captured = published +
  /// service_drop_frames() + corrupt_frames + overwritten_before_start + (0 or 1 in the slot).
  int64_t service_drop_frames() const {
    return capture.overwritten - overwritten_before_start + capture.encode_failures +
           publish_failures;
  }
};

/// The camera service: publishes every configured camera as image_t on
/// CameraChannel(name) at rate_hz, with the frame's capture time as utime and the
/// device's frame counter as frame_index, and reports per-camera accounting in the heartbeat.
///
/// Structure: one CaptureWorker (capture thread + one-slot newest-wins buffer) per camera; the
/// publish loop runs on the thread that calls Run(), ticking on the monotonic-clock grid
/// (multiples of the period). Each tick publishes the newest unpublished frame of each camera
/// (a camera without a new frame publishes nothing: a frame is never sent twice). A device
/// at exactly the publish rate whose frames become ready close to the tick phase races it
/// (one tick finds two frames, the next none): run real cameras at a rate other than rate_hz
/// (30 or 60 fps for 50 Hz), or accept the drops the heartbeat then shows; the synthetic
/// sources keep half a period away from the tick (FramePacer).
///
/// Heartbeat metrics, per camera `<name>.`: delivered_hz (published frames per second over the
/// last ~1 s window), published, device_gap_frames (missing from the device's frame_index),
/// service_drop_frames (captured but not published: replaced before a tick took them — expected
/// at (frame_rate_hz - rate_hz)/s when the device runs faster than the publish rate — or
/// encode/publish failures), corrupt_frames, encode_us_mean/max, latency_us_p50/p99 (capture ->
/// publish), frame_bytes_mean, cpu_percent (capture thread), stalled (0/1), since_frame_ms,
/// device_errors, reopens, estimated_timestamps; and publish_overruns, publish_jitter_us_p99.
///
/// Health: a camera without a frame for stall_timeout_us (or whose source ended) is stalled:
/// the node goes DEGRADED with a detail naming it, a warning is logged and a heartbeat is sent
/// at once (not at the next 1 Hz beat); its worker re-opens it with backoff while the other
/// cameras keep publishing. When it delivers again the service returns to RUNNING.
///
/// Threading: construct, Run() and Tick() on one thread (the LcmNode's). The node is borrowed
/// and must outlive the service; its clock must be safe to use from several threads (the
/// SystemClock; not FakeClock). The destructor joins the capture threads.
class CameraService {
 public:
  /// Validates the configuration, opens every source (config order; `sources[i]` is
  /// `config.cameras[i]`), then starts the capture threads and waits up to startup_timeout_us
  /// for every camera's first frame — all before anything is published.
  /// @throws CameraConfigError for a bad configuration, CameraError naming the camera whose
  /// device is missing, busy, lacks the mode, or delivers no first frame.
  CameraService(const CameraServiceConfig& config,
                std::vector<std::unique_ptr<CameraSource>> sources, LcmNode* node);
  ~CameraService();
  CameraService(const CameraService&) = delete;
  CameraService& operator=(const CameraService&) = delete;

  /// Publishes at rate_hz until `should_stop` (asked every tick) says stop; handles the node's
  /// LCM traffic and heartbeat in between; ends with a STOPPING heartbeat.
  void Run(const StopPredicate& should_stop);
  /// One tick of the loop: publish new frames, check health, refresh metrics once a second.
  void Tick();

  /// Called for every frame published, on the publish thread. Empty function: none.
  void SetPublishObserver(std::function<void(const PublishRecord&)> observer) {
    observer_ = std::move(observer);
  }
  size_t num_cameras() const { return cameras_.size(); }
  /// The camera's accounting now; once Run() has returned, as of its last tick (frames the
  /// capture threads take after publishing stopped are not the service's to account for).
  CameraReport Report(size_t camera) const;
  RateLoopStats loop_stats() const { return loop_.stats(); }

 private:
  struct Camera {
    CameraConfig config;
    std::string channel;
    std::unique_ptr<CaptureWorker> worker;
    CameraWindowStats window;
    int64_t published = 0;
    int64_t publish_failures = 0;
    int64_t overwritten_before_start = 0;
    std::optional<CaptureCounters> capture_at_stop;  // set when Run() returns
    bool stalled = false;
    int64_t last_cpu_ns = 0;
    int64_t reported_errors = 0;  // device errors + corrupt frames already counted in the node
  };

  void WaitForFirstFrames();
  void UpdateHealth(int64_t now_ns);
  void UpdateMetrics(int64_t now_ns);
  std::string StallDetail(const Camera& camera, int64_t now_ns) const;
  int64_t LastFrameNs(const Camera& camera) const;

  CameraServiceConfig config_;
  LcmNode* node_;
  Clock* clock_;
  RateLoop loop_;
  std::vector<Camera> cameras_;
  std::function<void(const PublishRecord&)> observer_;
  int64_t start_ns_ = 0;
  int64_t window_start_ns_ = 0;
};

}  // namespace msact::camera
