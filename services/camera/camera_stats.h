#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace msact::camera {

/// One camera's publish-side figures over one heartbeat window.
struct WindowSummary {
  int64_t frames = 0;           ///< frames published in the window
  double delivered_hz = 0;      ///< [Hz] frames / window length
  double latency_us_p50 = 0;    ///< [us] capture -> publish
  double latency_us_p99 = 0;    ///< [us]
  double encode_us_mean = 0;    ///< [us]
  double encode_us_max = 0;     ///< [us]
  double frame_bytes_mean = 0;  ///< [bytes] per published frame
};

/// Collects what the publish loop did with one camera's frames and summarises it per window
/// (delivered rate, latency percentiles, encode time, bytes per frame). Holds at most
/// kMaxSamples latency samples per window (later ones count in the means, not the
/// percentiles), so memory stays bounded if the window is long. Not thread-safe: the publish
/// thread.
class CameraWindowStats {
 public:
  static constexpr size_t kMaxSamples = 4096;

  void AddPublished(int64_t latency_us, int64_t encode_us, size_t bytes);
  /// The summary of the frames since the last call, over a window of `window_ns` [ns]
  /// (> 0); starts a new window.
  WindowSummary TakeSummary(int64_t window_ns);

 private:
  std::vector<float> latencies_us_;
  int64_t frames_ = 0;
  double encode_us_sum_ = 0;
  double encode_us_max_ = 0;
  double bytes_sum_ = 0;
};

}  // namespace msact::camera
