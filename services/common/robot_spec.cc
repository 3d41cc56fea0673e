#include "services/common/robot_spec.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace msact {
namespace aloha {

const std::array<std::string, kNumJoints>& JointNames() {
  static const std::array<std::string, kNumJoints> names = [] {
    const char* joints[kJointsPerArm] = {"waist",       "shoulder",     "elbow",  "forearm_roll",
                                         "wrist_angle", "wrist_rotate", "gripper"};
    std::array<std::string, kNumJoints> all;
    for (int i = 0; i < kNumJoints; ++i) {
      all[i] = std::string(i < kJointsPerArm ? "left_" : "right_") + joints[i % kJointsPerArm];
    }
    return all;
  }();
  return names;
}

const std::array<std::string, 4>& CameraNames() {
  static const std::array<std::string, 4> names = {"top", "front", "left_wrist", "right_wrist"};
  return names;
}

}  // namespace aloha

namespace {

double Normalize(double value, double close, double open) {
  return (value - close) / (open - close);
}

using nlohmann::json;

std::array<double, 7> ArmArray(const json& node, const std::string& key,
                               const std::string& origin) {
  if (!node.contains(key) || !node[key].is_array() || node[key].size() != aloha::kJointsPerArm) {
    throw ConfigError(origin + ": '" + key + "' must be an array of " +
                      std::to_string(aloha::kJointsPerArm) +
                      " numbers (waist .. gripper) for one arm");
  }
  std::array<double, 7> values{};
  for (int i = 0; i < aloha::kJointsPerArm; ++i) {
    if (!node[key][i].is_number()) throw ConfigError(origin + ": '" + key + "' holds a non-number");
    values[i] = node[key][i].get<double>();
    if (!std::isfinite(values[i])) throw ConfigError(origin + ": '" + key + "' is not finite");
  }
  return values;
}

double Number(const json& node, const std::string& key, const std::string& origin) {
  if (!node.contains(key) || !node[key].is_number()) {
    throw ConfigError(origin + ": missing number 'gripper." + key + "'");
  }
  return node[key].get<double>();
}

}  // namespace

RobotConfig RobotConfig::OriginalAloha() {
  RobotConfig config;
  config.name = "aloha_original";
  // ViperX 300 6DOF joint ranges of ACT's MuJoCo model [rad]; grippers 0..1.
  const std::array<double, 7> lower = {-3.14158, -1.85005, -1.76278, -3.14158,
                                       -1.8675,  -3.14158, 0.0};
  const std::array<double, 7> upper = {3.14158, 1.25664, 1.6057, 3.14158, 2.23402, 3.14158, 1.0};
  const std::array<double, 7> start = {0.0, -0.96, 1.16, 0.0, -0.3, 0.0, 1.0};
  for (int i = 0; i < aloha::kNumJoints; ++i) {
    config.lower_limit[i] = lower[i % 7];
    config.upper_limit[i] = upper[i % 7];
    config.start_pose[i] = start[i % 7];
  }
  config.gripper = {/*leader_joint_open_rad=*/-0.8,
                    /*leader_joint_close_rad=*/-1.65,
                    /*follower_joint_open_rad=*/1.4910,
                    /*follower_joint_close_rad=*/-0.6213,
                    /*leader_position_open_m=*/0.02417,
                    /*leader_position_close_m=*/0.01244,
                    /*follower_position_open_m=*/0.05800,
                    /*follower_position_close_m=*/0.01844};
  return config;
}

RobotConfig RobotConfig::LoadFile(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw ConfigError(path + ": cannot open robot configuration file");
  std::stringstream text;
  text << file.rdbuf();
  return FromJson(text.str(), path);
}

RobotConfig RobotConfig::FromJson(const std::string& json_text, const std::string& origin) {
  json root;
  try {
    root = json::parse(json_text);
  } catch (const json::parse_error& error) {
    throw ConfigError(origin + ": not valid JSON: " + error.what());
  }
  if (!root.is_object()) throw ConfigError(origin + ": must be a JSON object");
  if (root.contains("name") && !root["name"].is_string()) {
    throw ConfigError(origin + ": 'name' must be a string");
  }
  RobotConfig config;
  config.name = root.value("name", std::string("unnamed"));
  for (const char* key : {"lower_limit", "upper_limit", "start_pose"}) {
    const std::array<double, 7> arm = ArmArray(root, key, origin);
    auto& target = std::string(key) == "lower_limit"   ? config.lower_limit
                   : std::string(key) == "upper_limit" ? config.upper_limit
                                                       : config.start_pose;
    // One arm's values serve both arms: the two ViperX arms are identical.
    for (int i = 0; i < aloha::kNumJoints; ++i) target[i] = arm[i % aloha::kJointsPerArm];
  }
  for (int i = 0; i < aloha::kNumJoints; ++i) {
    if (config.lower_limit[i] >= config.upper_limit[i]) {
      throw ConfigError(origin + ": lower_limit must be below upper_limit for " +
                        aloha::JointNames()[i]);
    }
    if (config.start_pose[i] < config.lower_limit[i] ||
        config.start_pose[i] > config.upper_limit[i]) {
      throw ConfigError(origin + ": start_pose outside the limits for " + aloha::JointNames()[i]);
    }
  }
  if (!root.contains("gripper") || !root["gripper"].is_object()) {
    throw ConfigError(origin + ": missing object 'gripper'");
  }
  const json& g = root["gripper"];
  GripperCalibration& c = config.gripper;
  c.leader_joint_open_rad = Number(g, "leader_joint_open_rad", origin);
  c.leader_joint_close_rad = Number(g, "leader_joint_close_rad", origin);
  c.follower_joint_open_rad = Number(g, "follower_joint_open_rad", origin);
  c.follower_joint_close_rad = Number(g, "follower_joint_close_rad", origin);
  c.leader_position_open_m = Number(g, "leader_position_open_m", origin);
  c.leader_position_close_m = Number(g, "leader_position_close_m", origin);
  c.follower_position_open_m = Number(g, "follower_position_open_m", origin);
  c.follower_position_close_m = Number(g, "follower_position_close_m", origin);
  if (g.contains("follower_servo_torque_constant_nm_per_a")) {
    c.follower_servo_torque_constant_nm_per_a =
        Number(g, "follower_servo_torque_constant_nm_per_a", origin);
    if (!(c.follower_servo_torque_constant_nm_per_a > 0)) {
      throw ConfigError(origin + ": follower_servo_torque_constant_nm_per_a must be positive");
    }
  }
  const std::pair<double, double> ranges[] = {
      {c.leader_joint_open_rad, c.leader_joint_close_rad},
      {c.follower_joint_open_rad, c.follower_joint_close_rad},
      {c.leader_position_open_m, c.leader_position_close_m},
      {c.follower_position_open_m, c.follower_position_close_m}};
  for (const auto& [open, close] : ranges) {
    if (!(std::abs(open - close) > 1e-9)) {
      throw ConfigError(origin + ": a gripper's open and close values must differ");
    }
  }
  return config;
}

std::string RobotConfig::ToJson() const {
  auto arm = [](const std::array<double, aloha::kNumJoints>& values) {
    return std::vector<double>(values.begin(), values.begin() + aloha::kJointsPerArm);
  };
  json root = {{"name", name},
               {"lower_limit", arm(lower_limit)},
               {"upper_limit", arm(upper_limit)},
               {"start_pose", arm(start_pose)},
               {"gripper",
                {{"leader_joint_open_rad", gripper.leader_joint_open_rad},
                 {"leader_joint_close_rad", gripper.leader_joint_close_rad},
                 {"follower_joint_open_rad", gripper.follower_joint_open_rad},
                 {"follower_joint_close_rad", gripper.follower_joint_close_rad},
                 {"leader_position_open_m", gripper.leader_position_open_m},
                 {"leader_position_close_m", gripper.leader_position_close_m},
                 {"follower_position_open_m", gripper.follower_position_open_m},
                 {"follower_position_close_m", gripper.follower_position_close_m},
                 {"follower_servo_torque_constant_nm_per_a",
                  gripper.follower_servo_torque_constant_nm_per_a}}}};
  return root.dump(2);
}

void RobotConfig::ClampToLimits(double* position) const {
  for (int i = 0; i < aloha::kNumJoints; ++i) {
    position[i] = std::clamp(position[i], lower_limit[i], upper_limit[i]);
  }
}

double RobotConfig::NormalizeFollowerPosition(double position_m) const {
  return Normalize(position_m, gripper.follower_position_close_m, gripper.follower_position_open_m);
}
double RobotConfig::NormalizeLeaderPosition(double position_m) const {
  return Normalize(position_m, gripper.leader_position_close_m, gripper.leader_position_open_m);
}
double RobotConfig::NormalizeFollowerJoint(double joint_rad) const {
  return Normalize(joint_rad, gripper.follower_joint_close_rad, gripper.follower_joint_open_rad);
}
double RobotConfig::NormalizeLeaderJoint(double joint_rad) const {
  return Normalize(joint_rad, gripper.leader_joint_close_rad, gripper.leader_joint_open_rad);
}
double RobotConfig::FollowerJointFromNormalized(double normalized) const {
  return gripper.follower_joint_close_rad +
         normalized * (gripper.follower_joint_open_rad - gripper.follower_joint_close_rad);
}
double RobotConfig::FollowerPositionFromNormalized(double normalized) const {
  return gripper.follower_position_close_m +
         normalized * (gripper.follower_position_open_m - gripper.follower_position_close_m);
}

double RobotConfig::FollowerGripperCurrentMa(double finger_force_n) const {
  const double metres_per_rad =
      std::abs((gripper.follower_position_open_m - gripper.follower_position_close_m) /
               (gripper.follower_joint_open_rad - gripper.follower_joint_close_rad));
  return finger_force_n * metres_per_rad / gripper.follower_servo_torque_constant_nm_per_a * 1000.0;
}

}  // namespace msact
