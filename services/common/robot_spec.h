#pragma once

#include <array>
#include <stdexcept>
#include <string>

namespace msact {

/// Thrown when a configuration file is missing, unparsable or inconsistent.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The ALOHA joint layout shared by every service: ACT's 14-vector
/// [left: waist, shoulder, elbow, forearm_roll, wrist_angle, wrist_rotate, gripper, right: same 7].
/// Code indexes the vector only through these constants, never with literals.
namespace aloha {

enum class Side { kLeft = 0, kRight = 1 };
enum class ArmJoint {
  kWaist = 0,
  kShoulder,
  kElbow,
  kForearmRoll,
  kWristAngle,
  kWristRotate,
  kGripper,
};

constexpr int kJointsPerArm = 7;
constexpr int kNumArms = 2;
constexpr int kNumJoints = kJointsPerArm * kNumArms;  ///< 14
constexpr double kControlRateHz = 50.0;
constexpr int64_t kControlPeriodUs = 20000;

/// Index of a joint in the 14-vector.
constexpr int JointIndex(Side side, ArmJoint joint) {
  return static_cast<int>(side) * kJointsPerArm + static_cast<int>(joint);
}
constexpr bool IsGripper(int index) {
  return index % kJointsPerArm == static_cast<int>(ArmJoint::kGripper);
}

/// Names in the 14-vector's order, e.g. "left_waist", "right_gripper".
const std::array<std::string, kNumJoints>& JointNames();

/// Camera names of the real rig, in their usual order.
const std::array<std::string, 4>& CameraNames();

/// The largest magnitude a joint value (position [rad], velocity [rad/s], gripper normalised)
/// can plausibly have; anything beyond is a corrupt file or message (3e38 has been seen) and is
/// refused by training and `msact-dataset verify`.
constexpr double kMaxPlausibleJointValue = 1000.0;

}  // namespace aloha

/// The 14 joints in ACT's layout: arm joints [rad], grippers normalised 0 (closed) .. 1 (open).
using JointVector = std::array<double, aloha::kNumJoints>;

/// The 7 joints of `side`'s arm out of the 14, in the arm's own order (waist .. gripper).
inline std::array<double, aloha::kJointsPerArm> OneArm(const JointVector& joints,
                                                       aloha::Side side) {
  std::array<double, aloha::kJointsPerArm> arm{};
  const int first = aloha::JointIndex(side, aloha::ArmJoint::kWaist);
  for (int j = 0; j < aloha::kJointsPerArm; ++j) arm[j] = joints[first + j];
  return arm;
}

/// Gripper calibration: how raw gripper readings map to the normalised 0 (closed) .. 1 (open)
/// value on LCM. Leader and follower grippers differ, and so do hardware revisions (original
/// ALOHA vs. the Trossen ALOHA 2 kits), which is why these live in a file, not in code.
struct GripperCalibration {
  double leader_joint_open_rad = 0;   ///< leader gripper joint angle when fully open [rad]
  double leader_joint_close_rad = 0;  ///< ... when closed [rad]
  double follower_joint_open_rad = 0;
  double follower_joint_close_rad = 0;
  double leader_position_open_m = 0;  ///< leader finger position when open [m]
  double leader_position_close_m = 0;
  double follower_position_open_m = 0;  ///< follower finger position when open [m]
  double follower_position_close_m = 0;
  /// [N m / A] torque constant of the follower's gripper servo: stall torque over stall current
  /// at 12 V (XM430-W350: 4.1 / 2.3). The sim reports its finger force as this servo's current.
  double follower_servo_torque_constant_nm_per_a = 4.1 / 2.3;
};

/// A robot configuration file (JSON): joint limits, gripper calibration and start pose of one
/// ALOHA rig. Loaded once at start-up by every service that needs it; immutable afterwards.
///
/// Limits are in the units of the LCM vector: [rad] for arm joints, normalised 0..1 for grippers.
struct RobotConfig {
  std::string name;
  std::array<double, aloha::kNumJoints> lower_limit{};
  std::array<double, aloha::kNumJoints> upper_limit{};
  std::array<double, aloha::kNumJoints> start_pose{};
  GripperCalibration gripper;

  /// The original ALOHA calibration (ACT's constants); what `config/robots/aloha_original.json`
  /// holds, and the default when no file is given.
  static RobotConfig OriginalAloha();

  /// Parses and validates. @throws ConfigError naming the file and the field at fault.
  static RobotConfig LoadFile(const std::string& path);
  /// @throws ConfigError. `origin` names the source in error messages.
  static RobotConfig FromJson(const std::string& json_text, const std::string& origin);
  std::string ToJson() const;

  /// Clamps each joint of `position` into [lower_limit, upper_limit].
  void ClampToLimits(double* position) const;

  // Gripper conversions between raw readings and the normalised LCM value.
  double NormalizeFollowerPosition(double position_m) const;
  double NormalizeLeaderPosition(double position_m) const;
  double NormalizeFollowerJoint(double joint_rad) const;
  double NormalizeLeaderJoint(double joint_rad) const;
  double FollowerJointFromNormalized(double normalized) const;
  /// [mA] the current the follower's gripper servo draws to exert `finger_force_n` [N] at the
  /// fingers: the torque through the linkage, whose ratio (finger travel per servo angle) the
  /// calibration gives, over the servo's torque constant. arm_state_t reports gripper effort in
  /// mA, as the real servo measures it; this is how the sim fills it.
  double FollowerGripperCurrentMa(double finger_force_n) const;
  double FollowerPositionFromNormalized(double normalized) const;
};

}  // namespace msact
