#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "msact/attention_points_t.hpp"
#include "msact/image_t.hpp"

namespace msact::viewer {

/// The attention points of one camera and the frame they were computed on, in that frame's
/// pixels: (x, y) = (column, row) of the full image.
struct FrameOverlay {
  int64_t frame_seq = -1;     ///< image_t.seq of the frame, -1 while that frame is not held
  int64_t frame_utime = 0;    ///< [us since epoch] its capture time
  int64_t attention_seq = 0;  ///< attention_points_t.seq
  std::vector<std::array<float, 2>> points_px;               ///< N current points [px]
  std::vector<std::vector<std::array<float, 2>>> future_px;  ///< K steps x N points [px]
};

/// What the page shows of one camera.
struct CameraSummary {
  std::string name;
  int64_t latest_seq = -1;
  int64_t latest_utime = 0;  ///< [us since epoch] capture time of the newest frame
  int width = 0;             ///< [px]
  int height = 0;            ///< [px]
  double fps = 0;            ///< [Hz] frames received in the last second
  double age_ms = 0;         ///< [ms] now minus the newest frame's arrival
  bool stale = false;        ///< no frame for longer than the stale limit
  int64_t frames = 0;        ///< received since start
  int64_t dropped = 0;       ///< missing according to seq gaps
  std::optional<FrameOverlay> overlay;
};

/// The last few frames of each configured camera stream, and each attention camera's points paired
/// with the frame they were computed on (attention_points_t.frame_utime == image_t.utime): points
/// are never drawn over any other frame. Frames are kept as they arrived (JPEG passed through;
/// raw frames are encoded only when a page asks for one).
///
/// Not thread-safe; ViewerService guards it.
class CameraFeeds {
 public:
  struct Config {
    /// The cameras shown; frames and points of any other are ignored (and counted), so a peer
    /// naming new cameras cannot grow the viewer's memory.
    std::vector<std::string> cameras = {"top"};
    int frames_per_camera = 16;        ///< ring size; covers the policy's latency at 50 Hz
    int64_t stale_after_us = 500'000;  ///< [us] a camera silent this long is stale
  };
  explicit CameraFeeds(const Config& config);

  /// A frame that arrived on `camera`'s channel (whatever name the message gives itself).
  void OnFrame(const std::string& camera, const image_t& frame, int64_t recv_utime);
  void OnAttention(const attention_points_t& attention);
  /// Frames and attention cameras not among Config::cameras, since start.
  int64_t ignored() const { return ignored_; }

  /// Cameras by name, as of `now_utime` [us since epoch].
  std::vector<CameraSummary> Summaries(int64_t now_utime) const;
  /// The held frame `seq` of `camera` (the newest when seq < 0); nullptr when not held.
  std::shared_ptr<const image_t> Frame(const std::string& camera, int64_t seq) const;

 private:
  struct Feed {
    std::deque<std::shared_ptr<const image_t>> frames;  // oldest first
    std::deque<int64_t> recent_recv_utime;              // [us] arrivals in the last second
    int64_t last_recv_utime = 0;
    int64_t frames_received = 0;
    int64_t dropped = 0;
    std::optional<FrameOverlay> overlay;
  };
  void AttachOverlay(Feed* feed) const;
  bool Configured(const std::string& camera) const;

  Config config_;
  std::map<std::string, Feed> feeds_;
  int64_t ignored_ = 0;
};

}  // namespace msact::viewer
