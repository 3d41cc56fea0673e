#include "services/viewer/recording_control.h"

#include <algorithm>
#include <cmath>

namespace msact::viewer {
namespace {

std::string StateName(int8_t state) {
  switch (state) {
    case recorder_status_t::STATE_IDLE:
      return "IDLE";
    case recorder_status_t::STATE_RECORDING:
      return "RECORDING";
    case recorder_status_t::STATE_WRITING:
      return "WRITING";
    case recorder_status_t::STATE_ERROR:
      return "ERROR";
    default:
      return "UNKNOWN";
  }
}

constexpr double kMaxCountdownS = 60;

}  // namespace

bool RecordingControl::recording() const {
  return status_ && status_->state == recorder_status_t::STATE_RECORDING;
}

void RecordingControl::Send(int8_t command) {
  recorder_control_t control;
  control.command = command;
  control.episode_index = -1;
  control.task = task_;
  control.duration_s = command == recorder_control_t::COMMAND_START ? duration_s_ : 0;
  due_.push_back(control);
}

std::string RecordingControl::Request(const std::string& action, double countdown_s,
                                      double duration_s, const std::string& task,
                                      int64_t now_utime) {
  if (!status_) return "no recorder is running (no RECORDER_STATUS heard)";
  if (!std::isfinite(countdown_s) || countdown_s < 0 || countdown_s > kMaxCountdownS) {
    return "countdown must be 0 to 60 s";
  }
  if (!std::isfinite(duration_s) || duration_s < 0) return "duration must be >= 0 s";
  const auto schedule_start = [&] {
    task_ = task;
    duration_s_ = duration_s;
    start_at_utime_ = now_utime + static_cast<int64_t>(countdown_s * 1e6);
  };
  if (action == "start") {
    if (recording()) return "already recording episode " + std::to_string(status_->episode_index);
    if (start_at_utime_) return "a start is already counting down";
    schedule_start();
  } else if (action == "keep") {
    if (!recording()) return "not recording: nothing to keep";
    Send(recorder_control_t::COMMAND_STOP);
  } else if (action == "redo") {
    if (!recording()) return "not recording: nothing to redo";
    Send(recorder_control_t::COMMAND_DISCARD);
    schedule_start();
  } else if (action == "discard") {
    if (!recording()) return "not recording: nothing to discard";
    Send(recorder_control_t::COMMAND_DISCARD);
  } else if (action == "cancel") {
    if (!start_at_utime_) return "no countdown to cancel";
    start_at_utime_.reset();
  } else {
    return "unknown action '" + action + "' (start, keep, redo, discard, cancel)";
  }
  return "";
}

void RecordingControl::OnStatus(const recorder_status_t& status) { status_ = status; }

std::vector<recorder_control_t> RecordingControl::TakeDue(int64_t now_utime) {
  if (start_at_utime_ && now_utime >= *start_at_utime_) {
    start_at_utime_.reset();
    Send(recorder_control_t::COMMAND_START);
  }
  std::vector<recorder_control_t> out;
  out.swap(due_);
  return out;
}

RecordingView RecordingControl::View(int64_t now_utime) const {
  RecordingView view;
  view.task = task_;
  if (start_at_utime_) {
    view.countdown_s = std::max(0.0, static_cast<double>(*start_at_utime_ - now_utime) / 1e6);
  }
  if (!status_) return view;
  view.recorder_seen = true;
  view.state = StateName(status_->state);
  view.episode_index = status_->episode_index;
  view.ticks = status_->ticks;
  view.dropped_ticks = status_->dropped_ticks;
  view.elapsed_s = status_->elapsed_s;
  view.path = status_->path;
  view.error = status_->error;
  return view;
}

}  // namespace msact::viewer
