#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "services/arm_bridge/control_table.h"
#include "services/common/robot_spec.h"

namespace msact::arm_bridge {

/// The two kinds of arm on an ALOHA rig.
enum class ArmRole {
  kFollower,  ///< ViperX 300 6DOF ("puppet"): commanded by the policy or by teleop
  kLeader,    ///< WidowX 250 6DOF ("master"): moved by a person during teleop
};
const char* ArmRoleName(ArmRole role);
/// "left follower", "right leader", ...: how logs and status_detail name an arm.
std::string ArmName(ArmRole role, aloha::Side side);

/// One logical joint and the servo(s) that drive it.
struct JointServoSpec {
  std::string name;                  ///< "waist" .. "gripper", in aloha::ArmJoint order
  uint8_t id = 0;                    ///< the servo that is commanded and answers
  std::optional<uint8_t> shadow_id;  ///< a second servo on the same joint (Secondary ID = id)
  std::string model;                 ///< e.g. "XM540-W270" (dxl::FindServoModel)
  double sign = 1.0;                 ///< +1 or -1: joint direction relative to servo ticks
  double offset_rad = 0.0;           ///< [rad] joint angle when the servo reads 2048 ticks
};

/// The servo layout and gripper geometry of one kind of arm (the same for left and right).
struct ArmHardwareSpec {
  std::string robot_model;  ///< "vx300s", "wx250s"
  std::array<JointServoSpec, aloha::kJointsPerArm> joints;
  dxl::OperatingMode arm_mode = dxl::OperatingMode::kPosition;
  dxl::OperatingMode gripper_mode = dxl::OperatingMode::kPosition;
  /// [mA] Current Limit written to the gripper servo at start-up (0: leave as is). With the
  /// gripper in current-based position mode this bounds the grasp force, which keeps the
  /// gripper servo from overloading when it closes on an object.
  double gripper_current_limit_ma = 0;
  /// Interbotix gripper linkage: finger position [m] = r sin(q) + sqrt(L^2 - (r cos(q))^2).
  double gripper_horn_radius_m = 0;
  double gripper_arm_length_m = 0;
  /// Normalised gripper position [0 closed .. 1 open] the start-up ceremony moves to.
  double gripper_rest = 0;
  /// Where the arm goes before torque-off at shut-down (it has no brakes) [rad; gripper 0..1].
  std::array<double, aloha::kJointsPerArm> safe_pose{};
};

/// Which device each arm is on, and how the servos are laid out: the bridge's half of the
/// robot description (joint limits, start pose and gripper calibration are the RobotConfig's).
/// Loaded from config/arm_bridge/*.json at start-up; immutable afterwards.
struct ArmBridgeConfig {
  int baud_rate = 1'000'000;    ///< [bit/s] ALOHA runs its buses at 1 Mbps
  int64_t return_delay_us = 0;  ///< [us] the servos' Return Delay Time
  std::array<std::string, aloha::kNumArms> follower_ports;  ///< by aloha::Side
  std::array<std::string, aloha::kNumArms> leader_ports;
  ArmHardwareSpec follower;
  ArmHardwareSpec leader;

  /// ALOHA's layout (Interbotix vx300s / wx250s, IDs 1..9, shadows 3 and 5, udev port names);
  /// what config/arm_bridge/aloha.json holds.
  static ArmBridgeConfig Aloha();
  /// @throws ConfigError naming the file and the field at fault.
  static ArmBridgeConfig LoadFile(const std::string& path);
  static ArmBridgeConfig FromJson(const std::string& json_text, const std::string& origin);
  std::string ToJson() const;

  const ArmHardwareSpec& spec(ArmRole role) const {
    return role == ArmRole::kFollower ? follower : leader;
  }
  const std::string& port(ArmRole role, aloha::Side side) const {
    return (role == ArmRole::kFollower ? follower_ports : leader_ports)[static_cast<int>(side)];
  }
};

/// Gripper finger position [m] of an Interbotix gripper at servo angle `joint_rad`.
double GripperFingerPosition(double joint_rad, double horn_radius_m, double arm_length_m);
/// d(finger position)/d(joint angle) [m/rad].
double GripperFingerSlope(double joint_rad, double horn_radius_m, double arm_length_m);

/// Unit conversions of one arm between servo values and the LCM 7-vector of arm_state_t /
/// arm_command_t [rad; gripper normalised 0..1]. Follows ACT's asymmetry: a follower's observed
/// gripper is its normalised finger *position*, a leader's (and every command's) gripper is the
/// normalised gripper *joint*. Immutable; the configs are borrowed and must outlive it.
class ArmCodec {
 public:
  ArmCodec(ArmRole role, const ArmHardwareSpec* spec, const RobotConfig* robot);

  double JointFromTicks(int joint, int32_t ticks) const;  ///< [rad]
  int32_t TicksFromJoint(int joint, double joint_rad) const;
  /// LCM state value of joint `joint` at servo angle `joint_rad`.
  double StatePosition(int joint, double joint_rad) const;
  /// LCM state velocity [rad/s; gripper normalised units/s].
  double StateVelocity(int joint, double joint_rad, double joint_velocity) const;
  /// LCM effort: [N m] for arm joints (current x torque constant), [mA] for the gripper.
  double StateEffort(int joint, double current_ma) const;
  /// The servo angle [rad] that a commanded LCM value asks for (gripper: normalised joint).
  double JointFromCommand(int joint, double command) const;
  /// The normalised command value that asks for servo angle `joint_rad` (inverse of the above;
  /// for a leader: its own normalised gripper joint, which is what teleop forwards).
  double CommandFromJoint(int joint, double joint_rad) const;

  ArmRole role() const { return role_; }
  const ArmHardwareSpec& spec() const { return *spec_; }

 private:
  ArmRole role_;
  const ArmHardwareSpec* spec_;
  const RobotConfig* robot_;
  std::array<double, aloha::kJointsPerArm> torque_constant_{};
};

}  // namespace msact::arm_bridge
