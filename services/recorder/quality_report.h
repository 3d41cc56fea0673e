#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "services/common/episode_io.h"

namespace msact::recorder {

/// ACT re-collects episodes whose mean control rate is below this (record_episodes.py).
inline constexpr double kMinEpisodeRateHz = 42.0;

/// Quality of one recorded episode: control rate and its worst gaps, dropped frames per camera,
/// latencies. Stored as root attributes named `quality_*` (see ToMetadata) and printed at the
/// end of each episode.
struct QualityReport {
  int64_t num_ticks = 0;
  double duration_s = 0;              ///< [s] first to last tick utime
  double mean_rate_hz = 0;            ///< [Hz] (num_ticks - 1) / duration_s; 0 below two ticks
  std::vector<double> worst_gaps_ms;  ///< [ms] largest intervals between ticks, largest first
  int64_t dropped_ticks = 0;          ///< ticks where at least one camera had no fresh frame
  std::map<std::string, int64_t> dropped_frames;  ///< per camera
  std::map<std::string, int64_t> late_frames;     ///< per camera, frames that missed their tick
  int64_t stale_action_ticks = 0;                 ///< no recent command for the tick
  int64_t leader_action_ticks = 0;  ///< no command: the leader arm's position was the action
  int64_t state_seq_gaps = 0;       ///< states missing according to seq
  std::optional<double> state_latency_mean_ms, state_latency_max_ms;      ///< [ms] recv - utime
  std::optional<double> command_latency_mean_ms, command_latency_max_ms;  ///< [ms] vs state utime

  /// False when the mean rate is below kMinEpisodeRateHz: re-record the episode.
  bool rate_ok() const { return num_ticks < 2 || mean_rate_hz >= kMinEpisodeRateHz; }
  /// Adds the report to `metadata->numbers` as `quality_*` attributes.
  void ToMetadata(EpisodeMetadata* metadata) const;
  /// A few human-readable lines.
  std::string Format() const;
};

/// Accumulates a QualityReport tick by tick, in constant memory. Not thread-safe.
class QualityMeter {
 public:
  static constexpr int kWorstGaps = 3;

  explicit QualityMeter(std::vector<std::string> camera_names);

  /// One tick: its state utime [us], per-camera dropped flags (config order), latencies [us].
  void AddTick(int64_t utime, const std::vector<bool>& dropped,
               std::optional<int64_t> state_latency_us = std::nullopt,
               std::optional<int64_t> command_latency_us = std::nullopt, bool action_stale = false,
               bool action_from_leader = false);
  void AddStateSeqGap(int64_t missing) { report_.state_seq_gaps += missing; }
  void SetLateFrames(const std::string& camera, int64_t count) {
    report_.late_frames[camera] = count;
  }

  QualityReport report() const;

 private:
  struct Stat {
    double sum = 0, max = 0;
    int64_t count = 0;
    void Add(double value);
  };

  std::vector<std::string> camera_names_;
  QualityReport report_;
  int64_t first_utime_ = 0, last_utime_ = 0;
  Stat state_latency_ms_, command_latency_ms_;
};

/// Recomputes the report of a stored episode from its tick utimes and dropped-frame flags (the
/// latencies are not stored per tick and stay empty). @throws EpisodeFormatError.
QualityReport QualityFromEpisode(const EpisodeReader& reader);

}  // namespace msact::recorder
