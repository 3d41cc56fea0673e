#pragma once

#include <string>

#include "msact/action_chunk_t.hpp"
#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "msact/attention_points_t.hpp"
#include "msact/image_t.hpp"
#include "msact/modality_attention_t.hpp"
#include "msact/policy_status_t.hpp"
#include "msact/recorder_control_t.hpp"
#include "msact/recorder_status_t.hpp"
#include "msact/service_heartbeat_t.hpp"
#include "msact/sim_control_t.hpp"
#include "msact/sim_task_status_t.hpp"

namespace msact {

/// Bounds every decoded message must respect, whatever the service. Services add their own
/// stricter checks (e.g. exactly 14 joints) on top.
struct MessageLimits {
  static constexpr int kMaxJoints = 64;
  static constexpr int kMaxImageSidePx = 8192;
  static constexpr int kMaxChunkSteps = 4096;
  static constexpr int kMaxCameras = 16;
  static constexpr int kMaxPoints = 256;
  static constexpr int kMaxNamedEntries = 1024;  ///< channels, metrics, stages
};

/// Structural validation of decoded messages: array lengths agree with their count fields,
/// counts and sizes lie within MessageLimits, numbers are finite, enum fields hold a known
/// constant, timestamps are non-negative. Pure functions, thread-safe.
///
/// Each returns an empty string when the message is valid, else a short reason.
std::string Validate(const image_t& msg);
std::string Validate(const arm_state_t& msg);
std::string Validate(const arm_command_t& msg);
std::string Validate(const action_chunk_t& msg);
std::string Validate(const attention_points_t& msg);
std::string Validate(const modality_attention_t& msg);
std::string Validate(const policy_status_t& msg);
std::string Validate(const service_heartbeat_t& msg);
std::string Validate(const recorder_control_t& msg);
std::string Validate(const recorder_status_t& msg);
std::string Validate(const sim_control_t& msg);
std::string Validate(const sim_task_status_t& msg);

}  // namespace msact
