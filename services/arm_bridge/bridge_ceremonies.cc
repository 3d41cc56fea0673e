// ArmBridge's ceremonies: the slow moves to the start pose on Start() and to the safe pose on
// Stop(), with torque on and off around them (the loop itself is in bridge.cc).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "services/arm_bridge/bridge.h"
#include "services/common/rate_loop.h"

namespace msact::arm_bridge {
namespace {

constexpr int kGripper = static_cast<int>(aloha::ArmJoint::kGripper);
// A ceremony waits up to this many ticks for the servos to reach its last goal.
constexpr int kSettleTicks = 50;
constexpr double kSettledRad = 0.01;
constexpr double kSettledGripper = 0.02;

}  // namespace

void ArmBridge::MoveSlowly(
    const std::vector<std::pair<ArmInterface*, std::array<double, 7>>>& targets,
    const std::string& what, const StopPredicate& should_stop) {
  phase_detail_ = what;
  ReadArms();
  std::vector<std::array<double, 7>> starts;
  double duration_s = options_.ceremony_min_duration_s;
  for (const auto& [arm, target] : targets) {
    starts.push_back(CommandUnits(*arm));
    for (int j = 0; j < aloha::kJointsPerArm; ++j) {
      duration_s = std::max(duration_s,
                            std::abs(target[j] - starts.back()[j]) / options_.ceremony_speed_rad_s);
    }
  }
  const int steps = static_cast<int>(std::ceil(duration_s * 1e6 / aloha::kControlPeriodUs));
  spdlog::info("{} ({:.1f} s)", what, duration_s);
  RateLoop loop(aloha::kControlPeriodUs, clock_);
  loop.Start();
  for (int step = 1; step <= steps; ++step) {
    if (StopRequested(should_stop)) return;
    loop.Wait();
    ReadArms();
    PublishStates();
    node_->HandleFor(0);
    const double s = static_cast<double>(step) / steps;
    const double blend = s * s * (3.0 - 2.0 * s);  // smooth start and stop
    for (size_t i = 0; i < targets.size(); ++i) {
      ArmInterface* arm = targets[i].first;
      if (arm->faulted()) continue;
      std::array<double, 7> goal{};
      for (int j = 0; j < aloha::kJointsPerArm; ++j) {
        goal[j] = starts[i][j] + blend * (targets[i].second[j] - starts[i][j]);
      }
      arm->Write(goal);
    }
  }
  // Let the servos catch up with the last goal before anyone relies on the pose (or turns the
  // torque off: the arms have no brakes).
  for (int tick = 0; tick < kSettleTicks; ++tick) {
    bool settled = true;
    for (const auto& [arm, target] : targets) {
      const std::array<double, 7> now = CommandUnits(*arm);
      for (int j = 0; j < aloha::kJointsPerArm; ++j) {
        const double tolerance = aloha::IsGripper(j) ? kSettledGripper : kSettledRad;
        settled = settled && (arm->faulted() || std::abs(now[j] - target[j]) <= tolerance);
      }
    }
    if (settled) break;
    loop.Wait();
    ReadArms();
    PublishStates();
    node_->HandleFor(0);
  }
}

void ArmBridge::Start(const StopPredicate& should_stop) {
  node_->SetState(service_heartbeat_t::STATE_STARTING, "configuring the arms");
  for (ArmInterface* arm : ActiveArms()) {
    if (!arm->Configure()) throw BridgeError(arm->last_error());
    for (const std::string& warning : arm->warnings()) spdlog::warn("{}", warning);
    if (arm->faulted()) spdlog::error("{}", arm->fault());
  }
  if (options_.mode != BridgeMode::kPassive) {
    std::vector<ArmInterface*> powered(followers_.begin(), followers_.end());
    if (options_.mode == BridgeMode::kTeleop)
      powered.insert(powered.end(), leaders_.begin(), leaders_.end());
    for (ArmInterface* arm : powered) {
      if (arm->faulted()) continue;
      if (!arm->Activate()) throw BridgeError(arm->last_error());
    }
    if (options_.ceremonies) {
      std::vector<std::pair<ArmInterface*, std::array<double, 7>>> targets;
      for (ArmInterface* arm : powered) {
        const int side = arm == followers_[1] || arm == leaders_[1] ? 1 : 0;
        std::array<double, 7> pose = OneArm(robot_->start_pose, static_cast<aloha::Side>(side));
        pose[kGripper] = arm->codec().spec().gripper_rest;
        targets.emplace_back(arm, pose);
      }
      MoveSlowly(targets, "moving to the start pose", should_stop);
    }
    if (options_.mode == BridgeMode::kTeleop) {
      for (ArmInterface* leader : leaders_) {  // the operator moves them
        if (!leader->Deactivate()) {
          spdlog::warn("{}: torque off failed: {}", leader->name(), leader->last_error());
        }
      }
    }
  }
  ReadArms();
  gate_.Arm(FollowerCommandUnits());
  ready_ = true;
  phase_detail_.clear();
  node_->SetState(service_heartbeat_t::STATE_RUNNING);
  UpdateMetrics();
  spdlog::info("arm bridge running in {} mode", BridgeModeName(options_.mode));
}

void ArmBridge::Stop() {
  ready_ = false;
  if (options_.mode == BridgeMode::kPassive) return;
  node_->SetState(service_heartbeat_t::STATE_STOPPING, "moving to the safe pose");
  std::vector<ArmInterface*> parked;
  for (ArmInterface* arm : followers_) parked.push_back(arm);
  if (options_.park_leaders) {
    for (ArmInterface* leader : leaders_) {
      if (leader != nullptr && !leader->faulted() && (leader->active() || leader->Activate())) {
        parked.push_back(leader);
      }
    }
  }
  if (options_.ceremonies) {
    std::vector<std::pair<ArmInterface*, std::array<double, 7>>> targets;
    for (ArmInterface* arm : parked) {
      if (!arm->faulted() && arm->active())
        targets.emplace_back(arm, arm->codec().spec().safe_pose);
    }
    // The shut-down move runs to its end, whatever asks the process to stop.
    MoveSlowly(targets, "shutting down: moving to the safe pose", {});
  }
  if (!options_.torque_off_on_exit) return;
  for (ArmInterface* arm : parked) {
    if (arm->faulted()) {
      spdlog::warn("{} is faulted and was not parked: left holding with torque on", arm->name());
      continue;
    }
    // An arm whose torque could not be turned off is still holding: the operator must know
    // before touching it.
    if (arm->active() && !arm->Deactivate()) {
      spdlog::error("{}: torque off failed at shutdown, the arm may still hold: {}", arm->name(),
                    arm->last_error());
    }
  }
  UpdateMetrics();
}

}  // namespace msact::arm_bridge
