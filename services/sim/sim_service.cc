#include "services/sim/sim_service.h"

#include <algorithm>

#include "msact/service_heartbeat_t.hpp"
#include "services/common/channels.h"

namespace msact::sim {

arm_control::CommandGateOptions SimGateDefaults() {
  arm_control::CommandGateOptions options;
  options.filter.allowed_sources.clear();
  return options;
}

StepMode ParseStepMode(const std::string& name) {
  if (name == "realtime") return StepMode::kRealtime;
  if (name == "lockstep") return StepMode::kLockstep;
  if (name == "fast") return StepMode::kFast;
  throw std::invalid_argument("unknown step mode '" + name + "' (realtime, lockstep or fast)");
}

SimService::SimService(const SimServiceConfig& config, const RobotConfig& robot, LcmNode* node,
                       Clock* clock)
    : config_(config),
      robot_(robot),
      node_(node),
      clock_(clock),
      mode_(config.mode),
      gate_(config.gate, &robot_),
      realtime_loop_(aloha::kControlPeriodUs, clock) {
  if (config.image_width_px <= 0 || config.image_height_px <= 0) {
    throw std::invalid_argument("image size must be positive");
  }
  BuildSim(config.task);
  node_->Subscribe<arm_command_t>(
      kCommandChannel,
      [this](const arm_command_t& msg, const ReceiveInfo& info) { OnCommand(msg, info); }, 100);
  node_->Subscribe<sim_control_t>(
      kSimControlChannel,
      [this](const sim_control_t& msg, const ReceiveInfo& info) { OnControl(msg, info); });
  Reset(config.task, config.seed);
  node_->SetState(service_heartbeat_t::STATE_RUNNING);
}

void SimService::BuildSim(TaskId task) {
  // Built aside first: a scene that cannot hold `task` (a --scene file without its objects, or
  // without a camera) leaves the running sim as it was.
  auto sim = std::make_unique<AlohaSim>(
      SceneSource{config_.scene_file, ArmDrive::kJointPosition, config_.disturbance}, task, robot_);
  std::vector<int> camera_ids;
  std::vector<std::string> camera_channels;
  for (const auto& name : config_.cameras) {
    const int id = sim->CameraId(name);
    if (id < 0) throw std::invalid_argument("the scene has no camera '" + name + "'");
    camera_ids.push_back(id);
    camera_channels.push_back(CameraChannel(name));
  }
  // The renderer holds GL resources of the old model: release it before the model goes.
  renderer_.reset();
  sim_ = std::move(sim);
  camera_ids_ = std::move(camera_ids);
  camera_channels_ = std::move(camera_channels);
  if (!camera_ids_.empty()) {
    renderer_ = std::make_unique<OffscreenRenderer>(sim_->model(), config_.image_width_px,
                                                    config_.image_height_px, config_.msaa_samples);
  }
  config_.task = task;
}

void SimService::Reset(TaskId task, uint64_t seed) {
  if (task != config_.task || !sim_) BuildSim(task);
  sim_->Reset(seed);
  seed_ = seed;
  // Like the bridge after its start-up: hold where the arms stand until a first valid command,
  // which passes the start-up guard.
  gate_.Arm(sim_->State().position);
  tick_answered_ = false;
  episode_held_ticks_ = 0;
  realtime_loop_.Start();
  episode_start_utime_ =
      std::max(clock_->NowUtime(), last_capture_utime_ + aloha::kControlPeriodUs);
}

int64_t SimService::ControlUtime() const {
  // The watchdog runs on the time the arms live in: the wall clock in realtime mode, sim time
  // otherwise (a lockstep tick waiting for a slow answer is no silence: the world waits too).
  return mode_ == StepMode::kRealtime
             ? clock_->NowUtime()
             : episode_start_utime_ + sim_->tick() * aloha::kControlPeriodUs;
}

void SimService::OnCommand(const arm_command_t& msg, const ReceiveInfo&) {
  const int64_t now = clock_->NowUtime();
  const std::optional<arm_control::Rejection> rejection = gate_.Offer(msg, now, ControlUtime());
  if (rejection) {
    reject_log_.Report(msg, *rejection, now);
    return;
  }
  // Lockstep waits for the answer to the observation now on the wire. A late answer to an
  // earlier one is still the newest valid command (applied if the awaited answer never comes).
  if (mode_ == StepMode::kLockstep && msg.observation_seq != state_msg_.seq) {
    ++late_answers_;
    return;
  }
  tick_answered_ = true;
  command_arrival_ns_ = clock_->MonotonicNs();
}

void SimService::OnControl(const sim_control_t& msg, const ReceiveInfo&) {
  if (msg.command == sim_control_t::COMMAND_SET_STEP_MODE) {
    mode_ = static_cast<StepMode>(msg.step_mode);
    return;
  }
  if (!msg.task.empty()) {
    try {
      ParseTaskId(msg.task);
    } catch (const std::invalid_argument&) {
      ++ignored_controls_;
      return;
    }
  }
  pending_reset_ = msg;  // applied between ticks, never inside a handler
}

void SimService::ApplyPendingControl() {
  if (!pending_reset_) return;
  const sim_control_t msg = *pending_reset_;
  pending_reset_.reset();
  const TaskId task = msg.task.empty() ? config_.task : ParseTaskId(msg.task);
  try {
    Reset(task, static_cast<uint64_t>(msg.seed));
  } catch (const std::exception& error) {
    // The scene cannot hold that task: the sim goes on with the one it has.
    ++ignored_controls_;
    spdlog::warn("reset to task {} refused: {}", TaskName(task), error.what());
    return;
  }
  spdlog::info("reset: task {} seed {}", TaskName(config_.task), msg.seed);
}

void SimService::PublishObservation() {
  // Frames and state show the same simulated instant, so they carry the same capture time
  // (however long the rendering takes on a loaded host). In realtime mode that is the wall
  // clock; in lockstep and fast mode it is sim time (20 ms per tick from the episode's start),
  // so that consumers see ticks 20 ms apart whatever pace the sim actually runs at.
  const int64_t capture_utime = mode_ == StepMode::kRealtime
                                    ? std::max(clock_->NowUtime(), last_capture_utime_ + 1)
                                    : episode_start_utime_ + sim_->tick() * aloha::kControlPeriodUs;
  last_capture_utime_ = capture_utime;
  // Cameras first: a subscriber that assembles an observation when ALOHA_STATE arrives then
  // already has this tick's frames.
  for (size_t c = 0; c < camera_ids_.size(); ++c) {
    renderer_->Render(sim_->data(), camera_ids_[c], config_.image_width_px, config_.image_height_px,
                      &frame_);
    image_msg_.utime = capture_utime;
    image_msg_.camera_name = config_.cameras[c];
    image_msg_.frame_index = sim_->tick();
    image_msg_.width = frame_.width;
    image_msg_.height = frame_.height;
    if (config_.jpeg) {
      codec_.EncodeJpeg(ImageView::Of(frame_), config_.jpeg_quality, &image_msg_.data);
      image_msg_.pixel_format = image_t::PIXEL_FORMAT_JPEG;
      image_msg_.row_stride = 0;
    } else {
      image_msg_.data = frame_.data;
      image_msg_.pixel_format = image_t::PIXEL_FORMAT_RGB8;
      image_msg_.row_stride = frame_.row_stride();
    }
    image_msg_.size = static_cast<int32_t>(image_msg_.data.size());
    node_->Publish(camera_channels_[c], &image_msg_);
    if (tracer_ != nullptr && config_.cameras[c] == tracer_->camera()) {
      tracer_->OnObservation(*sim_, camera_ids_[c], capture_utime, frame_);
    }
  }
  const RigState state = sim_->State();
  // The watchdog before the state, so that the state published now already says HOLDING.
  gate_.UpdateHold(ControlUtime(), state.position);
  state_msg_.utime = capture_utime;
  state_msg_.num_joints = aloha::kNumJoints;
  state_msg_.joint_names.assign(aloha::JointNames().begin(), aloha::JointNames().end());
  state_msg_.position.assign(state.position.begin(), state.position.end());
  state_msg_.velocity.assign(state.velocity.begin(), state.velocity.end());
  state_msg_.effort.assign(state.effort.begin(), state.effort.end());
  state_msg_.status = gate_.holding() ? arm_state_t::STATUS_HOLDING : arm_state_t::STATUS_OK;
  state_msg_.status_detail = gate_.StatusDetail(ControlUtime());
  node_->Publish(kStateChannel, &state_msg_);
  observation_publish_ns_ = clock_->MonotonicNs();

  sim_task_status_t status;
  status.utime = state_msg_.utime;
  status.task = TaskName(config_.task);
  status.episode_seed = static_cast<int64_t>(seed_);
  status.tick = sim_->tick();
  status.reward_stage = static_cast<int8_t>(sim_->reward_stage());
  status.max_reward_stage = static_cast<int8_t>(sim_->max_reward_stage());
  status.stage_name = StageName(config_.task, sim_->reward_stage());
  status.success = sim_->max_reward_stage() == kMaxRewardStage;
  status.step_mode = static_cast<int8_t>(mode_);
  status.held_ticks = episode_held_ticks_;
  node_->Publish(kSimTaskStatusChannel, &status);
}

TickReport SimService::RunTick(const StopPredicate& should_stop) {
  ApplyPendingControl();
  tick_answered_ = false;
  PublishObservation();
  TickReport report;
  switch (mode_) {
    case StepMode::kLockstep: {
      const int64_t deadline = observation_publish_ns_ + config_.lockstep_timeout_us * 1000;
      while (!tick_answered_ && !pending_reset_ && !StopRequested(should_stop)) {
        const int64_t left_ns = deadline - clock_->MonotonicNs();
        if (left_ns <= 0) break;
        node_->HandleFor(static_cast<int>(std::min<int64_t>(left_ns / 1'000'000 + 1, 100)));
      }
      break;
    }
    case StepMode::kRealtime:
      // After an overrun (slow rendering, a reset) the loop goes on at once, without bursting
      // to catch up, and still takes the commands and controls that arrived.
      realtime_loop_.WaitHandling([this](int timeout_ms) { node_->HandleFor(timeout_ms); });
      break;
    case StepMode::kFast:
      node_->HandleFor(0);
      break;
  }
  if (tick_answered_) {
    report.answered = true;
    report.response_us = (command_arrival_ns_ - observation_publish_ns_) / 1000;
  } else {
    ++held_ticks_;
    ++episode_held_ticks_;
  }
  // Unanswered ticks apply the gate's target again: the last command, or the hold.
  gate_.UpdateHold(ControlUtime(), sim_->State().position);
  const JointVector goal = gate_.Step(gate_.Target());
  sim_->SetCommand(goal.data());
  sim_->Step();
  ++ticks_;
  UpdateMetrics();
  return report;
}

void SimService::UpdateMetrics() {
  const int64_t now_ns = clock_->MonotonicNs();
  ++rate_window_ticks_;
  if (rate_window_start_ns_ == 0) rate_window_start_ns_ = now_ns;
  if (now_ns - rate_window_start_ns_ >= 1'000'000'000) {
    node_->SetMetric("tick_rate_hz", rate_window_ticks_ * 1e9 / (now_ns - rate_window_start_ns_));
    node_->SetMetric("tick_overruns", static_cast<double>(realtime_loop_.stats().overruns));
    rate_window_start_ns_ = now_ns;
    rate_window_ticks_ = 0;
  }
  node_->SetMetric("tick", static_cast<double>(sim_->tick()));
  node_->SetMetric("held_ticks", static_cast<double>(held_ticks_));
  for (const auto& [name, value] : gate_.Metrics(node_->counters(kCommandChannel).invalid)) {
    node_->SetMetric(name, value);
  }
  node_->SetMetric("late_answers", static_cast<double>(late_answers_));
  node_->SetMetric("ignored_controls", static_cast<double>(ignored_controls_));
  node_->SetMetric("reward_stage", sim_->reward_stage());
}

void SimService::Run(const StopPredicate& should_stop) {
  while (!StopRequested(should_stop)) RunTick(should_stop);
}

bool SimService::WaitForResponder(int64_t timeout_us, const StopPredicate& should_stop) {
  const int64_t deadline = clock_->MonotonicNs() + timeout_us * 1000;
  tick_answered_ = false;
  while (!StopRequested(should_stop) && clock_->MonotonicNs() < deadline) {
    PublishObservation();
    const int64_t republish = clock_->MonotonicNs() + 500'000'000;
    while (!tick_answered_ && clock_->MonotonicNs() < std::min(republish, deadline)) {
      node_->HandleFor(50);
    }
    if (tick_answered_) return true;
  }
  return false;
}

EpisodeOutcome SimService::RunEpisode(uint64_t seed, int ticks, const StopPredicate& should_stop) {
  Reset(config_.task, seed);
  if (tracer_ != nullptr) tracer_->BeginEpisode();
  EpisodeOutcome outcome;
  outcome.seed = seed;
  double response_sum_ms = 0;
  for (int t = 0; t < ticks && !StopRequested(should_stop); ++t) {
    const TickReport report = RunTick(should_stop);
    ++outcome.ticks;
    if (report.answered) {
      ++outcome.answered_ticks;
      response_sum_ms += report.response_us / 1000.0;
    }
  }
  outcome.max_stage = sim_->max_reward_stage();
  outcome.mean_response_ms =
      outcome.answered_ticks > 0 ? response_sum_ms / outcome.answered_ticks : 0;
  return outcome;
}

}  // namespace msact::sim
