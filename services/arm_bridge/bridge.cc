#include "services/arm_bridge/bridge.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "services/common/rate_loop.h"

namespace msact::arm_bridge {
namespace {

constexpr std::array<aloha::Side, 2> kSides = {aloha::Side::kLeft, aloha::Side::kRight};
constexpr int kGripper = static_cast<int>(aloha::ArmJoint::kGripper);
constexpr int64_t kObservationHistory = 512;  // ticks of ALOHA_STATE remembered for chunks
constexpr int64_t kRecoveryIntervalNs = 1'000'000'000;
constexpr int kMetricsEveryTicks = 25;
// LCM drops the newest message when a subscription's queue is full; the bridge keeps only the
// newest command itself, so the queue only has to outlast a stall of a few ticks.
constexpr int kCommandQueue = 8;
// Goal writes closer together than this wait for the tick: bounds the bus load a flood of
// (valid) commands could cause.
constexpr int64_t kMinWriteIntervalNs = 1'000'000;

int First(aloha::Side side) { return aloha::JointIndex(side, aloha::ArmJoint::kWaist); }

}  // namespace

bool ParseBridgeMode(const std::string& text, BridgeMode* mode) {
  if (text == "follower") {
    *mode = BridgeMode::kFollower;
  } else if (text == "teleop") {
    *mode = BridgeMode::kTeleop;
  } else if (text == "passive") {
    *mode = BridgeMode::kPassive;
  } else {
    return false;
  }
  return true;
}

const char* BridgeModeName(BridgeMode mode) {
  switch (mode) {
    case BridgeMode::kFollower:
      return "follower";
    case BridgeMode::kTeleop:
      return "teleop";
    case BridgeMode::kPassive:
      return "passive";
  }
  return "unknown";
}

ArmBridge::ArmBridge(const BridgeOptions& options, const RobotConfig* robot,
                     std::array<ArmInterface*, aloha::kNumArms> followers,
                     std::array<ArmInterface*, aloha::kNumArms> leaders, LcmNode* node,
                     Clock* clock)
    : options_(options),
      robot_(robot),
      followers_(followers),
      leaders_(leaders),
      node_(node),
      clock_(clock),
      gate_(options.gate, robot),
      chunks_(options.chunks) {
  for (ArmInterface* arm : followers_) {
    if (arm == nullptr) throw BridgeError("the bridge needs both follower arms");
  }
  if (options_.mode == BridgeMode::kTeleop && (leaders_[0] == nullptr || leaders_[1] == nullptr)) {
    throw BridgeError("teleop needs both leader arms");
  }
  if (options_.accept_chunks && options_.gate.filter.key) {
    throw BridgeError(
        "POLICY_CHUNK carries no authentication: with a command key, send "
        "ALOHA_COMMAND (signed) instead of chunks");
  }
  if (options_.mode == BridgeMode::kFollower) {
    node_->Subscribe<arm_command_t>(
        kCommandChannel,
        [this](const arm_command_t& msg, const ReceiveInfo& info) { OnCommand(msg, info); },
        kCommandQueue);
    if (options_.accept_chunks) {
      node_->Subscribe<action_chunk_t>(
          kChunkChannel,
          [this](const action_chunk_t& msg, const ReceiveInfo& info) { OnChunk(msg, info); }, 4);
    }
  }
  phase_detail_ = "starting";
}

std::vector<ArmInterface*> ArmBridge::ActiveArms() const {
  std::vector<ArmInterface*> arms(followers_.begin(), followers_.end());
  for (ArmInterface* leader : leaders_) {
    if (leader != nullptr) arms.push_back(leader);
  }
  return arms;
}

std::array<double, aloha::kJointsPerArm> ArmBridge::CommandUnits(const ArmInterface& arm) {
  std::array<double, aloha::kJointsPerArm> out = arm.state().joint_rad;
  out[kGripper] = arm.codec().CommandFromJoint(kGripper, out[kGripper]);
  return out;
}

JointVector ArmBridge::FollowerCommandUnits() const {
  JointVector out{};
  for (aloha::Side side : kSides) {
    const auto arm = CommandUnits(*followers_[static_cast<int>(side)]);
    std::copy(arm.begin(), arm.end(), out.begin() + First(side));
  }
  return out;
}

void ArmBridge::ReadArms() {
  // All requests first: each arm has its own adapter, so the buses answer in parallel.
  const std::vector<ArmInterface*> arms = ActiveArms();
  for (ArmInterface* arm : arms) arm->StartRead();
  for (size_t i = 0; i < arms.size(); ++i) {
    const bool was_faulted = arms[i]->faulted();
    // Also after a request that could not be sent: that is a missed read, and enough of them
    // fault the arm (an unplugged adapter must not leave its last state looking current).
    arms[i]->FinishRead();
    if (!was_faulted && arms[i]->faulted()) {
      spdlog::error("{} (holding: no goal writes until it recovers)", arms[i]->fault());
    }
  }
}

void ArmBridge::RecoverArms() {
  if (options_.mode == BridgeMode::kPassive) return;
  const int64_t now_ns = clock_->MonotonicNs();
  for (int role = 0; role < 2; ++role) {
    for (aloha::Side side : kSides) {
      ArmInterface* arm = (role == 0 ? followers_ : leaders_)[static_cast<int>(side)];
      int64_t& next = next_recovery_ns_[role * 2 + static_cast<int>(side)];
      if (arm == nullptr || !arm->faulted() || now_ns < next) continue;
      bool attempted = false;
      bool recovered = false;
      if (arm->hardware_fault() && options_.reboot_on_hardware_error) {
        spdlog::warn("rebooting the faulted servos of the {}", arm->name());
        attempted = true;
        recovered = arm->RebootFaultedServos();
      } else if (!arm->hardware_fault() && options_.auto_recover && arm->recoverable()) {
        attempted = true;
        recovered = arm->Recover();
      }
      if (!attempted) continue;
      next = now_ns + kRecoveryIntervalNs;
      if (!recovered) {
        spdlog::warn("{}: recovery failed: {}", arm->name(), arm->last_error());
        continue;
      }
      ++stats_.recoveries;
      spdlog::info("{} recovered; holding its present pose", arm->name());
      if (arm->role() == ArmRole::kFollower) {
        gate_.ResetArm(side, FollowerCommandUnits());
      } else if (options_.mode == BridgeMode::kTeleop) {
        // Leaders are moved by hand: one left stiff is reported, not silently fought.
        if (!arm->Deactivate()) {
          spdlog::warn("{}: torque off failed after recovery: {}", arm->name(), arm->last_error());
        }
      }
    }
  }
}

arm_state_t ArmBridge::MakeState(const std::array<ArmInterface*, aloha::kNumArms>& arms,
                                 bool followers) {
  arm_state_t msg;
  msg.utime = arms[0] != nullptr ? arms[0]->state().utime : clock_->NowUtime();
  msg.num_joints = aloha::kNumJoints;
  msg.joint_names.assign(aloha::JointNames().begin(), aloha::JointNames().end());
  msg.position.assign(aloha::kNumJoints, 0.0);
  msg.velocity.assign(aloha::kNumJoints, 0.0);
  msg.effort.assign(aloha::kNumJoints, 0.0);
  std::string faults;
  auto note_fault = [&faults](const ArmInterface* arm) {
    if (arm == nullptr || !arm->faulted()) return;
    if (!faults.empty()) faults += "; ";
    faults += arm->fault();
  };
  for (aloha::Side side : kSides) {
    const ArmInterface* arm = arms[static_cast<int>(side)];
    if (arm == nullptr) continue;
    const ArmState& state = arm->state();
    for (int j = 0; j < aloha::kJointsPerArm; ++j) {
      msg.position[First(side) + j] = state.position[j];
      msg.velocity[First(side) + j] = state.velocity[j];
      msg.effort[First(side) + j] = state.effort[j];
    }
    note_fault(arm);
  }
  // In teleop a dead leader spoils the demonstration as much as a dead follower.
  if (followers && options_.mode == BridgeMode::kTeleop) {
    for (const ArmInterface* leader : leaders_) note_fault(leader);
  }
  msg.status = arm_state_t::STATUS_OK;
  if (!faults.empty()) {
    msg.status = arm_state_t::STATUS_FAULT;
    msg.status_detail = faults;
  } else if (followers && !ready_) {
    msg.status = arm_state_t::STATUS_HOLDING;
    msg.status_detail = phase_detail_;
  } else if (followers && options_.mode == BridgeMode::kFollower) {
    msg.status = gate_.holding() ? arm_state_t::STATUS_HOLDING : arm_state_t::STATUS_OK;
    msg.status_detail = gate_.StatusDetail(clock_->NowUtime());
  }
  return msg;
}

void ArmBridge::PublishStates() {
  arm_state_t state = MakeState(followers_, true);
  node_->Publish(kStateChannel, &state);
  tick_seq_ = state.seq;
  observations_[state.seq] = state.utime;
  while (!observations_.empty() && observations_.begin()->first < tick_seq_ - kObservationHistory) {
    observations_.erase(observations_.begin());
  }
  if (leaders_[0] != nullptr || leaders_[1] != nullptr) {
    arm_state_t leader_state = MakeState(leaders_, false);
    node_->Publish(kLeaderStateChannel, &leader_state);
  }
}

void ArmBridge::Tick() {
  const int64_t start_ns = clock_->MonotonicNs();
  if (last_tick_ns_ >= 0) {
    period_errors_us_.Add(std::abs((start_ns - last_tick_ns_) / 1000.0 - aloha::kControlPeriodUs));
  }
  last_tick_ns_ = start_ns;
  ++stats_.ticks;

  ReadArms();
  if (ready_) RecoverArms();
  // The watchdog before the state, so that the state published now already says HOLDING.
  if (ready_ && options_.mode == BridgeMode::kFollower) UpdateHold(tick_seq_ + 1);
  PublishStates();
  chunks_.Prune(tick_seq_);

  if (ready_ && options_.mode == BridgeMode::kTeleop) {
    // The followers copy the leaders; the leaders' 7-vector in command units is the action
    // ACT records (arm joints, normalised leader gripper joint).
    JointVector action = gate_.last_goal();
    for (aloha::Side side : kSides) {
      const ArmInterface* leader = leaders_[static_cast<int>(side)];
      if (leader->faulted() || !leader->state().valid) continue;  // that side holds
      const auto units = CommandUnits(*leader);
      std::copy(units.begin(), units.end(), action.begin() + First(side));
    }
    arm_command_t command;
    command.utime = clock_->NowUtime();
    command.source = options_.teleop_source;
    command.observation_utime = observations_[tick_seq_];
    command.observation_seq = tick_seq_;
    command.num_joints = aloha::kNumJoints;
    command.position.assign(action.begin(), action.end());
    command.auth_size = 0;
    // The MAC covers seq, so the bridge stamps seq itself before signing.
    command.seq = teleop_seq_++;
    if (options_.gate.filter.key) arm_control::SignCommand(&command, *options_.gate.filter.key);
    WriteFollowers(action);
    node_->PublishAsIs(kCommandChannel, command);
  } else if (ready_ && options_.mode == BridgeMode::kFollower) {
    // Commands are written when they arrive; the tick writes only what is left: a command that
    // came too soon after the previous write, the step of a chunk, or the next step toward a
    // target the limiter slowed (a hold included).
    const std::optional<JointVector> target = FollowerTarget();
    if (target && (command_pending_ || chunk_is_newest_ || !gate_.Reached(*target))) {
      WriteFollowers(*target);
    }
  }
  bus_cycles_us_.Add((clock_->MonotonicNs() - start_ns) / 1000.0);
  if (stats_.ticks % kMetricsEveryTicks == 1) UpdateMetrics();
}

void ArmBridge::UpdateHold(int64_t seq) {
  const int64_t now = clock_->NowUtime();
  // A chunk is a plan for its whole length: while it covers this tick, it counts as input
  // (ACT executes a chunk open-loop when the policy queries only every K steps).
  if (chunk_is_newest_ && chunks_.TargetFor(seq)) gate_.Feed(now);
  if (!gate_.UpdateHold(now, FollowerCommandUnits())) return;
  if (gate_.holding()) {
    spdlog::warn("no valid command for {} ms (limit {} ms): holding the {}",
                 gate_.watchdog().Age(now) / 1000, gate_.watchdog().limit_us() / 1000,
                 options_.gate.hold_mode == arm_control::HoldMode::kCurrentPosition
                     ? "current position"
                     : "last goal");
  } else {
    spdlog::info("valid commands again: resuming");
  }
  // Operators watch the heartbeat: a hold shows there at once, not at the next 1 Hz beat.
  node_->SetMetric("holding", gate_.holding() ? 1.0 : 0.0);
  ReportServiceState();
  node_->PublishHeartbeat();
}

std::optional<JointVector> ArmBridge::FollowerTarget() {
  UpdateHold(tick_seq_);
  if (!gate_.holding() && chunk_is_newest_) return chunks_.TargetFor(tick_seq_);
  return gate_.Target();
}

void ArmBridge::WriteFollowers(const JointVector& target) {
  // The step allowed scales with the time since the last write (at most one tick's worth), so
  // a burst of commands moves the arms no faster than one per tick would.
  const int64_t now_ns = clock_->MonotonicNs();
  const double fraction =
      last_write_ns_ < 0
          ? 1.0
          : std::clamp((now_ns - last_write_ns_) / (aloha::kControlPeriodUs * 1e3), 0.0, 1.0);
  last_write_ns_ = now_ns;
  const JointVector goal = gate_.Step(target, fraction);
  for (aloha::Side side : kSides) {
    ArmInterface* arm = followers_[static_cast<int>(side)];
    if (!arm->faulted()) arm->Write(OneArm(goal, side));
  }
  command_pending_ = false;
  ++stats_.goal_writes;
  if (pending_recv_utime_ > 0) {
    const int64_t now = clock_->NowUtime();
    latencies_us_.Add(static_cast<double>(now - pending_recv_utime_));
    ages_us_.Add(static_cast<double>(now - pending_command_utime_));
    pending_recv_utime_ = 0;
  }
}

void ArmBridge::WriteNewInput() {
  if (last_write_ns_ >= 0 && clock_->MonotonicNs() - last_write_ns_ < kMinWriteIntervalNs) {
    return;  // pending: the tick writes it
  }
  const std::optional<JointVector> goal = FollowerTarget();
  if (goal) WriteFollowers(*goal);
}

void ArmBridge::OnCommand(const arm_command_t& msg, const ReceiveInfo& info) {
  if (!ready_) {
    ++stats_.commands_ignored_not_ready;
    return;
  }
  const int64_t now = clock_->NowUtime();
  const std::optional<arm_control::Rejection> rejection = gate_.Offer(msg, now);
  if (rejection) {
    reject_log_.Report(msg, *rejection, now);
    return;
  }
  command_pending_ = true;
  chunk_is_newest_ = false;
  pending_recv_utime_ = info.recv_utime > 0 ? info.recv_utime : now;
  pending_command_utime_ = msg.utime;
  WriteNewInput();
}

void ArmBridge::OnChunk(const action_chunk_t& msg, const ReceiveInfo& info) {
  if (!ready_) {
    ++stats_.commands_ignored_not_ready;
    return;
  }
  const int64_t now = clock_->NowUtime();
  std::string reason;
  const auto observation = observations_.find(msg.observation_seq);
  if (observation == observations_.end() || observation->second != msg.observation_utime) {
    reason = "it answers an observation this bridge did not publish (seq " +
             std::to_string(msg.observation_seq) + ")";
  } else if (const int64_t max_age_us = options_.gate.filter.max_age_us;
             max_age_us > 0 && now - msg.utime > max_age_us) {
    reason = "it is stale";
  }
  if (!reason.empty() || !chunks_.Add(msg, &reason)) {
    ++stats_.chunks_rejected;
    int64_t suppressed = 0;
    if (chunk_reject_log_.ShouldLog(now, &suppressed)) {
      spdlog::warn("rejected POLICY_CHUNK seq {}: {} ({} more suppressed)", msg.seq, reason,
                   suppressed);
    }
    return;
  }
  ++stats_.chunks_accepted;
  chunk_is_newest_ = true;
  gate_.Feed(now);
  pending_recv_utime_ = info.recv_utime > 0 ? info.recv_utime : now;
  pending_command_utime_ = msg.utime;
  WriteNewInput();
}

void ArmBridge::Run(const StopPredicate& should_stop) {
  RateLoop loop(aloha::kControlPeriodUs, clock_);
  loop.Start();
  while (!StopRequested(should_stop)) {
    // Between ticks: LCM, also after a tick that overran.
    loop.WaitHandling([this](int timeout_ms) { node_->HandleFor(timeout_ms); });
    Tick();
  }
}

}  // namespace msact::arm_bridge
