#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "msact/recorder_control_t.hpp"
#include "msact/recorder_status_t.hpp"

namespace msact::viewer {

/// What the page shows of the recorder.
struct RecordingView {
  bool recorder_seen = false;  ///< a RECORDER_STATUS has arrived
  std::string state;           ///< "IDLE", "RECORDING", "WRITING", "ERROR", or "" when unseen
  double countdown_s = 0;      ///< [s] left before a requested start; 0 when none
  int32_t episode_index = -1;
  int64_t ticks = 0;
  int64_t dropped_ticks = 0;
  double elapsed_s = 0;
  std::string path;
  std::string error;
  std::string task;  ///< of the pending or last start
};

/// The page's recording session: start after a countdown, keep (stop and keep), redo (discard
/// and start again after the countdown), discard, cancel a countdown. The same steps as the
/// terminal session's keys, sent as RECORDER_CONTROL, checked against the recorder's last
/// RECORDER_STATUS so a button pressed twice does not start two episodes.
/// Not thread-safe; ViewerService guards it.
class RecordingControl {
 public:
  /// `action` is "start", "keep", "redo", "discard" or "cancel". Returns "" when accepted, else
  /// why not (no recorder heard, already recording, nothing to keep, ...).
  std::string Request(const std::string& action, double countdown_s, double duration_s,
                      const std::string& task, int64_t now_utime);
  void OnStatus(const recorder_status_t& status);
  /// The messages to publish now (seq and utime are the caller's to stamp).
  std::vector<recorder_control_t> TakeDue(int64_t now_utime);

  RecordingView View(int64_t now_utime) const;

 private:
  bool recording() const;
  void Send(int8_t command);

  std::optional<recorder_status_t> status_;
  std::optional<int64_t> start_at_utime_;
  double duration_s_ = 0;
  std::string task_;
  std::vector<recorder_control_t> due_;
};

}  // namespace msact::viewer
