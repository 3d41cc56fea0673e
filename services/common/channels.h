#pragma once

// The wire vocabulary: every LCM channel an msact service publishes or subscribes to, in one
// place, with the message type each carries. Header-only (no runtime), so that every service
// and test names a channel the same way.

#include <cctype>
#include <string>

namespace msact {

/// arm_state_t at 50 Hz: the followers (real arms or the sim), the tick every consumer keys on.
inline constexpr const char* kStateChannel = "ALOHA_STATE";
/// arm_state_t: the leader arms a person moves during teleoperation.
inline constexpr const char* kLeaderStateChannel = "ALOHA_LEADER_STATE";
/// arm_command_t: joint targets for the followers (policy, teleop, scripted).
inline constexpr const char* kCommandChannel = "ALOHA_COMMAND";
/// action_chunk_t: a policy's whole K-step prediction, for an arm bridge that executes chunks.
inline constexpr const char* kChunkChannel = "POLICY_CHUNK";
/// attention_points_t: the MSA module's points and their predicted trajectories.
inline constexpr const char* kAttentionChannel = "POLICY_ATTENTION";
/// modality_attention_t: the decoder's cross-attention share per input modality.
inline constexpr const char* kModalityAttentionChannel = "POLICY_MODALITY_ATTENTION";
/// policy_status_t: per-stage latency of the policy, 2 Hz.
inline constexpr const char* kPolicyStatusChannel = "POLICY_STATUS";
/// sim_control_t: reset the sim to a task and seed, switch its step mode.
inline constexpr const char* kSimControlChannel = "SIM_CONTROL";
/// sim_task_status_t: the sim's episode, tick and reward stage, every tick.
inline constexpr const char* kSimTaskStatusChannel = "SIM_TASK_STATUS";
/// recorder_control_t: start, stop, discard an episode.
inline constexpr const char* kRecorderControlChannel = "RECORDER_CONTROL";
/// recorder_status_t: the recorder's state and the last episode's quality, 1 Hz and on change.
inline constexpr const char* kRecorderStatusChannel = "RECORDER_STATUS";
/// service_heartbeat_t: every process's state and counters, 1 Hz.
inline constexpr const char* kHeartbeatChannel = "SERVICE_HEARTBEAT";
/// image_t probes of `msact-stack net-check` between two hosts, and their echoes.
inline constexpr const char* kNetCheckProbeChannel = "MSACT_NET_CHECK";
inline constexpr const char* kNetCheckEchoChannel = "MSACT_NET_CHECK_ECHO";
/// Prefix of the image_t channel of each camera.
inline constexpr const char* kCameraChannelPrefix = "CAMERA_";

/// LCM channel of a camera, e.g. "top" -> "CAMERA_TOP".
inline std::string CameraChannel(const std::string& camera_name) {
  std::string channel = kCameraChannelPrefix;
  for (char c : camera_name)
    channel += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return channel;
}

}  // namespace msact
