#pragma once

#include <memory>
#include <string>
#include <vector>

#include "services/common/episode_io.h"
#include "services/common/robot_spec.h"
#include "services/sim/aloha_sim.h"
#include "services/sim/offscreen_renderer.h"
#include "services/sim/scripted_policy.h"

namespace msact::sim {

/// What `msact-sim record-scripted` writes.
struct ScriptedRecordingConfig {
  TaskId task = TaskId::kTransferCube;
  std::vector<std::string> cameras = {"top"};
  int image_width_px = 640;
  int image_height_px = 480;
  int msaa_samples = -1;  ///< anti-aliasing samples; -1: the scene's own
  ImageStorage storage = ImageStorage::kRaw;
  int episode_ticks = ScriptedTrajectory::kEpisodeTicks;
};

/// Writes ACT-format scripted demonstrations: for each seed, ACT's two passes (end-effector
/// waypoints in the mocap scene, then the joint trajectory replayed in the joint scene while
/// the cameras render), one episode file per seed with `sim` = true and the outcome stored as
/// attributes `scripted_success` (0/1), `max_reward_stage` and `seed` — failed episodes are
/// written too, flagged, never silently mixed in.
///
/// Owns a simulator and an EGL renderer: single-threaded, use on the creating thread.
class ScriptedRecorder {
 public:
  /// @throws SceneError, RenderError, std::invalid_argument for an unknown camera.
  ScriptedRecorder(const ScriptedRecordingConfig& config, const RobotConfig& robot);
  /// Records episode `seed` to `path`; returns its highest reward stage.
  /// @throws EpisodeWriteError.
  int Record(uint64_t seed, const std::string& path);

 private:
  ScriptedRecordingConfig config_;
  RobotConfig robot_;
  std::unique_ptr<AlohaSim> sim_;
  std::unique_ptr<OffscreenRenderer> renderer_;
  std::vector<int> camera_ids_;
};

}  // namespace msact::sim
