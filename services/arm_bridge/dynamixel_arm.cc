#include "services/arm_bridge/dynamixel_arm.h"

#include <algorithm>
#include <cmath>

namespace msact::arm_bridge {

namespace a = dxl::address;

namespace {
constexpr int kGripper = static_cast<int>(aloha::ArmJoint::kGripper);
}  // namespace

DynamixelArm::DynamixelArm(std::string name, ArmRole role, const ArmHardwareSpec* spec,
                           const RobotConfig* robot, dxl::DynamixelBus* bus,
                           const ArmOptions& options, Clock* clock)
    : name_(std::move(name)),
      role_(role),
      spec_(spec),
      codec_(role, spec, robot),
      bus_(bus),
      options_(options),
      clock_(clock) {
  for (const JointServoSpec& joint : spec_->joints) ids_.push_back(joint.id);
  for (const JointServoSpec& joint : spec_->joints) {
    if (joint.shadow_id) ids_.push_back(*joint.shadow_id);
  }
  min_ticks_.fill(0);
  max_ticks_.fill(dxl::kTicksPerRevolution - 1);
}

std::string DynamixelArm::ServoName(uint8_t id) const {
  for (const JointServoSpec& joint : spec_->joints) {
    if (joint.id == id) return joint.name + " (ID " + std::to_string(id) + ")";
    if (joint.shadow_id && *joint.shadow_id == id) {
      return joint.name + " shadow (ID " + std::to_string(id) + ")";
    }
  }
  return "ID " + std::to_string(id);
}

void DynamixelArm::SetFault(const std::string& detail, bool hardware) {
  if (fault_.empty() || (hardware && !hardware_fault_)) fault_ = name_ + ": " + detail;
  hardware_fault_ = hardware_fault_ || hardware;
  good_reads_since_fault_ = 0;
}

bool DynamixelArm::WriteEach(uint16_t address, uint8_t value, const std::vector<uint8_t>& ids) {
  for (uint8_t id : ids) {
    const dxl::Reply reply = bus_->Write1(id, address, value);
    if (!reply.accepted()) {
      last_error_ =
          name_ + ": writing " + std::to_string(value) + " to address " + std::to_string(address) +
          " of " + ServoName(id) + " failed: " +
          (reply.ok() ? dxl::DescribeStatusError(reply.error) : dxl::CommResultName(reply.result));
      return false;
    }
  }
  return true;
}

bool DynamixelArm::Configure() {
  last_error_.clear();
  warnings_.clear();
  hardware_error_ids_.clear();
  for (uint8_t id : ids_) {
    dxl::PingInfo info;
    const dxl::Reply reply = bus_->Ping(id, &info);
    if (!reply.ok()) {
      last_error_ = name_ + ": " + ServoName(id) + " does not answer a ping (" +
                    dxl::CommResultName(reply.result) +
                    "): check its power, cable, baud rate and ID on " + bus_->link()->path();
      return false;
    }
    std::string expected;
    for (const JointServoSpec& joint : spec_->joints) {
      if (joint.id == id || (joint.shadow_id && *joint.shadow_id == id)) expected = joint.model;
    }
    const auto model = dxl::FindServoModel(info.model_number);
    if (!model || model->name != expected) {
      warnings_.push_back(name_ + ": " + ServoName(id) + " reports model number " +
                          std::to_string(info.model_number) + ", the configuration says " +
                          expected);
    }
    if (reply.alert()) hardware_error_ids_.push_back(id);
  }
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    const JointServoSpec& joint = spec_->joints[j];
    std::vector<uint8_t> servos = {joint.id};
    if (joint.shadow_id) servos.push_back(*joint.shadow_id);
    const dxl::OperatingMode mode = j == kGripper ? spec_->gripper_mode : spec_->arm_mode;
    const auto model = dxl::FindServoModel(joint.model);
    int32_t current_limit = -1;
    if (j == kGripper && spec_->gripper_current_limit_ma > 0 && model && model->has_current) {
      current_limit = static_cast<int32_t>(
          std::lround(spec_->gripper_current_limit_ma / dxl::kMilliampPerCurrentUnit));
    }
    for (uint8_t id : servos) {
      const dxl::Reply mode_reply = bus_->Read(id, a::kOperatingMode, 1);
      if (!mode_reply.accepted()) {
        last_error_ = name_ + ": cannot read the operating mode of " + ServoName(id);
        return false;
      }
      const bool mode_differs = mode_reply.data[0] != static_cast<uint8_t>(mode);
      bool limit_differs = false;
      if (current_limit >= 0) {
        const dxl::Reply limit_reply = bus_->Read(id, a::kCurrentLimit, 2);
        if (!limit_reply.accepted()) {
          last_error_ = name_ + ": cannot read the current limit of " + ServoName(id);
          return false;
        }
        limit_differs =
            static_cast<int32_t>(dxl::ReadLe(limit_reply.data.data(), 2)) != current_limit;
      }
      if (!mode_differs && !limit_differs) continue;
      // EEPROM items: writable only with torque off.
      if (!WriteEach(a::kTorqueEnable, 0, servos)) return false;
      torque_on_ = false;
      if (mode_differs && !WriteEach(a::kOperatingMode, static_cast<uint8_t>(mode), {id})) {
        return false;
      }
      if (limit_differs) {
        const dxl::Reply reply =
            bus_->Write2(id, a::kCurrentLimit, static_cast<uint16_t>(current_limit));
        if (!reply.accepted()) {
          last_error_ = name_ + ": cannot set the current limit of " + ServoName(id);
          return false;
        }
      }
    }
    // Position limits: a goal outside them is silently dropped by a sync write, so clamp first.
    const dxl::Reply limits = bus_->Read(joint.id, a::kMaxPositionLimit, 8);
    if (limits.accepted()) {
      max_ticks_[j] = dxl::ReadLeSigned(limits.data.data(), 4);
      min_ticks_[j] = dxl::ReadLeSigned(limits.data.data() + 4, 4);
    }
  }
  for (uint8_t id : hardware_error_ids_) {
    const dxl::Reply reply = bus_->Read(id, a::kHardwareErrorStatus, 1);
    const uint8_t bits = reply.accepted() ? reply.data[0] : 0;
    SetFault(ServoName(id) + " reports " + dxl::DescribeHardwareError(bits) +
                 "; it turned its torque off and needs a reboot",
             true);
  }
  return true;
}

bool DynamixelArm::Activate() {
  const dxl::MultiReadResult present =
      bus_->SyncRead(dxl::kStateBlockAddress, dxl::kStateBlockSize, ids_);
  if (!present.all_ok()) {
    last_error_ = name_ + ": cannot read the present positions before torque-on";
    return false;
  }
  // Every servo, shadows included, holds where it is: no jump when torque comes on.
  std::vector<std::pair<uint8_t, std::vector<uint8_t>>> goals;
  for (size_t i = 0; i < ids_.size(); ++i) {
    const std::vector<uint8_t>& block = present.replies[i].data;
    goals.emplace_back(ids_[i], std::vector<uint8_t>(block.begin() + 6, block.end()));
  }
  if (!bus_->SyncWrite(a::kGoalPosition, 4, goals)) {
    last_error_ = name_ + ": cannot write the goal positions";
    return false;
  }
  if (!WriteEach(a::kTorqueEnable, 1, ids_)) return false;
  torque_on_ = true;
  return true;
}

bool DynamixelArm::Deactivate() {
  const bool ok = WriteEach(a::kTorqueEnable, 0, ids_);
  torque_on_ = false;
  return ok;
}

bool DynamixelArm::StartRead() {
  read_sent_utime_ = clock_->NowUtime();
  return bus_->StartSyncRead(dxl::kStateBlockAddress, dxl::kStateBlockSize, ids_);
}

bool DynamixelArm::FinishRead() {
  const dxl::MultiReadResult result = bus_->FinishSyncRead();
  std::string missing;
  std::vector<uint8_t> alerts;
  std::array<int32_t, 256> ticks{};
  for (size_t i = 0; i < result.ids.size(); ++i) {
    const dxl::Reply& reply = result.replies[i];
    if (!reply.ok()) {
      if (!missing.empty()) missing += ", ";
      missing += ServoName(result.ids[i]) + ": " + dxl::CommResultName(reply.result);
      continue;
    }
    if (reply.alert()) alerts.push_back(result.ids[i]);
    ticks[result.ids[i]] = dxl::ReadLeSigned(reply.data.data() + 6, 4);
  }
  if (!missing.empty()) {
    ++missed_reads_;
    good_reads_since_fault_ = 0;
    if (missed_reads_ >= options_.fault_after_missed_reads) {
      SetFault("not answering for " + std::to_string(missed_reads_) + " reads: " + missing, false);
    }
    return false;
  }
  missed_reads_ = 0;
  if (faulted()) ++good_reads_since_fault_;

  for (uint8_t id : alerts) {
    if (std::find(hardware_error_ids_.begin(), hardware_error_ids_.end(), id) !=
        hardware_error_ids_.end()) {
      continue;  // already reported
    }
    hardware_error_ids_.push_back(id);
    const dxl::Reply reply = bus_->Read(id, a::kHardwareErrorStatus, 1);
    const uint8_t bits = reply.accepted() ? reply.data[0] : 0;
    SetFault(ServoName(id) + " reports " + dxl::DescribeHardwareError(bits) +
                 "; it turned its torque off and needs a reboot",
             true);
  }

  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    const JointServoSpec& joint = spec_->joints[j];
    const dxl::Reply* reply = result.Find(joint.id);
    const int32_t current_raw = dxl::ReadLeSigned(reply->data.data(), 2);
    const int32_t velocity_raw = dxl::ReadLeSigned(reply->data.data() + 2, 4);
    const double q = codec_.JointFromTicks(j, ticks[joint.id]);
    const double qd = joint.sign * velocity_raw * dxl::kRadPerSecPerVelocityUnit;
    const auto model = dxl::FindServoModel(joint.model);
    const double current_ma =
        (model && model->has_current) ? current_raw * dxl::kMilliampPerCurrentUnit : 0.0;
    state_.joint_rad[j] = q;
    state_.position[j] = codec_.StatePosition(j, q);
    state_.velocity[j] = codec_.StateVelocity(j, q, qd);
    state_.effort[j] = codec_.StateEffort(j, current_ma);
    if (joint.shadow_id &&
        std::abs(ticks[*joint.shadow_id] - ticks[joint.id]) > options_.shadow_tolerance_ticks) {
      SetFault(ServoName(*joint.shadow_id) + " at " + std::to_string(ticks[*joint.shadow_id]) +
                   " ticks disagrees with " + ServoName(joint.id) + " at " +
                   std::to_string(ticks[joint.id]) + " ticks",
               true);
    }
  }
  state_.utime = read_sent_utime_;
  state_.valid = true;
  return true;
}

bool DynamixelArm::Write(const std::array<double, aloha::kJointsPerArm>& command) {
  if (faulted() || !torque_on_) return false;
  std::vector<std::pair<uint8_t, std::vector<uint8_t>>> goals;
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    const int32_t ticks =
        std::clamp(codec_.TicksFromJoint(j, codec_.JointFromCommand(j, command[j])), min_ticks_[j],
                   max_ticks_[j]);
    std::vector<uint8_t> data;
    dxl::AppendLe(&data, static_cast<uint32_t>(ticks), 4);
    goals.emplace_back(spec_->joints[j].id, std::move(data));
  }
  return bus_->SyncWrite(a::kGoalPosition, 4, goals);
}

bool DynamixelArm::recoverable() const {
  return faulted() && !hardware_fault_ &&
         good_reads_since_fault_ >= options_.recover_after_good_reads;
}

bool DynamixelArm::Recover() {
  if (!Configure()) return false;
  if (hardware_fault_) return false;  // Configure found a latched error
  const bool was_on = torque_on_;
  fault_.clear();
  missed_reads_ = 0;
  if (!Activate()) {
    SetFault("recovery failed: " + last_error_, false);
    torque_on_ = was_on;
    return false;
  }
  return true;
}

bool DynamixelArm::RebootFaultedServos() {
  for (uint8_t id : hardware_error_ids_) bus_->Reboot(id);
  hardware_error_ids_.clear();
  hardware_fault_ = false;
  fault_.clear();
  return Recover();
}

}  // namespace msact::arm_bridge
