#include "services/common/message_validation.h"

#include <cmath>
#include <vector>

namespace msact {
namespace {

// Accumulates the first failure; later checks are skipped once one fails.
class Checker {
 public:
  Checker& Require(bool condition, const char* reason) {
    if (reason_.empty() && !condition) reason_ = reason;
    return *this;
  }
  template <typename T>
  Checker& Length(const std::vector<T>& values, int64_t count, const char* field) {
    if (reason_.empty() && static_cast<int64_t>(values.size()) != count) {
      reason_ = std::string(field) + " length disagrees with its count field";
    }
    return *this;
  }
  template <typename T>
  Checker& Finite(const std::vector<T>& values, const char* field) {
    for (const T& v : values) {
      if (!std::isfinite(v)) return Fail(field, " holds NaN or Inf");
    }
    return *this;
  }
  Checker& Finite(double value, const char* field) {
    return std::isfinite(value) ? *this : Fail(field, " is NaN or Inf");
  }
  Checker& InRange(int64_t value, int64_t lo, int64_t hi, const char* field) {
    return (value >= lo && value <= hi) ? *this : Fail(field, " out of range");
  }
  Checker& Header(int64_t utime, int64_t seq) {
    Require(utime >= 0, "utime is negative");
    return Require(seq >= 0, "seq is negative");
  }
  std::string reason() const { return reason_; }

 private:
  Checker& Fail(const char* field, const char* what) {
    if (reason_.empty()) reason_ = std::string(field) + what;
    return *this;
  }
  std::string reason_;
};

// Nested LCM arrays arrive as vectors of vectors: every level must have its declared length.
template <typename T>
bool NestedLengths(const std::vector<std::vector<T>>& values, int64_t outer, int64_t inner) {
  if (static_cast<int64_t>(values.size()) != outer) return false;
  for (const auto& row : values) {
    if (static_cast<int64_t>(row.size()) != inner) return false;
  }
  return true;
}

template <typename T>
bool NestedFinite(const std::vector<std::vector<T>>& values) {
  for (const auto& row : values) {
    for (const T& v : row) {
      if (!std::isfinite(v)) return false;
    }
  }
  return true;
}

using Limits = MessageLimits;

}  // namespace

std::string Validate(const image_t& msg) {
  Checker check;
  check.Header(msg.utime, msg.seq)
      .InRange(msg.width, 1, Limits::kMaxImageSidePx, "width")
      .InRange(msg.height, 1, Limits::kMaxImageSidePx, "height")
      .InRange(msg.pixel_format, image_t::PIXEL_FORMAT_RGB8, image_t::PIXEL_FORMAT_JPEG,
               "pixel_format")
      .Length(msg.data, msg.size, "data")
      .Require(msg.size > 0, "empty image");
  if (!check.reason().empty()) return check.reason();
  if (msg.pixel_format == image_t::PIXEL_FORMAT_JPEG) {
    return check
        .Require(msg.size >= 4 && msg.data[0] == 0xFF && msg.data[1] == 0xD8,
                 "JPEG data does not start with an SOI marker")
        .reason();
  }
  // In 64 bits: row_stride * (height - 1) of two int32 fields wraps in 32 (a stride of
  // 36,092,163 made a 581-byte 120x160 frame "fit", and readers ran off the buffer).
  const int64_t channels = msg.pixel_format == image_t::PIXEL_FORMAT_GRAY8 ? 1 : 3;
  const int64_t packed = int64_t{msg.width} * channels;
  const int64_t stride = msg.row_stride;
  return check.Require(stride >= packed, "row_stride smaller than a row")
      .Require(stride <= msg.size, "row_stride larger than the data")
      .Require(int64_t{msg.size} >= stride * (int64_t{msg.height} - 1) + packed,
               "raw image data shorter than height rows")
      .reason();
}

std::string Validate(const arm_state_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.num_joints, 1, Limits::kMaxJoints, "num_joints")
      .Length(msg.joint_names, msg.num_joints, "joint_names")
      .Length(msg.position, msg.num_joints, "position")
      .Length(msg.velocity, msg.num_joints, "velocity")
      .Length(msg.effort, msg.num_joints, "effort")
      .Finite(msg.position, "position")
      .Finite(msg.velocity, "velocity")
      .Finite(msg.effort, "effort")
      .InRange(msg.status, arm_state_t::STATUS_OK, arm_state_t::STATUS_FAULT, "status")
      .reason();
}

std::string Validate(const arm_command_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.num_joints, 1, Limits::kMaxJoints, "num_joints")
      .Length(msg.position, msg.num_joints, "position")
      .Finite(msg.position, "position")
      .Require(msg.auth_size == 0 || msg.auth_size == 32, "auth_size must be 0 or 32")
      .Length(msg.auth, msg.auth_size, "auth")
      .reason();
}

std::string Validate(const action_chunk_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.num_steps, 1, Limits::kMaxChunkSteps, "num_steps")
      .InRange(msg.num_joints, 1, Limits::kMaxJoints, "num_joints")
      .Require(msg.step_period_us > 0, "step_period_us must be positive")
      .Require(NestedLengths(msg.actions, msg.num_steps, msg.num_joints),
               "actions shape disagrees with num_steps x num_joints")
      .Require(NestedFinite(msg.actions), "actions hold NaN or Inf")
      .reason();
}

std::string Validate(const modality_attention_t& msg) {
  Checker check;
  check.Header(msg.utime, msg.seq)
      .InRange(msg.num_modalities, 0, 16, "num_modalities")
      .Length(msg.modality_names, msg.num_modalities, "modality_names")
      .Length(msg.token_counts, msg.num_modalities, "token_counts")
      .Length(msg.intensity, msg.num_modalities, "intensity");
  if (!check.reason().empty()) return check.reason();
  for (int m = 0; m < msg.num_modalities; ++m) {
    check.Require(msg.token_counts[m] > 0, "token_counts must be positive")
        .Require(std::isfinite(msg.intensity[m]) && msg.intensity[m] >= 0,
                 "intensity must be finite and not negative");
  }
  return check.reason();
}

std::string Validate(const attention_points_t& msg) {
  Checker check;
  check.Header(msg.utime, msg.seq)
      .InRange(msg.num_cameras, 0, Limits::kMaxCameras, "num_cameras")
      .InRange(msg.num_points, 0, Limits::kMaxPoints, "num_points")
      .InRange(msg.num_future_steps, 0, Limits::kMaxChunkSteps, "num_future_steps")
      .Length(msg.camera_names, msg.num_cameras, "camera_names")
      .Length(msg.image_width, msg.num_cameras, "image_width")
      .Length(msg.image_height, msg.num_cameras, "image_height")
      .Length(msg.frame_utime, msg.num_cameras, "frame_utime")
      .Require(msg.points_xy.size() == static_cast<size_t>(msg.num_cameras) &&
                   msg.points_px.size() == static_cast<size_t>(msg.num_cameras) &&
                   msg.future_xy.size() == static_cast<size_t>(msg.num_cameras),
               "point arrays disagree with num_cameras");
  if (!check.reason().empty()) return check.reason();
  for (int c = 0; c < msg.num_cameras; ++c) {
    check
        .Require(NestedLengths(msg.points_xy[c], msg.num_points, 2) &&
                     NestedLengths(msg.points_px[c], msg.num_points, 2),
                 "points shape disagrees with num_points")
        .Require(NestedFinite(msg.points_xy[c]) && NestedFinite(msg.points_px[c]),
                 "points hold NaN or Inf")
        .Require(msg.future_xy[c].size() == static_cast<size_t>(msg.num_future_steps),
                 "future_xy disagrees with num_future_steps");
    if (!check.reason().empty()) return check.reason();
    for (const auto& step : msg.future_xy[c]) {
      check.Require(NestedLengths(step, msg.num_points, 2), "future_xy shape disagrees")
          .Require(NestedFinite(step), "future_xy holds NaN or Inf");
    }
  }
  return check.reason();
}

std::string Validate(const policy_status_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.num_stages, 0, Limits::kMaxNamedEntries, "num_stages")
      .Length(msg.stage_names, msg.num_stages, "stage_names")
      .Length(msg.stage_mean_ms, msg.num_stages, "stage_mean_ms")
      .Length(msg.stage_p99_ms, msg.num_stages, "stage_p99_ms")
      .Finite(msg.stage_mean_ms, "stage_mean_ms")
      .Finite(msg.stage_p99_ms, "stage_p99_ms")
      .Finite(msg.end_to_end_mean_ms, "end_to_end_mean_ms")
      .Finite(msg.end_to_end_p99_ms, "end_to_end_p99_ms")
      .reason();
}

std::string Validate(const service_heartbeat_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.state, service_heartbeat_t::STATE_STARTING, service_heartbeat_t::STATE_ERROR,
               "state")
      .InRange(msg.num_channels, 0, Limits::kMaxNamedEntries, "num_channels")
      .Length(msg.channel_names, msg.num_channels, "channel_names")
      .Length(msg.channel_received, msg.num_channels, "channel_received")
      .Length(msg.channel_dropped, msg.num_channels, "channel_dropped")
      .Length(msg.channel_invalid, msg.num_channels, "channel_invalid")
      .InRange(msg.num_metrics, 0, Limits::kMaxNamedEntries, "num_metrics")
      .Length(msg.metric_names, msg.num_metrics, "metric_names")
      .Length(msg.metric_values, msg.num_metrics, "metric_values")
      .Finite(msg.metric_values, "metric_values")
      .reason();
}

std::string Validate(const recorder_control_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.command, recorder_control_t::COMMAND_START, recorder_control_t::COMMAND_DISCARD,
               "command")
      .Require(msg.episode_index >= -1, "episode_index must be >= -1")
      .Finite(msg.duration_s, "duration_s")
      .Require(msg.duration_s >= 0, "duration_s is negative")
      .reason();
}

std::string Validate(const recorder_status_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.state, recorder_status_t::STATE_IDLE, recorder_status_t::STATE_ERROR, "state")
      .Finite(msg.elapsed_s, "elapsed_s")
      .reason();
}

std::string Validate(const sim_control_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.command, sim_control_t::COMMAND_RESET, sim_control_t::COMMAND_SET_STEP_MODE,
               "command")
      .InRange(msg.step_mode, sim_control_t::STEP_MODE_REALTIME, sim_control_t::STEP_MODE_FAST,
               "step_mode")
      .reason();
}

std::string Validate(const sim_task_status_t& msg) {
  return Checker()
      .Header(msg.utime, msg.seq)
      .InRange(msg.reward_stage, 0, 4, "reward_stage")
      .InRange(msg.max_reward_stage, 0, 4, "max_reward_stage")
      .InRange(msg.step_mode, sim_control_t::STEP_MODE_REALTIME, sim_control_t::STEP_MODE_FAST,
               "step_mode")
      .reason();
}

}  // namespace msact
