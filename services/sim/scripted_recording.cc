#include "services/sim/scripted_recording.h"

#include "services/sim/scripted_demo.h"

namespace msact::sim {

ScriptedRecorder::ScriptedRecorder(const ScriptedRecordingConfig& config, const RobotConfig& robot)
    : config_(config),
      robot_(robot),
      sim_(std::make_unique<AlohaSim>(SceneSource{}, config.task, robot)),
      renderer_(std::make_unique<OffscreenRenderer>(sim_->model(), config.image_width_px,
                                                    config.image_height_px, config.msaa_samples)) {
  for (const auto& name : config.cameras) {
    const int id = sim_->CameraId(name);
    if (id < 0) throw std::invalid_argument("the scene has no camera '" + name + "'");
    camera_ids_.push_back(id);
  }
}

int ScriptedRecorder::Record(uint64_t seed, const std::string& path) {
  const std::vector<JointCommand> commands =
      ScriptedJointTrajectory(config_.task, seed, robot_, config_.episode_ticks);
  EpisodeLayout layout;
  layout.camera_names = config_.cameras;
  layout.image_height = config_.image_height_px;
  layout.image_width = config_.image_width_px;
  layout.num_joints = aloha::kNumJoints;
  layout.storage = config_.storage;
  EpisodeMetadata metadata;
  metadata.sim = true;
  metadata.task = TaskName(config_.task);
  metadata.robot_config_json = robot_.ToJson();
  EpisodeWriter writer(path, layout, metadata);

  std::vector<Image> frames(camera_ids_.size());
  std::array<float, aloha::kNumJoints> qpos{}, qvel{}, effort{}, action{};
  // Timestamps on the sim clock: 20 ms per tick from zero.
  const int max_stage = ReplayJointTrajectory(
      sim_.get(), seed, commands,
      [&](int64_t tick, const RigState& observation, const JointCommand& command) {
        EpisodeTick row;
        row.utime = tick * aloha::kControlPeriodUs;
        for (int j = 0; j < aloha::kNumJoints; ++j) {
          qpos[j] = static_cast<float>(observation.position[j]);
          qvel[j] = static_cast<float>(observation.velocity[j]);
          effort[j] = static_cast<float>(observation.effort[j]);
          action[j] = static_cast<float>(command[j]);
        }
        row.qpos = qpos.data();
        row.qvel = qvel.data();
        row.effort = effort.data();
        row.action = action.data();
        for (size_t c = 0; c < camera_ids_.size(); ++c) {
          renderer_->Render(sim_->data(), camera_ids_[c], config_.image_width_px,
                            config_.image_height_px, &frames[c]);
          row.frames.push_back(
              {frames[c].data.data(), frames[c].data.size(), false, row.utime, false});
        }
        writer.Append(row);
      });
  metadata.numbers["scripted_success"] = max_stage == kMaxRewardStage ? 1 : 0;
  metadata.numbers["max_reward_stage"] = max_stage;
  metadata.numbers["seed"] = static_cast<double>(seed);
  writer.Close(&metadata);
  return max_stage;
}

}  // namespace msact::sim
