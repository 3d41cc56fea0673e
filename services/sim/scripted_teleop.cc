#include "services/sim/scripted_teleop.h"

#include "msact/arm_command_t.hpp"
#include "msact/recorder_control_t.hpp"
#include "msact/sim_control_t.hpp"
#include "services/common/channels.h"
#include "services/common/progress.h"

namespace msact::sim {
namespace {
constexpr int64_t kResetRetryUs = 1'000'000;
constexpr int64_t kSilenceLimitUs = 10'000'000;
}  // namespace

ScriptedTeleop::ScriptedTeleop(const ScriptedTeleopConfig& config, const RobotConfig& robot,
                               LcmNode* node)
    : config_(config), robot_(robot), node_(node) {
  node_->Subscribe<arm_state_t>(kStateChannel, [this](const arm_state_t& msg, const ReceiveInfo&) {
    last_state_ = msg;
    have_state_ = true;
  });
  node_->Subscribe<sim_task_status_t>(
      kSimTaskStatusChannel,
      [this](const sim_task_status_t& msg, const ReceiveInfo&) { statuses_.push_back(msg); }, 200);
  node_->SetState(service_heartbeat_t::STATE_RUNNING);
}

bool ScriptedTeleop::ResetSim(uint64_t seed, const StopPredicate& should_stop) {
  sim_control_t control;
  control.utime = node_->clock().NowUtime();
  control.command = sim_control_t::COMMAND_RESET;
  control.task = TaskName(config_.task);
  control.seed = static_cast<int64_t>(seed);
  control.step_mode = 0;
  const int64_t give_up = node_->clock().NowUtime() + kSilenceLimitUs;
  while (!StopRequested(should_stop) && node_->clock().NowUtime() < give_up) {
    node_->Publish(kSimControlChannel, &control);
    statuses_.clear();
    const int64_t retry = node_->clock().NowUtime() + kResetRetryUs;
    while (node_->clock().NowUtime() < retry) {
      node_->HandleFor(20);
      for (const auto& s : statuses_) {
        if (s.episode_seed == static_cast<int64_t>(seed) && s.tick == 0 && have_state_) {
          statuses_.clear();
          statuses_.push_back(s);  // tick 0 still needs its answer
          return true;
        }
      }
      statuses_.clear();
    }
  }
  return false;
}

void ScriptedTeleop::SendRecorderControl(int8_t command) {
  recorder_control_t control;
  control.utime = node_->clock().NowUtime();
  control.command = command;
  control.episode_index = -1;
  control.task = TaskName(config_.task);
  // The recorder ends the episode itself after exactly the episode's ticks: a STOP sent after
  // the last command would race the sim's next observation.
  control.duration_s = config_.episode_ticks * aloha::kControlPeriodUs / 1e6;
  node_->Publish(kRecorderControlChannel, &control);
}

int ScriptedTeleop::Run(const StopPredicate& should_stop) {
  ProgressBar progress("scripted-teleop", config_.episodes, stderr, &node_->clock(), 2.0);
  for (int e = 0; e < config_.episodes && !StopRequested(should_stop); ++e) {
    const uint64_t seed = config_.first_seed + e;
    const std::vector<JointCommand> commands =
        ScriptedJointTrajectory(config_.task, seed, robot_, config_.episode_ticks);
    if (!ResetSim(seed, should_stop)) {
      spdlog::error("the sim did not confirm the reset to seed {}", seed);
      return 1;
    }
    if (config_.control_recorder) {
      // Start recording, then reset once more so the recorder sees the episode from tick 0.
      SendRecorderControl(recorder_control_t::COMMAND_START);
      if (!ResetSim(seed, should_stop)) return 1;
    }
    int64_t next_tick = 0;
    int64_t last_progress_utime = node_->clock().NowUtime();
    while (next_tick < config_.episode_ticks) {
      if (StopRequested(should_stop)) {
        if (config_.control_recorder) SendRecorderControl(recorder_control_t::COMMAND_STOP);
        return 1;
      }
      for (const auto& status : statuses_) {
        if (status.episode_seed != static_cast<int64_t>(seed) || status.tick != next_tick) continue;
        arm_command_t command;
        command.utime = node_->clock().NowUtime();
        command.source = "teleop";
        command.observation_utime = last_state_.utime;
        command.observation_seq = last_state_.seq;
        command.num_joints = aloha::kNumJoints;
        command.position.assign(commands[next_tick].begin(), commands[next_tick].end());
        command.auth_size = 0;
        node_->Publish(kCommandChannel, &command);
        ++next_tick;
        last_progress_utime = command.utime;
      }
      statuses_.clear();
      if (node_->clock().NowUtime() - last_progress_utime > kSilenceLimitUs) {
        spdlog::error("the sim stopped publishing SIM_TASK_STATUS at tick {}", next_tick);
        return 1;
      }
      node_->HandleFor(20);
    }
    progress.Update(e + 1);
  }
  progress.Finish();
  return 0;
}

}  // namespace msact::sim
