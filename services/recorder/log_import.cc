#include "services/recorder/log_import.h"

#include <spdlog/spdlog.h>

#include <lcm/lcm-cpp.hpp>
#include <map>
#include <set>
#include <stdexcept>

#include "services/common/channels.h"
#include "services/common/lcm_wire_check.h"
#include "services/common/message_validation.h"
#include "services/common/robot_spec.h"
#include "services/common/seq_tracker.h"
#include "services/recorder/recorder_service.h"

namespace msact::recorder {
namespace {

std::unique_ptr<lcm::LogFile> OpenLog(const std::string& path) {
  auto log = std::make_unique<lcm::LogFile>(path, "r");
  if (!log->good()) throw std::runtime_error(path + ": cannot open as an LCM log");
  return log;
}

/// Every channel the log has events on.
std::set<std::string> LogChannels(const std::string& path) {
  auto log = OpenLog(path);
  std::set<std::string> channels;
  for (const lcm::LogEvent* event = log->readNextEvent(); event != nullptr;
       event = log->readNextEvent()) {
    channels.insert(event->channel);
  }
  return channels;
}

std::string Join(const std::vector<std::string>& names) {
  std::string joined;
  for (const auto& name : names) joined += (joined.empty() ? "" : ", ") + name;
  return joined.empty() ? "none" : joined;
}

}  // namespace

LogImportSummary ImportLog(const LogImportConfig& import_config) {
  LogImportSummary summary;
  const std::set<std::string> channels = LogChannels(import_config.log_path);
  const std::string& log_path = import_config.log_path;
  if (channels.count(kStateChannel) == 0) {
    throw std::runtime_error(log_path + ": no " + std::string(kStateChannel) +
                             " in the log: there is nothing to make ticks from");
  }
  // The cameras: as asked, or those of them the log has; never a silent empty import.
  LogImportConfig config = import_config;
  std::vector<std::string>& cameras_wanted = config.recorder.alignment.camera_names;
  std::vector<std::string> present, missing;
  for (const std::string& camera : cameras_wanted) {
    (channels.count(CameraChannel(camera)) > 0 ? present : missing).push_back(camera);
  }
  if (present.empty() || (!missing.empty() && !config.cameras_from_log)) {
    std::vector<std::string> in_log;
    for (const std::string& channel : channels) {
      if (channel.rfind("CAMERA_", 0) == 0) in_log.push_back(channel);
    }
    throw std::runtime_error(
        log_path + ": the log has no " +
        (present.empty() ? std::string("camera of ") + Join(cameras_wanted) : Join(missing)) +
        " (camera channels in it: " + Join(in_log) + "); pass --cameras");
  }
  cameras_wanted = present;
  summary.cameras = present;
  summary.followed_control = channels.count(kRecorderControlChannel) > 0;
  auto log = OpenLog(config.log_path);
  Recorder recorder(config.recorder);
  std::map<std::string, int> camera_index;
  const auto& cameras = config.recorder.alignment.camera_names;
  for (size_t c = 0; c < cameras.size(); ++c) {
    camera_index[CameraChannel(cameras[c])] = static_cast<int>(c);
  }
  SeqTracker state_seq;
  RateLimitedLog invalid_log;
  auto report_invalid = [&](const lcm::LogEvent& event, const std::string& reason) {
    ++summary.invalid;
    int64_t suppressed = 0;
    if (invalid_log.ShouldLog(event.timestamp, &suppressed)) {
      spdlog::warn("{}: event {} on {} rejected: {} ({} similar suppressed)", config.log_path,
                   event.eventnum, event.channel, reason, suppressed);
    }
  };
  auto start_next = [&]() {
    EpisodeRequest request;
    request.num_ticks = config.episode_ticks;
    std::string error;
    if (!recorder.Start(request, &error)) throw std::runtime_error("import: " + error);
  };
  bool failed = false;
  auto collect = [&]() {
    while (std::optional<EpisodeResult> result = recorder.TakeResult()) {
      if (!result->error.empty()) failed = true;
      summary.episodes.push_back(std::move(*result));
    }
  };
  if (!summary.followed_control) start_next();

  for (const lcm::LogEvent* event = log->readNextEvent(); event != nullptr && !failed;
       event = log->readNextEvent()) {
    ++summary.events;
    const int64_t recv_utime = event->timestamp;
    const std::string& channel = event->channel;
    std::string reason;
    if (channel == kStateChannel) {
      arm_state_t msg;
      reason = DecodeChecked(event->data, event->datalen, &msg);
      if (reason.empty()) recorder.OnState(msg, recv_utime, state_seq.Observe(msg.seq));
    } else if (channel == kCommandChannel) {
      arm_command_t msg;
      reason = DecodeChecked(event->data, event->datalen, &msg);
      if (reason.empty()) recorder.OnCommand(msg, recv_utime);
    } else if (channel == kLeaderStateChannel) {
      arm_state_t msg;
      reason = DecodeChecked(event->data, event->datalen, &msg);
      if (reason.empty()) recorder.OnLeaderState(msg);
    } else if (channel == kRecorderControlChannel) {
      recorder_control_t msg;
      reason = DecodeChecked(event->data, event->datalen, &msg);
      std::string refused;
      if (reason.empty() && !ApplyControl(msg, &recorder, &refused)) {
        spdlog::warn("{}: RECORDER_CONTROL at event {} refused: {}", config.log_path,
                     event->eventnum, refused);
      }
    } else if (auto it = camera_index.find(channel); it != camera_index.end()) {
      image_t msg;
      reason = DecodeChecked(event->data, event->datalen, &msg);
      if (reason.empty()) recorder.OnFrame(it->second, msg, recv_utime);
    } else {
      continue;  // a channel the recorder does not read
    }
    if (!reason.empty()) report_invalid(*event, reason);
    collect();
    if (!summary.followed_control && !failed && recorder.state() == Recorder::State::kIdle) {
      start_next();
    }
  }
  // End of the log: an episode of the whole log, or one RECORDER_CONTROL left open, is kept;
  // a fixed-length split drops its short remainder.
  if (!failed) {
    if (summary.followed_control || config.episode_ticks == 0) {
      recorder.Stop();
    } else {
      recorder.Discard();
    }
  }
  collect();
  if (!summary.followed_control && config.episode_ticks > 0 && !summary.episodes.empty() &&
      !summary.episodes.back().kept && summary.episodes.back().error.empty()) {
    summary.episodes.pop_back();  // the unfinished remainder, deleted above
  }
  bool kept = false;
  for (const EpisodeResult& episode : summary.episodes) kept = kept || episode.kept;
  if (!kept && !failed) {
    throw std::runtime_error(log_path + ": no episode came out of " +
                             std::to_string(summary.events) + " events (" +
                             std::to_string(summary.invalid) +
                             " invalid): too short for --duration, or no frame of every camera");
  }
  return summary;
}

}  // namespace msact::recorder
