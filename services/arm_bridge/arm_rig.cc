#include "services/arm_bridge/arm_rig.h"

#include <algorithm>

namespace msact::arm_bridge {

namespace {
constexpr std::array<aloha::Side, 2> kSides = {aloha::Side::kLeft, aloha::Side::kRight};
constexpr std::array<ArmRole, 2> kRoles = {ArmRole::kFollower, ArmRole::kLeader};
}  // namespace

ArmRig::ArmRig(const ArmBridgeConfig* config, const RobotConfig* robot,
               const std::array<std::array<std::string, aloha::kNumArms>, 2>& paths,
               const Options& options) {
  for (ArmRole role : kRoles) {
    for (aloha::Side side : kSides) {
      const std::string& path = paths[static_cast<int>(role)][static_cast<int>(side)];
      if (path.empty()) continue;
      Slot& slot = slots_[Index(role, side)];
      dxl::SerialOptions serial = options.serial;
      serial.baud_rate = config->baud_rate;
      slot.port = std::make_unique<dxl::SerialPort>(path, serial);
      dxl::BusOptions bus = options.bus;
      bus.return_delay_us = config->return_delay_us;
      slot.bus = std::make_unique<dxl::DynamixelBus>(slot.port.get(), bus);
      slot.arm = std::make_unique<DynamixelArm>(ArmName(role, side), role, &config->spec(role),
                                                robot, slot.bus.get(), options.arm);
    }
  }
}

DynamixelArm* ArmRig::arm(ArmRole role, aloha::Side side) {
  return slots_[Index(role, side)].arm.get();
}

dxl::DynamixelBus* ArmRig::bus(ArmRole role, aloha::Side side) {
  return slots_[Index(role, side)].bus.get();
}

std::vector<std::string> ArmRig::warnings() const {
  std::vector<std::string> all;
  for (const Slot& slot : slots_) {
    if (slot.port)
      all.insert(all.end(), slot.port->warnings().begin(), slot.port->warnings().end());
  }
  return all;
}

std::vector<dxl::EmulatedServoSpec> EmulatedArmServos(ArmRole role, const ArmHardwareSpec& spec,
                                                      const RobotConfig& robot,
                                                      const std::array<double, 7>& initial_pose,
                                                      int baud_rate) {
  const ArmCodec codec(role, &spec, &robot);
  const uint8_t baud_register = dxl::BaudRateRegister(baud_rate).value_or(3);
  std::vector<dxl::EmulatedServoSpec> servos;
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    const JointServoSpec& joint = spec.joints[j];
    dxl::EmulatedServoSpec servo;
    servo.id = joint.id;
    servo.model = joint.model;
    servo.baud_register = baud_register;
    servo.initial_position = codec.TicksFromJoint(j, codec.JointFromCommand(j, initial_pose[j]));
    servos.push_back(servo);
    if (joint.shadow_id) {
      servo.id = *joint.shadow_id;
      servo.secondary_id = joint.id;
      servos.push_back(servo);
    }
  }
  return servos;
}

EmulatedRig::EmulatedRig(const ArmBridgeConfig& config, const RobotConfig& robot, bool with_leaders,
                         const dxl::EmulatedBusOptions& options, const std::string& link_dir) {
  for (ArmRole role : kRoles) {
    if (role == ArmRole::kLeader && !with_leaders) continue;
    for (aloha::Side side : kSides) {
      const int index = static_cast<int>(role) * aloha::kNumArms + static_cast<int>(side);
      const ArmHardwareSpec& spec = config.spec(role);
      chains_[index] = std::make_unique<dxl::EmulatedServoChain>(
          EmulatedArmServos(role, spec, robot, spec.safe_pose, config.baud_rate));
      dxl::EmulatedBusOptions server_options = options;
      if (!link_dir.empty()) {
        const std::string& port = config.port(role, side);
        server_options.link_path = link_dir + "/" + port.substr(port.find_last_of('/') + 1);
      }
      servers_[index] =
          std::make_unique<dxl::EmulatedBusServer>(chains_[index].get(), server_options);
    }
  }
}

dxl::EmulatedServoChain* EmulatedRig::chain(ArmRole role, aloha::Side side) {
  return chains_[static_cast<int>(role) * aloha::kNumArms + static_cast<int>(side)].get();
}

void EmulatedRig::UnplugAdapter(ArmRole role, aloha::Side side) {
  servers_[static_cast<int>(role) * aloha::kNumArms + static_cast<int>(side)]->UnplugAdapter();
}

std::array<std::array<std::string, aloha::kNumArms>, 2> EmulatedRig::paths() const {
  std::array<std::array<std::string, aloha::kNumArms>, 2> paths;
  for (int i = 0; i < 4; ++i) {
    if (servers_[i]) paths[i / aloha::kNumArms][i % aloha::kNumArms] = servers_[i]->device_path();
  }
  return paths;
}

}  // namespace msact::arm_bridge
