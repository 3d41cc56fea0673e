#include "services/recorder/recorder.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "services/common/channels.h"
#include "services/common/episode_files.h"

namespace msact::recorder {
namespace {

constexpr long long kDiskFullBytes = 16LL << 20;

// HDF5 reports a failed write as its whole error stack, often once per chunk; keep the first
// clause and the operating system's reason ("No space left on device").
std::string ConciseError(const std::string& what) {
  std::string concise = what.substr(0, what.find("; "));
  const std::string marker = "error message = '";
  const size_t start = what.find(marker);
  if (start != std::string::npos) {
    const size_t end = what.find('\'', start + marker.size());
    concise += " (" + what.substr(start + marker.size(), end - start - marker.size()) + ")";
  }
  return concise;
}

}  // namespace

namespace {

TickAlignmentConfig AlignmentFor(const RecorderConfig& config) {
  TickAlignmentConfig alignment = config.alignment;
  // Decoded on arrival wherever the writer would decode them (raw storage; ALOHA's colours
  // re-encode a camera's JPEG): a frame whose body is corrupt is then one rejected frame, not
  // a failed episode.
  alignment.decode_jpeg =
      config.storage == ImageStorage::kRaw || config.jpeg_colour == JpegColour::kAloha;
  return alignment;
}

}  // namespace

Recorder::Recorder(const RecorderConfig& config)
    : config_(config), assembler_(AlignmentFor(config)) {}

Recorder::~Recorder() {
  // An episode still open at exit (shutdown without Stop) is finished, not lost.
  if (state_ == State::kRecording) Stop();
}

void Recorder::Reject(const std::string& channel, const std::string& reason, int64_t now_utime) {
  ++rejected_;
  int64_t suppressed = 0;
  if (reject_log_.ShouldLog(now_utime, &suppressed)) {
    spdlog::warn("rejected message on {}: {} ({} similar suppressed)", channel, reason, suppressed);
  }
}

void Recorder::OnState(const arm_state_t& state, int64_t recv_utime, int64_t seq_gap) {
  std::string error;
  std::optional<AssembledTick> finished = assembler_.AddState(state, recv_utime, &error);
  if (!error.empty()) {
    Reject(kStateChannel, error, recv_utime);
    return;
  }
  if (state_ == State::kRecording && seq_gap > 0) meter_->AddStateSeqGap(seq_gap);
  if (state_ == State::kRecording && finished && finished->utime >= first_utime_) {
    AppendTick(*finished);
  }
  if (state_ == State::kStartPending && assembler_.AllCamerasSeen()) OpenEpisode(state.utime);
}

void Recorder::OnCommand(const arm_command_t& command, int64_t recv_utime) {
  std::string error;
  if (!assembler_.AddCommand(command, recv_utime, &error)) {
    Reject(kCommandChannel, error, recv_utime);
  }
}

void Recorder::OnLeaderState(const arm_state_t& state) {
  std::string error;
  if (!assembler_.AddLeaderState(state, &error)) Reject(kLeaderStateChannel, error, state.utime);
}

void Recorder::OnFrame(int camera_index, const image_t& image, int64_t recv_utime) {
  std::string error;
  if (!assembler_.AddFrame(camera_index, image, recv_utime, &error)) {
    Reject(config_.alignment.camera_names[camera_index], error, recv_utime);
  }
}

bool Recorder::Start(const EpisodeRequest& request, std::string* error) {
  if (state_ == State::kRecording || state_ == State::kStartPending) {
    *error = "episode " + std::to_string(index_) + " is still being recorded";
    return false;
  }
  std::error_code fs_error;
  std::filesystem::create_directories(config_.out_dir, fs_error);
  if (fs_error) {
    *error = "cannot create " + config_.out_dir + ": " + fs_error.message();
    return false;
  }
  const int64_t index = request.index >= 0 ? request.index : NextEpisodeIndex(config_.out_dir);
  if (index > kMaxEpisodeIndex) {
    *error = "episode index " + std::to_string(index) + " is beyond " +
             std::to_string(kMaxEpisodeIndex) +
             (request.index >= 0 ? "" : " (after the highest file in " + config_.out_dir + ")");
    return false;
  }
  for (const auto& entry : ListEpisodeFiles(config_.out_dir)) {
    if (entry.index == index) {
      *error = entry.path + " already exists";
      return false;
    }
  }
  request_ = request;
  index_ = static_cast<int>(index);
  path_ = EpisodePath(config_.out_dir, index);
  error_.clear();
  state_ = State::kStartPending;
  return true;
}

std::string Recorder::PendingReason() const {
  if (state_ != State::kStartPending) return "";
  std::string missing;
  const auto& cameras = config_.alignment.camera_names;
  for (const std::string& name : assembler_.MissingCameras()) {
    const int c =
        static_cast<int>(std::find(cameras.begin(), cameras.end(), name) - cameras.begin());
    const std::string& rejection = assembler_.last_rejection(c);
    missing += (missing.empty() ? "" : ", ") + name +
               (rejection.empty() ? "" : " (its last frame was rejected: " + rejection + ")");
  }
  return missing.empty() ? "waiting for the next ALOHA_STATE" : "waiting for cameras: " + missing;
}

void Recorder::OpenEpisode(int64_t first_utime) {
  const auto& cameras = config_.alignment.camera_names;
  EpisodeLayout layout;
  layout.camera_names = cameras;
  layout.num_joints = config_.alignment.num_joints;
  layout.storage = config_.storage;
  layout.jpeg_quality = config_.jpeg_quality;
  layout.jpeg_colour = config_.jpeg_colour;
  layout.image_width = config_.alignment.image_width_px;
  layout.image_height = config_.alignment.image_height_px;
  try {
    writer_ = std::make_unique<EpisodeWriter>(path_, layout, BaseMetadata(),
                                              config_.flush_interval_ticks);
  } catch (const EpisodeWriteError& write_error) {
    writer_.reset();
    FailEpisode(write_error.what());
    return;
  }
  meter_ = std::make_unique<QualityMeter>(cameras);
  late_at_start_.clear();
  for (size_t c = 0; c < cameras.size(); ++c) {
    late_at_start_.push_back(assembler_.camera_counters(c).late);
  }
  first_utime_ = first_utime;
  last_utime_ = first_utime;
  dropped_ticks_ = 0;
  state_ = State::kRecording;
  spdlog::info("recording episode {} to {}", index_, path_);
}

EpisodeMetadata Recorder::BaseMetadata() const {
  EpisodeMetadata metadata;
  metadata.sim = config_.sim;
  metadata.task = request_.task.empty() ? config_.default_task : request_.task;
  metadata.robot_config_json = config_.robot_config_json;
  if (!config_.source.empty()) metadata.text["msact_recorded_from"] = config_.source;
  return metadata;
}

void Recorder::AppendTick(const AssembledTick& tick) {
  EpisodeTick out;
  out.utime = tick.utime;
  out.qpos = tick.qpos.data();
  out.qvel = tick.qvel.data();
  out.effort = tick.effort.data();
  out.action = tick.action.data();
  std::vector<bool> dropped;
  for (const auto& frame : tick.frames) {
    out.frames.push_back({frame.frame->data.data(), frame.frame->data.size(), frame.frame->is_jpeg,
                          frame.frame->capture_utime, frame.dropped});
    dropped.push_back(frame.dropped);
  }
  try {
    writer_->Append(out);
  } catch (const std::exception& append_error) {
    // EpisodeWriteError (disk) or invalid_argument (a frame the writer cannot store, e.g. a
    // JPEG whose body is corrupt): either way the episode cannot continue consistently.
    FailEpisode(append_error.what());
    return;
  }
  meter_->AddTick(tick.utime, dropped, tick.state_latency_us, tick.command_latency_us,
                  tick.action_stale, tick.action_from_leader);
  last_utime_ = tick.utime;
  for (bool d : dropped) {
    if (d) {
      ++dropped_ticks_;
      break;
    }
  }
  if (request_.num_ticks > 0 && writer_->num_ticks() >= request_.num_ticks) CloseEpisode();
}

void Recorder::Stop() {
  if (state_ == State::kStartPending) {
    state_ = State::kIdle;
    return;
  }
  if (state_ != State::kRecording) return;
  std::optional<AssembledTick> last = assembler_.Finalize();
  if (last && last->utime >= first_utime_) AppendTick(*last);
  if (state_ == State::kRecording) CloseEpisode();
}

void Recorder::Discard() {
  if (state_ == State::kStartPending) {
    state_ = State::kIdle;
    return;
  }
  if (state_ != State::kRecording) return;
  writer_->Discard();
  writer_.reset();
  EpisodeResult result;
  result.index = index_;
  result.path = path_;
  result.report = meter_->report();
  results_.push_back(result);
  state_ = State::kIdle;
  spdlog::info("discarded episode {}", index_);
}

void Recorder::CloseEpisode() {
  EpisodeResult result;
  result.index = index_;
  result.path = path_;
  const auto& cameras = config_.alignment.camera_names;
  for (size_t c = 0; c < cameras.size(); ++c) {
    meter_->SetLateFrames(cameras[c], assembler_.camera_counters(c).late - late_at_start_[c]);
  }
  result.report = meter_->report();
  if (result.report.num_ticks == 0) {
    // Stopped before its first tick: nothing worth a file.
    writer_->Discard();
    writer_.reset();
    results_.push_back(result);
    state_ = State::kIdle;
    return;
  }
  EpisodeMetadata metadata = BaseMetadata();
  result.report.ToMetadata(&metadata);
  try {
    writer_->Close(&metadata);
  } catch (const EpisodeWriteError& close_error) {
    FailEpisode(close_error.what());
    return;
  }
  writer_.reset();
  result.kept = true;
  results_.push_back(result);
  state_ = State::kIdle;
}

void Recorder::FailEpisode(const std::string& what) {
  std::string message = "episode " + std::to_string(index_) + ": " + ConciseError(what);
  const long long free_bytes = FreeBytes(config_.out_dir);
  if (free_bytes >= 0 && free_bytes < kDiskFullBytes) {
    message +=
        " [disk full: " + std::to_string(free_bytes) + " bytes free in " + config_.out_dir + "]";
  }
  EpisodeResult result;
  result.index = index_;
  result.path = path_;
  if (writer_) {
    result.path = writer_->partial_path();
    message += ". The ticks flushed before the failure are kept in " + result.path +
               "; free space and run `msact-recorder repair " + result.path + "`";
    writer_.reset();  // flushes what it can; never renamed, so no corrupt finished file
  }
  if (meter_) result.report = meter_->report();
  result.error = message;
  results_.push_back(result);
  error_ = message;
  state_ = State::kError;
  spdlog::error("{}", message);
}

int64_t Recorder::episode_ticks() const { return writer_ ? writer_->num_ticks() : 0; }

std::optional<EpisodeResult> Recorder::TakeResult() {
  if (results_.empty()) return std::nullopt;
  EpisodeResult result = std::move(results_.front());
  results_.pop_front();
  return result;
}

recorder_status_t Recorder::Status() const {
  recorder_status_t status{};
  switch (state_) {
    case State::kIdle:
      status.state = recorder_status_t::STATE_IDLE;
      break;
    case State::kStartPending:
    case State::kRecording:
      status.state = recorder_status_t::STATE_RECORDING;
      break;
    case State::kError:
      status.state = recorder_status_t::STATE_ERROR;
      break;
  }
  status.episode_index = index_;
  status.ticks = episode_ticks();
  status.dropped_ticks = state_ == State::kRecording ? dropped_ticks_ : 0;
  status.elapsed_s = state_ == State::kRecording ? (last_utime_ - first_utime_) / 1e6 : 0;
  status.path = path_;
  status.error = state_ == State::kError ? error_ : "";
  return status;
}

bool ApplyControl(const recorder_control_t& control, Recorder* recorder, std::string* error) {
  switch (control.command) {
    case recorder_control_t::COMMAND_START: {
      EpisodeRequest request;
      request.index = control.episode_index;
      request.task = control.task;
      request.num_ticks = DurationTicks(control.duration_s, recorder->tick_period_us());
      return recorder->Start(request, error);
    }
    case recorder_control_t::COMMAND_STOP:
      recorder->Stop();
      return true;
    case recorder_control_t::COMMAND_DISCARD:
      recorder->Discard();
      return true;
    default:
      *error = "unknown command " + std::to_string(control.command);
      return false;
  }
}

int64_t DurationTicks(double duration_s, int64_t tick_period_us) {
  if (!(duration_s > 0) || tick_period_us <= 0) return 0;
  // A duration from the network may be any finite double: beyond kMaxTicks llround is undefined.
  const double ticks = std::min(duration_s * 1e6 / static_cast<double>(tick_period_us), kMaxTicks);
  return std::max<int64_t>(1, std::llround(ticks));
}

}  // namespace msact::recorder
