#include "services/arm_bridge/mirror_arm.h"

#include <cmath>
#include <utility>

namespace msact::arm_bridge {

MirrorArm::MirrorArm(std::string name, ArmRole role, const ArmHardwareSpec* spec,
                     const RobotConfig* robot, Clock* clock,
                     const std::array<double, aloha::kJointsPerArm>& joint_rad,
                     const MirrorArmOptions& options)
    : name_(std::move(name)),
      codec_(role, spec, robot),
      clock_(clock),
      options_(options),
      joint_rad_(joint_rad),
      goal_rad_(joint_rad) {}

bool MirrorArm::Refuse(const std::string& error) {
  last_error_ = name_ + ": " + error;
  return false;
}

bool MirrorArm::Configure() {
  if (!plugged_) return Refuse("no answer (unplugged)");
  return true;
}

bool MirrorArm::Activate() {
  if (!plugged_) return Refuse("no answer (unplugged)");
  if (hardware_fault_) return Refuse("hardware fault latched: " + fault_);
  goal_rad_ = joint_rad_;  // torque on where the arm stands: no jump
  active_ = true;
  return true;
}

bool MirrorArm::Deactivate() {
  if (!plugged_) return Refuse("torque off not confirmed (unplugged)");
  active_ = false;
  return true;
}

bool MirrorArm::FinishRead() {
  const int64_t now_ns = clock_->MonotonicNs();
  const double dt_s = last_read_ns_ < 0 ? 0.0 : (now_ns - last_read_ns_) * 1e-9;
  last_read_ns_ = now_ns;
  ++counters_.transactions;
  // The arm moves whether or not anyone reads it.
  std::array<double, aloha::kJointsPerArm> velocity{};
  if (active_ && dt_s > 0) {
    const double blend = 1.0 - std::exp(-dt_s / options_.lag_s);
    for (int j = 0; j < aloha::kJointsPerArm; ++j) {
      const double step = blend * (goal_rad_[j] - joint_rad_[j]);
      joint_rad_[j] += step;
      velocity[j] = step / dt_s;
    }
  }
  if (!plugged_) {
    ++counters_.timeouts;
    good_reads_since_fault_ = 0;
    if (++missed_reads_ >= options_.fault_after_missed_reads && fault_.empty()) {
      fault_ = name_ + ": not answering for " + std::to_string(missed_reads_) + " reads";
    }
    return false;
  }
  missed_reads_ = 0;
  if (!fault_.empty()) ++good_reads_since_fault_;
  state_.utime = clock_->NowUtime();
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    state_.joint_rad[j] = joint_rad_[j];
    state_.position[j] = codec_.StatePosition(j, joint_rad_[j]);
    state_.velocity[j] = codec_.StateVelocity(j, joint_rad_[j], velocity[j]);
    state_.effort[j] = 0;
  }
  state_.valid = true;
  return true;
}

bool MirrorArm::Write(const std::array<double, aloha::kJointsPerArm>& command) {
  if (faulted() || !active_) return false;
  if (!plugged_) return Refuse("no answer (unplugged)");
  for (int j = 0; j < aloha::kJointsPerArm; ++j)
    goal_rad_[j] = codec_.JointFromCommand(j, command[j]);
  ++writes_;
  return true;
}

bool MirrorArm::recoverable() const {
  return faulted() && !hardware_fault_ && plugged_ &&
         good_reads_since_fault_ >= options_.recover_after_good_reads;
}

bool MirrorArm::Recover() {
  if (!plugged_ || hardware_fault_) return Refuse("cannot recover: " + fault_);
  fault_.clear();
  good_reads_since_fault_ = 0;
  return Activate();
}

bool MirrorArm::RebootFaultedServos() {
  if (!plugged_) return Refuse("no answer (unplugged)");
  hardware_fault_ = false;
  return Recover();
}

void MirrorArm::LatchHardwareFault(const std::string& detail) {
  hardware_fault_ = true;
  active_ = false;  // as a servo does on overload
  fault_ = name_ + ": " + detail;
}

MirrorRig::MirrorRig(const ArmBridgeConfig* config, const RobotConfig* robot, bool with_leaders,
                     Clock* clock, const std::optional<JointVector>& power_up) {
  for (ArmRole role : {ArmRole::kFollower, ArmRole::kLeader}) {
    if (role == ArmRole::kLeader && !with_leaders) continue;
    const ArmHardwareSpec& spec = config->spec(role);
    const ArmCodec codec(role, &spec, robot);
    for (aloha::Side side : {aloha::Side::kLeft, aloha::Side::kRight}) {
      std::array<double, aloha::kJointsPerArm> joint_rad{};
      for (int j = 0; j < aloha::kJointsPerArm; ++j) {
        const double command =
            power_up ? (*power_up)[aloha::JointIndex(side, static_cast<aloha::ArmJoint>(j))]
                     : spec.safe_pose[j];
        joint_rad[j] = codec.JointFromCommand(j, command);
      }
      arms_[static_cast<int>(role)][static_cast<int>(side)] =
          std::make_unique<MirrorArm>(ArmName(role, side), role, &spec, robot, clock, joint_rad);
    }
  }
}

MirrorArm* MirrorRig::arm(ArmRole role, aloha::Side side) const {
  return arms_[static_cast<int>(role)][static_cast<int>(side)].get();
}

}  // namespace msact::arm_bridge
