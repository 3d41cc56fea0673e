#include "services/recorder/tick_assembler.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace msact::recorder {
namespace {

constexpr size_t kMaxCommandHistory = 16;

std::vector<float> ToFloats(const std::vector<double>& values) {
  return std::vector<float>(values.begin(), values.end());
}

bool Reject(std::string* error, const std::string& reason) {
  if (error != nullptr) *error = reason;
  return false;
}

}  // namespace

TickAssembler::TickAssembler(const TickAlignmentConfig& config)
    : config_(config),
      cameras_(config.camera_names.size()),
      codec_(std::make_unique<ImageCodec>()) {
  if (config_.camera_names.empty()) throw std::invalid_argument("TickAssembler: no cameras");
  if (config_.frame_history < 2) throw std::invalid_argument("TickAssembler: frame_history < 2");
  if (config_.image_width_px <= 0 || config_.image_height_px <= 0) {
    throw std::invalid_argument("TickAssembler: image size must be positive");
  }
}

std::optional<AssembledTick> TickAssembler::AddState(const arm_state_t& state, int64_t recv_utime,
                                                     std::string* error) {
  if (state.num_joints != config_.num_joints) {
    Reject(error, "state has " + std::to_string(state.num_joints) + " joints, expected " +
                      std::to_string(config_.num_joints));
    return std::nullopt;
  }
  if (state.utime <= last_state_utime_ && ++older_states_in_a_row_ < config_.clock_step_states) {
    Reject(error,
           "state utime " + std::to_string(state.utime) + " is not after the previous state's");
    return std::nullopt;
  }
  // A stamp may run ahead of the wall clock (the sim's lockstep and fast modes stamp sim time),
  // but not leap: compared with the previous state, its clock may not have advanced more than
  // max_state_lead_us beyond the arrival clock.
  if (last_state_utime_ != INT64_MIN && state.utime > last_state_utime_ &&
      (state.utime - last_state_utime_) - (recv_utime - last_state_recv_utime_) >
          config_.max_state_lead_us) {
    Reject(error, "state utime " + std::to_string(state.utime) + " leaps " +
                      std::to_string((state.utime - last_state_utime_) / 1000) +
                      " ms past the previous state in " +
                      std::to_string((recv_utime - last_state_recv_utime_) / 1000) +
                      " ms of arrival time: a clock in the future");
    return std::nullopt;
  }
  // Accepted: in order, or the source's clock stepped back and this is its new timeline.
  older_states_in_a_row_ = 0;
  last_state_utime_ = state.utime;
  last_state_recv_utime_ = recv_utime;
  std::optional<AssembledTick> finished;
  if (pending_) finished = Finish(*pending_);
  PendingState next;
  next.utime = state.utime;
  next.seq = state.seq;
  next.recv_utime = recv_utime;
  next.qpos = ToFloats(state.position);
  next.qvel = ToFloats(state.velocity);
  next.effort = ToFloats(state.effort);
  pending_ = std::move(next);
  return finished;
}

std::optional<AssembledTick> TickAssembler::Finalize() {
  if (!pending_) return std::nullopt;
  AssembledTick tick = Finish(*pending_);
  pending_.reset();
  return tick;
}

bool TickAssembler::AddCommand(const arm_command_t& command, int64_t recv_utime,
                               std::string* error) {
  if (command.num_joints != config_.num_joints) {
    return Reject(error, "command has " + std::to_string(command.num_joints) +
                             " joints, expected " + std::to_string(config_.num_joints));
  }
  commands_.push_back(
      {command.utime, recv_utime, command.observation_utime, ToFloats(command.position)});
  if (commands_.size() > kMaxCommandHistory) commands_.pop_front();
  return true;
}

bool TickAssembler::AddLeaderState(const arm_state_t& state, std::string* error) {
  if (state.num_joints != config_.num_joints) {
    return Reject(error, "leader state has " + std::to_string(state.num_joints) + " joints");
  }
  leader_position_ = ToFloats(state.position);
  leader_utime_ = state.utime;
  return true;
}

bool TickAssembler::AddFrame(int camera_index, const image_t& image, int64_t recv_utime,
                             std::string* error) {
  if (camera_index < 0 || camera_index >= static_cast<int>(cameras_.size())) {
    throw std::out_of_range("TickAssembler::AddFrame: camera index");
  }
  Camera& camera = cameras_[camera_index];
  const auto reject = [&](const std::string& reason) {
    ++camera.counters.invalid;
    camera.last_rejection = reason;
    return Reject(error, reason);
  };
  const bool jpeg_in = image.pixel_format == image_t::PIXEL_FORMAT_JPEG;
  const bool is_jpeg = jpeg_in && !config_.decode_jpeg;
  const int width = config_.image_width_px, height = config_.image_height_px;
  if (image.width != width || image.height != height) {
    return reject("frame is " + std::to_string(image.height) + "x" + std::to_string(image.width) +
                  ", the recorder expects " + std::to_string(height) + "x" + std::to_string(width) +
                  " (--image)");
  }
  if (jpeg_in) {
    try {
      // The header first, so that a JPEG larger than its message claims is never decoded;
      // decoded now when frames are stored raw, so that a corrupt frame is rejected here and
      // never reaches the writer.
      int jpeg_width = 0, jpeg_height = 0;
      codec_->ReadJpegSize(image.data.data(), image.data.size(), &jpeg_width, &jpeg_height);
      if (jpeg_width != width || jpeg_height != height) {
        return reject("JPEG is " + std::to_string(jpeg_height) + "x" + std::to_string(jpeg_width) +
                      ", the message says " + std::to_string(height) + "x" + std::to_string(width));
      }
      if (config_.decode_jpeg) {
        codec_->DecodeJpeg(image.data.data(), image.data.size(), PixelFormat::kRgb8, &converted_);
      }
    } catch (const ImageCodecError& codec_error) {
      // TurboJPEG handles can stay unusable after a failed decode: start a fresh codec.
      codec_ = std::make_unique<ImageCodec>();
      return reject(std::string("undecodable JPEG: ") + codec_error.what());
    }
  }
  camera.last_rejection.clear();

  StoredFrame frame;
  frame.capture_utime = image.utime;
  frame.recv_utime = recv_utime;
  frame.is_jpeg = is_jpeg;
  frame.width = width;
  frame.height = height;
  frame.data = std::move(camera.spare);
  const size_t packed_row = static_cast<size_t>(width) * 3;
  if (is_jpeg) {
    frame.data.assign(image.data.begin(), image.data.end());
  } else if (jpeg_in) {
    frame.data.assign(converted_.data.begin(), converted_.data.end());
  } else if (image.pixel_format == image_t::PIXEL_FORMAT_RGB8) {
    frame.data.resize(packed_row * height);
    for (int y = 0; y < height; ++y) {
      std::memcpy(frame.data.data() + y * packed_row,
                  image.data.data() + static_cast<size_t>(y) * image.row_stride, packed_row);
    }
  } else {
    const ImageView view{width, height, static_cast<PixelFormat>(image.pixel_format),
                         image.row_stride, image.data.data()};
    ConvertPixels(view, PixelFormat::kRgb8, &converted_);
    frame.data.assign(converted_.data.begin(), converted_.data.end());
  }
  ++camera.counters.received;
  if (frame.capture_utime <= camera.last_finished_tick_utime + config_.frame_lead_tolerance_us) {
    ++camera.counters.late;
  }
  // Keep the history sorted by capture time (a delayed frame may arrive after newer ones).
  auto position = std::upper_bound(
      camera.history.begin(), camera.history.end(), frame.capture_utime,
      [](int64_t utime, const StoredFrame& stored) { return utime < stored.capture_utime; });
  camera.history.insert(position, std::move(frame));
  while (static_cast<int>(camera.history.size()) > config_.frame_history) Evict(&camera);
  return true;
}

void TickAssembler::Evict(Camera* camera) {
  // The frame the last tick used stays: a dropped tick repeats it.
  auto victim = camera->history.begin();
  if (victim->capture_utime == camera->last_used_utime) ++victim;
  camera->spare = std::move(victim->data);
  camera->history.erase(victim);
}

bool TickAssembler::AllCamerasSeen() const { return MissingCameras().empty(); }

std::vector<std::string> TickAssembler::MissingCameras() const {
  std::vector<std::string> missing;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (cameras_[c].history.empty()) missing.push_back(config_.camera_names[c]);
  }
  return missing;
}

AssembledTick TickAssembler::Finish(const PendingState& state) {
  AssembledTick tick;
  tick.utime = state.utime;
  tick.seq = state.seq;
  tick.qpos = state.qpos;
  tick.qvel = state.qvel;
  tick.effort = state.effort;
  tick.state_latency_us = state.recv_utime - state.utime;
  ChooseAction(state, &tick);
  for (Camera& camera : cameras_) {
    AssembledTick::Frame out;
    const StoredFrame* candidate = nullptr;
    for (const StoredFrame& frame : camera.history) {
      if (frame.capture_utime <= state.utime + config_.frame_lead_tolerance_us) candidate = &frame;
    }
    if (candidate == nullptr) {
      // Every frame held was captured after this tick: none belongs to it.
      out.frame = camera.history.empty() ? nullptr : &camera.history.front();
      out.dropped = true;
    } else {
      const bool fresh = candidate->capture_utime > camera.last_used_utime &&
                         state.utime - candidate->capture_utime <= config_.max_frame_age_us;
      out.frame = candidate;
      out.dropped = !fresh;
      camera.last_used_utime = candidate->capture_utime;
    }
    camera.last_finished_tick_utime = state.utime;
    tick.frames.push_back(out);
  }
  return tick;
}

void TickAssembler::ChooseAction(const PendingState& state, AssembledTick* tick) {
  const Command* chosen = nullptr;
  for (auto it = commands_.rbegin(); it != commands_.rend() && chosen == nullptr; ++it) {
    if (it->observation_utime == state.utime) chosen = &*it;
  }
  for (auto it = commands_.rbegin(); it != commands_.rend() && chosen == nullptr; ++it) {
    if (it->utime <= state.utime + config_.tick_period_us) chosen = &*it;
  }
  if (chosen != nullptr) {
    tick->action = chosen->position;
    tick->command_latency_us = chosen->recv_utime - state.utime;
    tick->action_stale = state.utime - chosen->utime > config_.max_command_age_us &&
                         chosen->observation_utime != state.utime;
  } else if (leader_position_ &&
             std::abs(state.utime - leader_utime_) <= config_.max_command_age_us) {
    tick->action = *leader_position_;
    tick->action_from_leader = true;
  } else {
    // No command yet: the arm is not being commanded, so it "targets" where it is. Commands
    // only from after this tick: the previous target is still in effect.
    tick->action = commands_.empty() || previous_action_.empty() ? state.qpos : previous_action_;
    tick->action_stale = true;
  }
  previous_action_ = tick->action;
}

}  // namespace msact::recorder
