#pragma once

#include <cstdint>
#include <string>

#include "services/common/channels.h"
#include "services/common/lcm_node.h"
#include "services/recorder/recorder.h"

namespace msact::recorder {

/// Connects a Recorder to LCM: subscribes to ALOHA_STATE, ALOHA_COMMAND, ALOHA_LEADER_STATE,
/// the configured CAMERA_* channels and RECORDER_CONTROL, and publishes RECORDER_STATUS at
/// 1 Hz and on every state change, plus heartbeat state and metrics.
///
/// The node and the recorder are borrowed and must outlive the service. Not thread-safe: call
/// Poll() from the one loop thread that owns the node.
class RecorderService {
 public:
  static constexpr int64_t kStatusPeriodUs = 1'000'000;
  /// LCM queue per input channel: room for a few hundred ms of frames while a write blocks.
  static constexpr int kInputQueueCapacity = 100;

  RecorderService(LcmNode* node, Recorder* recorder);
  RecorderService(const RecorderService&) = delete;
  RecorderService& operator=(const RecorderService&) = delete;

  /// Handles messages for up to timeout_ms, then publishes status/heartbeat when due.
  void Poll(int timeout_ms);
  /// Publishes RECORDER_STATUS now.
  void PublishStatus();

 private:
  void UpdateHeartbeat();

  LcmNode* node_;
  Recorder* recorder_;
  int64_t next_status_utime_ = 0;
  recorder_status_t last_status_{};
};

}  // namespace msact::recorder
