#include "services/recorder/quality_report.h"

#include <algorithm>
#include <sstream>

namespace msact::recorder {

void QualityMeter::Stat::Add(double value) {
  max = count == 0 ? value : std::max(max, value);
  sum += value;
  ++count;
}

QualityMeter::QualityMeter(std::vector<std::string> camera_names)
    : camera_names_(std::move(camera_names)) {
  for (const auto& camera : camera_names_) {
    report_.dropped_frames[camera] = 0;
    report_.late_frames[camera] = 0;
  }
}

void QualityMeter::AddTick(int64_t utime, const std::vector<bool>& dropped,
                           std::optional<int64_t> state_latency_us,
                           std::optional<int64_t> command_latency_us, bool action_stale,
                           bool action_from_leader) {
  if (report_.num_ticks == 0) {
    first_utime_ = utime;
  } else {
    auto& gaps = report_.worst_gaps_ms;
    gaps.push_back((utime - last_utime_) / 1000.0);
    std::sort(gaps.begin(), gaps.end(), std::greater<double>());
    if (gaps.size() > kWorstGaps) gaps.resize(kWorstGaps);
  }
  last_utime_ = utime;
  ++report_.num_ticks;
  bool any = false;
  for (size_t c = 0; c < dropped.size() && c < camera_names_.size(); ++c) {
    if (dropped[c]) {
      ++report_.dropped_frames[camera_names_[c]];
      any = true;
    }
  }
  if (any) ++report_.dropped_ticks;
  if (action_stale) ++report_.stale_action_ticks;
  if (action_from_leader) ++report_.leader_action_ticks;
  if (state_latency_us) state_latency_ms_.Add(*state_latency_us / 1000.0);
  if (command_latency_us) command_latency_ms_.Add(*command_latency_us / 1000.0);
}

QualityReport QualityMeter::report() const {
  QualityReport report = report_;
  report.duration_s = (last_utime_ - first_utime_) / 1e6;
  report.mean_rate_hz = report.num_ticks >= 2 && report.duration_s > 0
                            ? (report.num_ticks - 1) / report.duration_s
                            : 0;
  if (state_latency_ms_.count > 0) {
    report.state_latency_mean_ms = state_latency_ms_.sum / state_latency_ms_.count;
    report.state_latency_max_ms = state_latency_ms_.max;
  }
  if (command_latency_ms_.count > 0) {
    report.command_latency_mean_ms = command_latency_ms_.sum / command_latency_ms_.count;
    report.command_latency_max_ms = command_latency_ms_.max;
  }
  return report;
}

void QualityReport::ToMetadata(EpisodeMetadata* metadata) const {
  auto& n = metadata->numbers;
  n["quality_num_ticks"] = static_cast<double>(num_ticks);
  n["quality_duration_s"] = duration_s;
  n["quality_mean_rate_hz"] = mean_rate_hz;
  n["quality_rate_ok"] = rate_ok() ? 1 : 0;
  for (size_t i = 0; i < worst_gaps_ms.size(); ++i) {
    n["quality_worst_gap_" + std::to_string(i + 1) + "_ms"] = worst_gaps_ms[i];
  }
  n["quality_dropped_ticks"] = static_cast<double>(dropped_ticks);
  for (const auto& [camera, count] : dropped_frames) {
    n["quality_dropped_frames_" + camera] = static_cast<double>(count);
  }
  for (const auto& [camera, count] : late_frames) {
    n["quality_late_frames_" + camera] = static_cast<double>(count);
  }
  n["quality_stale_action_ticks"] = static_cast<double>(stale_action_ticks);
  n["quality_leader_action_ticks"] = static_cast<double>(leader_action_ticks);
  n["quality_state_seq_gaps"] = static_cast<double>(state_seq_gaps);
  if (state_latency_mean_ms) n["quality_state_latency_mean_ms"] = *state_latency_mean_ms;
  if (state_latency_max_ms) n["quality_state_latency_max_ms"] = *state_latency_max_ms;
  if (command_latency_mean_ms) n["quality_command_latency_mean_ms"] = *command_latency_mean_ms;
  if (command_latency_max_ms) n["quality_command_latency_max_ms"] = *command_latency_max_ms;
}

std::string QualityReport::Format() const {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(1);
  out << num_ticks << " ticks in " << duration_s << " s, mean rate " << mean_rate_hz << " Hz";
  if (!rate_ok()) out << " (BELOW " << kMinEpisodeRateHz << " Hz: re-record this episode)";
  out << "\n  worst gaps [ms]:";
  for (double gap : worst_gaps_ms) out << " " << gap;
  out << "\n  dropped ticks: " << dropped_ticks << "; dropped frames:";
  for (const auto& [camera, count] : dropped_frames) out << " " << camera << "=" << count;
  out << "; late frames:";
  for (const auto& [camera, count] : late_frames) out << " " << camera << "=" << count;
  out << "\n  stale-action ticks: " << stale_action_ticks
      << ", leader-action ticks: " << leader_action_ticks << ", state seq gaps: " << state_seq_gaps;
  if (state_latency_mean_ms) {
    out << "\n  state latency [ms]: mean " << *state_latency_mean_ms << ", max "
        << *state_latency_max_ms;
  }
  if (command_latency_mean_ms) {
    out << "\n  command latency vs state [ms]: mean " << *command_latency_mean_ms << ", max "
        << *command_latency_max_ms;
  }
  return out.str();
}

QualityReport QualityFromEpisode(const EpisodeReader& reader) {
  const auto& cameras = reader.layout().camera_names;
  QualityMeter meter(cameras);
  std::vector<int64_t> utime = reader.ReadTickUtime();
  if (utime.empty()) {
    // ACT's own files carry no timestamps: assume the nominal 50 Hz.
    for (int64_t t = 0; t < reader.num_ticks(); ++t) utime.push_back(t * 20'000);
  }
  std::vector<std::vector<uint8_t>> dropped;
  for (const auto& camera : cameras) dropped.push_back(reader.ReadFrameDropped(camera));
  std::vector<bool> flags(cameras.size());
  for (size_t t = 0; t < utime.size(); ++t) {
    for (size_t c = 0; c < cameras.size(); ++c) {
      flags[c] = t < dropped[c].size() && dropped[c][t] != 0;
    }
    meter.AddTick(utime[t], flags);
  }
  return meter.report();
}

}  // namespace msact::recorder
