#pragma once

#include <cstdint>
#include <string>

#include "services/common/clock.h"
#include "services/common/lcm_node.h"
#include "services/common/stop_predicate.h"

namespace msact::recorder {

/// What `msact-recorder replay` publishes.
struct ReplayConfig {
  std::string episode_path;
  /// Playback speed: 1 = the original rate, 2 = twice as fast; <= 0 = as fast as possible.
  double speed = 1.0;
  /// Publish raw RGB8 frames even when the episode stores JPEG (default: the stored JPEG bytes,
  /// as a camera in MJPEG mode would send them).
  bool decode_jpeg = false;
  bool publish_commands = true;  ///< also publish /action on ALOHA_COMMAND
  std::string command_source = "replay";
};

/// Publishes an episode back on LCM tick by tick: each camera frame on CAMERA_<NAME>, then the
/// state (qpos, qvel, effort) on ALOHA_STATE, then the action on ALOHA_COMMAND answering that
/// state, paced at the original tick spacing divided by the speed. Timestamps are shifted to
/// the time of replay (spacing kept, divided by the speed), so consumers see live-looking data.
///
/// The node and clock are borrowed and must outlive the replayer. Not thread-safe.
class EpisodeReplayer {
 public:
  /// Opens the episode. @throws EpisodeFormatError.
  EpisodeReplayer(const ReplayConfig& config, LcmNode* node, Clock* clock);
  ~EpisodeReplayer();
  EpisodeReplayer(const EpisodeReplayer&) = delete;
  EpisodeReplayer& operator=(const EpisodeReplayer&) = delete;

  /// Publishes every tick; returns how many were published (fewer when `should_stop`, asked
  /// before each tick, says stop). @throws EpisodeFormatError when the file turns out
  /// unreadable mid-way.
  int64_t Run(const StopPredicate& should_stop);

  int64_t num_ticks() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace msact::recorder
