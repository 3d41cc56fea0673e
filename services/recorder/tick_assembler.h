#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "msact/image_t.hpp"
#include "services/common/image_codec.h"

namespace msact::recorder {

/// Alignment rules of the recorder: which frames and which command make up one tick.
struct TickAlignmentConfig {
  std::vector<std::string> camera_names;  ///< in episode order, e.g. {"top", "front"}
  /// [px] the size of every camera's frames (ALOHA's 480x640 by default). A frame of another
  /// size is rejected before it is decoded or copied, so a peer cannot resize the episodes or
  /// make the recorder decode a huge JPEG.
  int image_width_px = 640;
  int image_height_px = 480;
  int num_joints = 14;
  /// [us] nominal tick period of the state source (50 Hz).
  int64_t tick_period_us = 20'000;
  /// [us] a frame captured up to this long after the state still belongs to its tick.
  int64_t frame_lead_tolerance_us = 10'000;
  /// [us] a frame captured longer than this before the state is stale: the tick counts it as
  /// a dropped frame.
  int64_t max_frame_age_us = 40'000;
  /// [us] a command computed longer than this before the state is stale (still used: the arm
  /// holds the last command, so it is the target; counted in the report).
  int64_t max_command_age_us = 100'000;
  /// [us] a state whose stamp leaps further than this ahead of the arrival clock since the
  /// previous state is from a broken or hostile clock and is rejected (accepted, it would make
  /// every later real state look old). Sim time running ahead of the wall clock is fine.
  int64_t max_state_lead_us = 2'000'000;
  /// States in a row older than the newest accepted one after which the state source is taken
  /// to have stepped its clock back, and its new timeline is followed (100 ms at 50 Hz).
  int clock_step_states = 5;
  /// Frames kept per camera for alignment (bounded memory).
  int frame_history = 4;
  /// Decode JPEG frames on arrival and keep them as RGB8 (for raw storage: a corrupt frame is
  /// then rejected on arrival). Otherwise JPEG bytes are kept as received, header-checked only.
  bool decode_jpeg = false;
};

/// One camera frame as the recorder keeps it: packed RGB8 (height x width x 3) or the JPEG bytes
/// exactly as received.
struct StoredFrame {
  int64_t capture_utime = 0;  ///< [us since epoch] image_t.utime
  int64_t recv_utime = 0;     ///< [us since epoch]
  bool is_jpeg = false;
  int width = 0;   ///< [px]
  int height = 0;  ///< [px]
  std::vector<uint8_t> data;
};

/// A finished tick: the state, the action answering it and one frame per camera.
/// Frame pointers are borrowed from the TickAssembler and stay valid until its next
/// Add*/Finalize call.
struct AssembledTick {
  int64_t utime = 0;                              ///< [us since epoch] state utime
  int64_t seq = 0;                                ///< state seq
  std::vector<float> qpos, qvel, effort, action;  ///< num_joints each
  struct Frame {
    const StoredFrame* frame = nullptr;  ///< never null once any frame of the camera arrived
    bool dropped = false;                ///< no fresh frame for this tick (missing or stale)
  };
  std::vector<Frame> frames;                  ///< one per camera, config order
  int64_t state_latency_us = 0;               ///< state recv - state utime
  std::optional<int64_t> command_latency_us;  ///< command recv - state utime; none: no command
  bool action_stale = false;                  ///< no command within max_command_age_us of the state
  bool action_from_leader = false;  ///< no command at all: the leader arm's position was used
};

/// Per-camera intake counters of a TickAssembler.
struct CameraIntakeCounters {
  int64_t received = 0;
  int64_t invalid = 0;  ///< not the configured size, undecodable JPEG header
  int64_t late = 0;     ///< arrived after the tick it belonged to was finished
};

/// Turns the asynchronous streams of ALOHA_STATE, ALOHA_COMMAND, ALOHA_LEADER_STATE and
/// CAMERA_* messages into ticks, one per state message, with the same rules whether the messages
/// come live from LCM or from an lcm-logger log.
///
/// Rules: the tick of state k is finished when state k+1 arrives (or Finalize() is called), so
/// frames and commands published just after the state still reach it. Each camera contributes
/// its newest frame captured no later than state.utime + frame_lead_tolerance_us; the frame is
/// fresh when no earlier tick used it and it is at most max_frame_age_us older than the state,
/// otherwise the tick marks the camera dropped and repeats the previous frame. The action is the
/// command answering this state (observation_utime == state.utime) if one arrived, else the
/// newest command computed before the next tick; failing that, the leader's position when it is
/// recent, else the state's own position (no command yet) or the previous action.
///
/// Frames are copied on arrival (raw formats converted to packed RGB8, JPEG kept as bytes or
/// decoded, see decode_jpeg);
/// memory is bounded by frame_history frames per camera. Not thread-safe.
class TickAssembler {
 public:
  explicit TickAssembler(const TickAlignmentConfig& config);

  /// Adds a state. Returns the previous state's tick, now finished, if there was one. States
  /// with a wrong joint count or a utime not after the previous one are rejected: returns
  /// nullopt and sets *error (when given) to the reason.
  std::optional<AssembledTick> AddState(const arm_state_t& state, int64_t recv_utime,
                                        std::string* error = nullptr);
  /// Adds a command / leader state / frame. Return false and set *error on a rejected one.
  bool AddCommand(const arm_command_t& command, int64_t recv_utime, std::string* error = nullptr);
  bool AddLeaderState(const arm_state_t& state, std::string* error = nullptr);
  bool AddFrame(int camera_index, const image_t& image, int64_t recv_utime,
                std::string* error = nullptr);

  /// Finishes the pending tick now (end of an episode), if there is one.
  std::optional<AssembledTick> Finalize();

  /// True when every camera has delivered at least one frame (an episode can start).
  bool AllCamerasSeen() const;
  /// Names of cameras that have not delivered a frame yet.
  std::vector<std::string> MissingCameras() const;
  /// Why the camera's most recent frame was rejected; empty when it was accepted (or none came).
  const std::string& last_rejection(int camera_index) const {
    return cameras_[camera_index].last_rejection;
  }
  bool has_pending_tick() const { return pending_.has_value(); }
  const CameraIntakeCounters& camera_counters(int camera_index) const {
    return cameras_[camera_index].counters;
  }
  const TickAlignmentConfig& config() const { return config_; }

 private:
  struct Command {
    int64_t utime = 0;
    int64_t recv_utime = 0;
    int64_t observation_utime = 0;
    std::vector<float> position;
  };
  struct Camera {
    std::deque<StoredFrame> history;      // sorted by capture_utime
    std::vector<uint8_t> spare;           // recycled buffer of an evicted frame
    int64_t last_used_utime = INT64_MIN;  // capture utime of the frame the last tick used
    int64_t last_finished_tick_utime = INT64_MIN;
    std::string last_rejection;
    CameraIntakeCounters counters;
  };
  struct PendingState {
    int64_t utime = 0;
    int64_t seq = 0;
    int64_t recv_utime = 0;
    std::vector<float> qpos, qvel, effort;
  };

  AssembledTick Finish(const PendingState& state);
  void ChooseAction(const PendingState& state, AssembledTick* tick);
  void Evict(Camera* camera);

  TickAlignmentConfig config_;
  std::vector<Camera> cameras_;
  std::deque<Command> commands_;  // newest last, bounded
  std::optional<std::vector<float>> leader_position_;
  int64_t leader_utime_ = 0;
  std::optional<PendingState> pending_;
  int64_t last_state_utime_ = INT64_MIN;
  int64_t last_state_recv_utime_ = 0;
  int older_states_in_a_row_ = 0;
  std::vector<float> previous_action_;
  std::unique_ptr<ImageCodec> codec_;
  Image converted_;
};

}  // namespace msact::recorder
