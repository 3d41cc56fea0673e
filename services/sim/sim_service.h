#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "msact/image_t.hpp"
#include "msact/sim_control_t.hpp"
#include "msact/sim_task_status_t.hpp"
#include "services/arm_control/command_gate.h"
#include "services/arm_control/rejection_log.h"
#include "services/common/clock.h"
#include "services/common/image_codec.h"
#include "services/common/lcm_node.h"
#include "services/common/rate_loop.h"
#include "services/common/robot_spec.h"
#include "services/common/stop_predicate.h"
#include "services/sim/aloha_sim.h"
#include "services/sim/episode_trace.h"
#include "services/sim/evaluation.h"
#include "services/sim/offscreen_renderer.h"

namespace msact::sim {

/// The arm side's command contract as the sim applies it by default: msact-arm-bridge's rules,
/// except that any source may command (in simulation the scripted teleoperator commands the
/// arms as well as the policy; `--command-source` narrows it as on the rig).
arm_control::CommandGateOptions SimGateDefaults();

/// How simulated time advances (values of sim_control_t.STEP_MODE_*).
enum class StepMode : int8_t { kRealtime = 0, kLockstep = 1, kFast = 2 };
StepMode ParseStepMode(const std::string& name);

/// Everything msact-sim's LCM loop needs; filled from flags by main.
struct SimServiceConfig {
  TaskId task = TaskId::kTransferCube;
  std::string scene_file;                      ///< empty: the project's own scene
  std::vector<std::string> cameras = {"top"};  ///< rig names: top, front, left_wrist, right_wrist
  int image_width_px = 640;
  int image_height_px = 480;
  int msaa_samples = -1;  ///< anti-aliasing samples; -1: the scene's own (OffscreenRenderer)
  bool jpeg = false;      ///< publish JPEG instead of raw RGB8
  int jpeg_quality = 90;
  StepMode mode = StepMode::kRealtime;
  int64_t lockstep_timeout_us = 2'000'000;  ///< wait this long for an answer, then hold
  uint64_t seed = 0;
  /// Which ALOHA_COMMAND moves the arms and how: the rules msact-arm-bridge applies, on the
  /// wall clock commanders stamp `utime` with, whatever the step mode.
  arm_control::CommandGateOptions gate = SimGateDefaults();
  /// What the cameras see besides the task, drawn per episode from its seed (evaluation
  /// under the paper's visual disturbances).
  Disturbance disturbance = Disturbance::kNone;
};

/// What one tick did.
struct TickReport {
  bool answered = false;     ///< a valid command for this tick arrived in time
  int64_t response_us = -1;  ///< observation publish -> answering command arrival
};

/// The simulator as an LCM service: a drop-in for camera + arm bridge. Each tick it publishes
/// CAMERA_<NAME> (image_t), ALOHA_STATE (arm_state_t, the 14-joint ACT layout) and
/// SIM_TASK_STATUS, then advances according to the step mode:
///  - realtime: on a 50 Hz wall clock, applying the newest valid command (holding the last one
///    when none arrives); LCM is handled every tick, also when rendering outlasts the period
///    (the heartbeat counts those overruns and reports the achieved rate);
///  - lockstep: only when the command answering this tick (observation_seq = this tick's state
///    seq) arrives, or after lockstep_timeout_us, holding the last command;
///  - fast: at once, applying whatever valid command has arrived.
/// Observations carry the wall-clock time in realtime mode and sim time (20 ms per tick, from
/// the episode's start) in lockstep and fast mode; utimes always increase.
/// ALOHA_COMMAND passes the same arm_control::CommandGate as on the rig: a command the bridge
/// would refuse (foreign source, wrong length, stale, out of order, forged) is refused and
/// counted under the bridge's metric names; joint limits, the step clamp, the start-up guard
/// (after every reset) and the watchdog's HOLDING state are the bridge's too. A tick without a
/// new valid command applies the gate's target again (and counts in held_ticks). SIM_CONTROL
/// resets (task, seed) and switches step mode between ticks.
///
/// The node and clock are borrowed and must outlive the service. Single-threaded: call
/// everything from the thread that owns the LCM node (and the EGL context it creates).
class SimService {
 public:
  /// @throws SceneError, RenderError, std::invalid_argument for an unknown camera.
  SimService(const SimServiceConfig& config, const RobotConfig& robot, LcmNode* node, Clock* clock);

  /// Starts a new episode (the scene is rebuilt when the task changes).
  void Reset(TaskId task, uint64_t seed);
  /// Publishes this tick's observation, waits per step mode, applies the command, steps.
  /// `should_stop` cuts a lockstep wait short (the tick then holds).
  TickReport RunTick(const StopPredicate& should_stop = {});
  /// Runs ticks until `should_stop` says stop.
  void Run(const StopPredicate& should_stop);
  /// Re-publishes the current observation (without stepping) until some process answers it,
  /// so an evaluation does not start before the policy is up. Returns false on timeout or stop.
  bool WaitForResponder(int64_t timeout_us, const StopPredicate& should_stop);
  /// One evaluation episode: Reset(seed), then `ticks` ticks in the current step mode, fewer
  /// when `should_stop` says stop.
  EpisodeOutcome RunEpisode(uint64_t seed, int ticks, const StopPredicate& should_stop);

  /// Records every episode's ticks for the attention analyses while set (borrowed; nullptr
  /// stops recording). Its camera must be one of config.cameras.
  void set_tracer(EpisodeTracer* tracer) { tracer_ = tracer; }

  StepMode mode() const { return mode_; }
  void set_mode(StepMode mode) { mode_ = mode; }
  const AlohaSim& sim() const { return *sim_; }
  int64_t held_ticks() const { return held_ticks_; }
  const arm_control::CommandGate& gate() const { return gate_; }
  /// Lockstep: accepted commands that answered an earlier tick than the one waiting.
  int64_t late_answers() const { return late_answers_; }
  /// SIM_CONTROL messages naming an unknown task, or one the scene cannot hold (a --scene file
  /// without its objects): the sim goes on with the task it has.
  int64_t ignored_controls() const { return ignored_controls_; }
  /// The published state message of the current tick (tests).
  const arm_state_t& last_state() const { return state_msg_; }

 private:
  void BuildSim(TaskId task);
  void PublishObservation();
  void OnCommand(const arm_command_t& msg, const ReceiveInfo& info);
  void OnControl(const sim_control_t& msg, const ReceiveInfo& info);
  void ApplyPendingControl();
  void UpdateMetrics();
  /// [us] the clock the watchdog runs on (see ControlUtime in the .cc).
  int64_t ControlUtime() const;

  SimServiceConfig config_;
  RobotConfig robot_;
  LcmNode* node_;
  Clock* clock_;
  std::unique_ptr<AlohaSim> sim_;
  std::unique_ptr<OffscreenRenderer> renderer_;
  EpisodeTracer* tracer_ = nullptr;
  std::vector<int> camera_ids_;
  std::vector<std::string> camera_channels_;
  ImageCodec codec_;
  Image frame_;
  image_t image_msg_;
  arm_state_t state_msg_;
  StepMode mode_;
  uint64_t seed_ = 0;

  arm_control::CommandGate gate_;
  bool tick_answered_ = false;  // a valid command for this tick arrived (lockstep: its answer)
  int64_t observation_publish_ns_ = 0;
  int64_t command_arrival_ns_ = 0;
  std::optional<sim_control_t> pending_reset_;
  RateLoop realtime_loop_;  // the 50 Hz schedule of realtime mode, restarted by Reset
  // Achieved tick rate over the last second (every mode), for the heartbeat.
  int64_t rate_window_start_ns_ = 0;
  int64_t rate_window_ticks_ = 0;
  int64_t episode_start_utime_ = 0;  // [us] sim time origin of the episode (lockstep, fast)
  int64_t last_capture_utime_ = 0;   // [us] keeps published utimes increasing across resets
  int64_t held_ticks_ = 0;
  int64_t episode_held_ticks_ = 0;
  int64_t late_answers_ = 0;
  int64_t ignored_controls_ = 0;
  arm_control::RejectionLog reject_log_;
  int64_t ticks_ = 0;
};

}  // namespace msact::sim
