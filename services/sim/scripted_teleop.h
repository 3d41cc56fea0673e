#pragma once

#include <cstdint>
#include <vector>

#include "msact/arm_state_t.hpp"
#include "msact/sim_task_status_t.hpp"
#include "services/common/lcm_node.h"
#include "services/common/robot_spec.h"
#include "services/common/stop_predicate.h"
#include "services/sim/scripted_demo.h"

namespace msact::sim {

struct ScriptedTeleopConfig {
  TaskId task = TaskId::kTransferCube;
  uint64_t first_seed = 0;
  int episodes = 1;
  int episode_ticks = ScriptedTrajectory::kEpisodeTicks;
  bool control_recorder = false;  ///< RECORDER_CONTROL start/stop around each episode
};

/// A scripted stand-in for a human teleoperator on the live LCM stack: for each episode it
/// resets the sim (SIM_CONTROL) to the episode's seed, then answers every tick's observation
/// with ACT's scripted joint command on ALOHA_COMMAND (source "teleop"), exactly as the leader
/// arms would, so the recorder records the sim as it records the real rig. With
/// control_recorder it also starts the recorder for each episode (RECORDER_CONTROL START with
/// the episode's duration, so the recorder stops after exactly its ticks).
///
/// Best used with the sim in lockstep or fast mode (in realtime mode, commands that arrive late
/// are held by the sim). The node is borrowed. Single-threaded.
class ScriptedTeleop {
 public:
  ScriptedTeleop(const ScriptedTeleopConfig& config, const RobotConfig& robot, LcmNode* node);
  /// Runs every episode; returns 0, or 1 when the sim stopped answering or `should_stop` cut
  /// the run short.
  int Run(const StopPredicate& should_stop);

 private:
  // Sends a reset and waits until the sim reports tick 0 of `seed` published after it.
  bool ResetSim(uint64_t seed, const StopPredicate& should_stop);
  void SendRecorderControl(int8_t command);

  ScriptedTeleopConfig config_;
  RobotConfig robot_;
  LcmNode* node_;
  arm_state_t last_state_;
  bool have_state_ = false;
  std::vector<sim_task_status_t> statuses_;  // received since the last poll
};

}  // namespace msact::sim
