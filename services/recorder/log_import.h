#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "services/recorder/recorder.h"

namespace msact::recorder {

/// What `msact-recorder import` does with one lcm-logger log.
struct LogImportConfig {
  std::string log_path;
  RecorderConfig recorder;  ///< output directory, cameras, storage, alignment rules
  /// [ticks] Used when the log holds no RECORDER_CONTROL messages: > 0 splits the log into
  /// consecutive episodes of this length (a shorter remainder is dropped); 0 makes the whole
  /// log one episode.
  int64_t episode_ticks = 0;
  /// true: record the cameras the log holds (of recorder.alignment.camera_names, in that
  /// order) instead of requiring every one of them.
  bool cameras_from_log = false;
};

/// Result of an import.
struct LogImportSummary {
  int64_t events = 0;                ///< log events read
  int64_t invalid = 0;               ///< events on a recorder channel rejected by the checks
  bool followed_control = false;     ///< episodes came from RECORDER_CONTROL messages in the log
  std::vector<std::string> cameras;  ///< the cameras recorded
  std::vector<EpisodeResult> episodes;
};

/// Builds episodes from an lcm-logger log of ALOHA_STATE, ALOHA_COMMAND, ALOHA_LEADER_STATE and
/// CAMERA_* with exactly the rules of live recording: every event goes, in log order and with
/// the log's receive timestamp, through the same wire check, decode, validation and Recorder as
/// a live message. If the log holds RECORDER_CONTROL messages they start and stop episodes as
/// they did live, so an import reproduces the live recording of the same traffic.
///
/// @throws std::runtime_error when the log cannot be opened, holds no ALOHA_STATE, lacks a
/// requested camera (naming what is missing and what the log has) or yields no episode; a
/// write failure ends the import and is reported in the last EpisodeResult.
LogImportSummary ImportLog(const LogImportConfig& config);

}  // namespace msact::recorder
