#include "services/arm_bridge/arm_config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace msact::arm_bridge {
namespace {

using nlohmann::json;

const char* const kJointNames[aloha::kJointsPerArm] = {
    "waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper"};

ArmHardwareSpec MakeSpec(const std::string& robot_model,
                         const std::array<std::string, aloha::kJointsPerArm>& models) {
  ArmHardwareSpec spec;
  spec.robot_model = robot_model;
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    JointServoSpec& joint = spec.joints[j];
    joint.name = kJointNames[j];
    // Interbotix IDs: 1 waist, 2+3 shoulder, 4+5 elbow, 6 forearm roll, 7 wrist angle,
    // 8 wrist rotate, 9 gripper.
    joint.id = static_cast<uint8_t>(j == 0 ? 1 : j <= 2 ? 2 * j : j + 3);
    if (j == 1 || j == 2) joint.shadow_id = static_cast<uint8_t>(joint.id + 1);
    joint.model = models[j];
  }
  return spec;
}

template <typename T>
T Required(const json& node, const std::string& key, const std::string& where) {
  if (!node.contains(key)) throw ConfigError(where + ": missing '" + key + "'");
  try {
    return node.at(key).get<T>();
  } catch (const json::exception&) {
    throw ConfigError(where + ": '" + key + "' has the wrong type");
  }
}

template <typename T>
T Optional(const json& node, const std::string& key, T fallback, const std::string& where) {
  return node.contains(key) ? Required<T>(node, key, where) : fallback;
}

dxl::OperatingMode Mode(const json& node, const std::string& key, dxl::OperatingMode fallback,
                        const std::string& where) {
  if (!node.contains(key)) return fallback;
  const auto mode = dxl::ParseOperatingMode(Required<std::string>(node, key, where));
  if (!mode) throw ConfigError(where + ": unknown operating mode in '" + key + "'");
  return *mode;
}

ArmHardwareSpec ParseSpec(const json& node, const std::string& where) {
  if (!node.is_object()) throw ConfigError(where + ": must be an object");
  ArmHardwareSpec spec;
  spec.robot_model = Optional<std::string>(node, "robot_model", "", where);
  const json joints = Required<json>(node, "joints", where);
  if (!joints.is_array() || joints.size() != aloha::kJointsPerArm) {
    throw ConfigError(where + ": 'joints' must list the 7 joints, waist .. gripper");
  }
  std::set<int> ids;
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    const std::string joint_where = where + ".joints[" + std::to_string(j) + "]";
    JointServoSpec& joint = spec.joints[j];
    joint.name = Required<std::string>(joints[j], "name", joint_where);
    if (joint.name != kJointNames[j]) {
      throw ConfigError(joint_where + ": expected joint '" + kJointNames[j] + "', found '" +
                        joint.name + "' (the order is ACT's)");
    }
    const int id = Required<int>(joints[j], "id", joint_where);
    if (id < 0 || id > 252 || !ids.insert(id).second) {
      throw ConfigError(joint_where + ": 'id' must be a unique servo ID 0..252");
    }
    joint.id = static_cast<uint8_t>(id);
    if (joints[j].contains("shadow_id")) {
      const int shadow = Required<int>(joints[j], "shadow_id", joint_where);
      if (shadow < 0 || shadow > 252 || !ids.insert(shadow).second) {
        throw ConfigError(joint_where + ": 'shadow_id' must be a unique servo ID 0..252");
      }
      joint.shadow_id = static_cast<uint8_t>(shadow);
    }
    joint.model = Required<std::string>(joints[j], "model", joint_where);
    if (!dxl::FindServoModel(joint.model)) {
      throw ConfigError(joint_where + ": unknown servo model '" + joint.model +
                        "' (known: XM540-W270, XM430-W350, XL430-W250)");
    }
    joint.sign = Optional<double>(joints[j], "sign", 1.0, joint_where);
    if (joint.sign != 1.0 && joint.sign != -1.0)
      throw ConfigError(joint_where + ": 'sign' must be 1 or -1");
    joint.offset_rad = Optional<double>(joints[j], "offset_rad", 0.0, joint_where);
  }
  spec.arm_mode = Mode(node, "arm_mode", dxl::OperatingMode::kPosition, where);
  spec.gripper_mode = Mode(node, "gripper_mode", dxl::OperatingMode::kPosition, where);
  spec.gripper_current_limit_ma = Optional<double>(node, "gripper_current_limit_ma", 0.0, where);
  spec.gripper_horn_radius_m = Required<double>(node, "gripper_horn_radius_m", where);
  spec.gripper_arm_length_m = Required<double>(node, "gripper_arm_length_m", where);
  if (!(spec.gripper_horn_radius_m > 0) ||
      !(spec.gripper_arm_length_m > spec.gripper_horn_radius_m)) {
    throw ConfigError(where + ": the gripper arm must be longer than the horn radius, both > 0");
  }
  spec.gripper_rest = Optional<double>(node, "gripper_rest", 0.0, where);
  const json safe = Required<json>(node, "safe_pose", where);
  if (!safe.is_array() || safe.size() != aloha::kJointsPerArm ||
      !std::all_of(safe.begin(), safe.end(), [](const json& v) { return v.is_number(); })) {
    throw ConfigError(where + ": 'safe_pose' must hold 7 numbers (6 joints [rad], gripper 0..1)");
  }
  for (int j = 0; j < aloha::kJointsPerArm; ++j) spec.safe_pose[j] = safe[j].get<double>();
  const dxl::ServoModel gripper_model = *dxl::FindServoModel(spec.joints.back().model);
  if (spec.gripper_mode == dxl::OperatingMode::kCurrentBasedPosition &&
      !gripper_model.has_current) {
    throw ConfigError(where + ": " + gripper_model.name + " has no current-based position mode");
  }
  if (spec.gripper_current_limit_ma < 0 ||
      spec.gripper_current_limit_ma >
          gripper_model.current_limit_max * dxl::kMilliampPerCurrentUnit) {
    throw ConfigError(where + ": 'gripper_current_limit_ma' outside what the " +
                      gripper_model.name + " allows");
  }
  return spec;
}

json SpecToJson(const ArmHardwareSpec& spec) {
  json joints = json::array();
  for (const JointServoSpec& joint : spec.joints) {
    json j = {{"name", joint.name}, {"id", joint.id}, {"model", joint.model}};
    if (joint.shadow_id) j["shadow_id"] = *joint.shadow_id;
    if (joint.sign != 1.0) j["sign"] = joint.sign;
    if (joint.offset_rad != 0.0) j["offset_rad"] = joint.offset_rad;
    joints.push_back(j);
  }
  return {{"robot_model", spec.robot_model},
          {"joints", joints},
          {"arm_mode", dxl::OperatingModeName(spec.arm_mode)},
          {"gripper_mode", dxl::OperatingModeName(spec.gripper_mode)},
          {"gripper_current_limit_ma", spec.gripper_current_limit_ma},
          {"gripper_horn_radius_m", spec.gripper_horn_radius_m},
          {"gripper_arm_length_m", spec.gripper_arm_length_m},
          {"gripper_rest", spec.gripper_rest},
          {"safe_pose", std::vector<double>(spec.safe_pose.begin(), spec.safe_pose.end())}};
}

}  // namespace

const char* ArmRoleName(ArmRole role) { return role == ArmRole::kFollower ? "follower" : "leader"; }

ArmBridgeConfig ArmBridgeConfig::Aloha() {
  ArmBridgeConfig config;
  config.follower_ports = {"/dev/ttyDXL_puppet_left", "/dev/ttyDXL_puppet_right"};
  config.leader_ports = {"/dev/ttyDXL_master_left", "/dev/ttyDXL_master_right"};
  // ViperX 300 6DOF: XM540-W270 up to the wrist angle, XM430-W350 wrist rotate and gripper.
  config.follower = MakeSpec("vx300s", {"XM540-W270", "XM540-W270", "XM540-W270", "XM540-W270",
                                        "XM540-W270", "XM430-W350", "XM430-W350"});
  config.follower.gripper_mode = dxl::OperatingMode::kCurrentBasedPosition;
  config.follower.gripper_current_limit_ma = 807;  // 300 units: a firm grasp, no overload
  config.follower.gripper_horn_radius_m = 0.022;
  config.follower.gripper_arm_length_m = 0.036;
  config.follower.gripper_rest = 0.0;  // ALOHA closes the follower grippers at start
  config.follower.safe_pose = {0.0, -1.7, 1.55, 0.12, 0.65, 0.0, 0.0};  // ALOHA's sleep pose
  // WidowX 250 6DOF: XM430-W350 up to the wrist angle, XL430-W250 wrist rotate and gripper.
  config.leader = MakeSpec("wx250s", {"XM430-W350", "XM430-W350", "XM430-W350", "XM430-W350",
                                      "XM430-W350", "XL430-W250", "XL430-W250"});
  config.leader.gripper_horn_radius_m = 0.014;
  config.leader.gripper_arm_length_m = 0.024;
  config.leader.gripper_rest = 0.5;  // ALOHA's MASTER_GRIPPER_JOINT_MID
  config.leader.safe_pose = {0.0, -1.1, 1.24, 0.0, -0.24, 0.0, 0.5};
  return config;
}

std::string ArmName(ArmRole role, aloha::Side side) {
  return std::string(side == aloha::Side::kLeft ? "left " : "right ") + ArmRoleName(role);
}

ArmBridgeConfig ArmBridgeConfig::LoadFile(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw ConfigError(path + ": cannot open arm bridge configuration file");
  std::stringstream text;
  text << file.rdbuf();
  return FromJson(text.str(), path);
}

ArmBridgeConfig ArmBridgeConfig::FromJson(const std::string& json_text, const std::string& origin) {
  json root;
  try {
    root = json::parse(json_text);
  } catch (const json::parse_error& error) {
    throw ConfigError(origin + ": not valid JSON: " + error.what());
  }
  ArmBridgeConfig config;
  config.baud_rate = Optional<int>(root, "baud_rate", 1'000'000, origin);
  if (config.baud_rate <= 0) throw ConfigError(origin + ": 'baud_rate' must be positive");
  config.return_delay_us = Optional<int64_t>(root, "return_delay_us", 0, origin);
  for (const char* key : {"follower_ports", "leader_ports"}) {
    const json ports = Required<json>(root, key, origin);
    if (!ports.is_array() || ports.size() != aloha::kNumArms ||
        !std::all_of(ports.begin(), ports.end(), [](const json& v) { return v.is_string(); })) {
      throw ConfigError(origin + ": '" + key + "' must be [left, right] device paths");
    }
    auto& target =
        std::string(key) == "follower_ports" ? config.follower_ports : config.leader_ports;
    for (int s = 0; s < aloha::kNumArms; ++s) target[s] = ports[s].get<std::string>();
  }
  config.follower = ParseSpec(Required<json>(root, "follower", origin), origin + ": follower");
  config.leader = ParseSpec(Required<json>(root, "leader", origin), origin + ": leader");
  return config;
}

std::string ArmBridgeConfig::ToJson() const {
  const json root = {{"baud_rate", baud_rate},           {"return_delay_us", return_delay_us},
                     {"follower_ports", follower_ports}, {"leader_ports", leader_ports},
                     {"follower", SpecToJson(follower)}, {"leader", SpecToJson(leader)}};
  return root.dump(2);
}

double GripperFingerPosition(double joint_rad, double horn_radius_m, double arm_length_m) {
  const double a1 = horn_radius_m * std::sin(joint_rad);
  const double c = horn_radius_m * std::cos(joint_rad);
  return a1 + std::sqrt(std::max(0.0, arm_length_m * arm_length_m - c * c));
}

double GripperFingerSlope(double joint_rad, double horn_radius_m, double arm_length_m) {
  const double c = horn_radius_m * std::cos(joint_rad);
  const double root = std::sqrt(std::max(1e-12, arm_length_m * arm_length_m - c * c));
  return horn_radius_m * std::cos(joint_rad) + c * horn_radius_m * std::sin(joint_rad) / root;
}

// ---------------------------------------------------------------------------------------------

ArmCodec::ArmCodec(ArmRole role, const ArmHardwareSpec* spec, const RobotConfig* robot)
    : role_(role), spec_(spec), robot_(robot) {
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    const auto model = dxl::FindServoModel(spec_->joints[j].model);
    torque_constant_[j] = model ? model->torque_constant_nm_per_a : 0.0;
  }
}

double ArmCodec::JointFromTicks(int joint, int32_t ticks) const {
  const JointServoSpec& s = spec_->joints[joint];
  return s.sign * (ticks - dxl::kCenterTick) * dxl::kRadPerTick + s.offset_rad;
}

int32_t ArmCodec::TicksFromJoint(int joint, double joint_rad) const {
  const JointServoSpec& s = spec_->joints[joint];
  return static_cast<int32_t>(
      std::lround((joint_rad - s.offset_rad) / (s.sign * dxl::kRadPerTick)) + dxl::kCenterTick);
}

double ArmCodec::StatePosition(int joint, double joint_rad) const {
  if (!aloha::IsGripper(joint)) return joint_rad;
  if (role_ == ArmRole::kLeader) return robot_->NormalizeLeaderJoint(joint_rad);
  return robot_->NormalizeFollowerPosition(
      GripperFingerPosition(joint_rad, spec_->gripper_horn_radius_m, spec_->gripper_arm_length_m));
}

double ArmCodec::StateVelocity(int joint, double joint_rad, double joint_velocity) const {
  if (!aloha::IsGripper(joint)) return joint_velocity;
  const GripperCalibration& g = robot_->gripper;
  if (role_ == ArmRole::kLeader) {
    return joint_velocity / (g.leader_joint_open_rad - g.leader_joint_close_rad);
  }
  return GripperFingerSlope(joint_rad, spec_->gripper_horn_radius_m, spec_->gripper_arm_length_m) *
         joint_velocity / (g.follower_position_open_m - g.follower_position_close_m);
}

double ArmCodec::StateEffort(int joint, double current_ma) const {
  return aloha::IsGripper(joint) ? current_ma : current_ma * 1e-3 * torque_constant_[joint];
}

double ArmCodec::JointFromCommand(int joint, double command) const {
  if (!aloha::IsGripper(joint)) return command;
  if (role_ == ArmRole::kFollower) return robot_->FollowerJointFromNormalized(command);
  const GripperCalibration& g = robot_->gripper;
  return g.leader_joint_close_rad + command * (g.leader_joint_open_rad - g.leader_joint_close_rad);
}

double ArmCodec::CommandFromJoint(int joint, double joint_rad) const {
  if (!aloha::IsGripper(joint)) return joint_rad;
  return role_ == ArmRole::kFollower ? robot_->NormalizeFollowerJoint(joint_rad)
                                     : robot_->NormalizeLeaderJoint(joint_rad);
}

}  // namespace msact::arm_bridge
