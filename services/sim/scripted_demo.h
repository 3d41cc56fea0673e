#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "services/common/robot_spec.h"
#include "services/sim/aloha_sim.h"
#include "services/sim/scripted_policy.h"

namespace msact::sim {

using JointCommand = std::array<double, aloha::kNumJoints>;

/// Pass 1 of ACT's scripted demonstrations: runs the scripted end-effector policy for episode
/// `seed` in the mocap-welded scene and returns the joint trajectory it produced, one command
/// per tick in ACT's layout: the arm joints as measured, the grippers as commanded (normalised).
/// Deterministic for a seed.
std::vector<JointCommand> ScriptedJointTrajectory(TaskId task, uint64_t seed,
                                                  const RobotConfig& robot,
                                                  int ticks = ScriptedTrajectory::kEpisodeTicks);

/// Called once per tick of a replay, before the command is applied: the observation of the tick
/// and the command answering it.
using ReplayObserver =
    std::function<void(int64_t tick, const RigState& observation, const JointCommand& command)>;

/// Pass 2: resets `sim` (joint-position scene) to `seed` and replays `commands`, one per tick.
/// Returns the highest reward stage reached; success is kMaxRewardStage.
int ReplayJointTrajectory(AlohaSim* sim, uint64_t seed, const std::vector<JointCommand>& commands,
                          const ReplayObserver& observer = nullptr);

}  // namespace msact::sim
