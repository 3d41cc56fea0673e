#include "services/common/robot_spec.h"

#include <gtest/gtest.h>

namespace msact {
namespace {

const std::string kConfigDir = std::string(MSACT_SOURCE_DIR) + "/config/robots/";

TEST(RobotSpecTest, LayoutMatchesAct) {
  EXPECT_EQ(aloha::kNumJoints, 14);
  EXPECT_EQ(aloha::JointIndex(aloha::Side::kRight, aloha::ArmJoint::kWaist), 7);
  EXPECT_EQ(aloha::JointIndex(aloha::Side::kLeft, aloha::ArmJoint::kGripper), 6);
  EXPECT_EQ(aloha::JointNames()[13], "right_gripper");
  EXPECT_TRUE(aloha::IsGripper(13));
  EXPECT_FALSE(aloha::IsGripper(12));
}

TEST(RobotSpecTest, ShippedFileEqualsBuiltInOriginal) {
  const RobotConfig file = RobotConfig::LoadFile(kConfigDir + "aloha_original.json");
  const RobotConfig builtin = RobotConfig::OriginalAloha();
  EXPECT_EQ(file.lower_limit, builtin.lower_limit);
  EXPECT_EQ(file.upper_limit, builtin.upper_limit);
  EXPECT_EQ(file.start_pose, builtin.start_pose);
  EXPECT_DOUBLE_EQ(file.gripper.follower_joint_open_rad, builtin.gripper.follower_joint_open_rad);
  // And the JSON writer round-trips.
  const RobotConfig again = RobotConfig::FromJson(builtin.ToJson(), "round trip");
  EXPECT_EQ(again.upper_limit, builtin.upper_limit);
  EXPECT_DOUBLE_EQ(again.gripper.leader_position_close_m, builtin.gripper.leader_position_close_m);
}

TEST(RobotSpecTest, CalibrationsDifferAndNormaliseToUnitRange) {
  const RobotConfig original = RobotConfig::LoadFile(kConfigDir + "aloha_original.json");
  const RobotConfig trossen = RobotConfig::LoadFile(kConfigDir + "aloha_trossen.json");
  EXPECT_NE(original.gripper.leader_joint_open_rad, trossen.gripper.leader_joint_open_rad);
  for (const RobotConfig* c : {&original, &trossen}) {
    const GripperCalibration& g = c->gripper;
    EXPECT_DOUBLE_EQ(c->NormalizeFollowerPosition(g.follower_position_open_m), 1.0);
    EXPECT_DOUBLE_EQ(c->NormalizeFollowerPosition(g.follower_position_close_m), 0.0);
    EXPECT_DOUBLE_EQ(c->NormalizeLeaderJoint(g.leader_joint_open_rad), 1.0);
    EXPECT_NEAR(c->FollowerJointFromNormalized(c->NormalizeFollowerJoint(0.3)), 0.3, 1e-12);
    EXPECT_NEAR(c->NormalizeFollowerPosition(c->FollowerPositionFromNormalized(0.25)), 0.25, 1e-12);
  }
}

// arm_state_t's gripper effort is in mA: a finger force becomes the servo current that exerts it.
TEST(RobotSpecTest, FingerForceBecomesTheGripperServosCurrent) {
  const RobotConfig robot = RobotConfig::OriginalAloha();
  // (0.05800 - 0.01844) m over (1.4910 + 0.6213) rad through an XM430-W350 (4.1 N m / 2.3 A).
  const double expected_ma_per_n = (0.05800 - 0.01844) / (1.4910 + 0.6213) / (4.1 / 2.3) * 1000;
  EXPECT_NEAR(robot.FollowerGripperCurrentMa(1.0), expected_ma_per_n, 1e-9);
  EXPECT_NEAR(expected_ma_per_n, 10.5, 0.1);
  EXPECT_NEAR(robot.FollowerGripperCurrentMa(-20.0), -20 * expected_ma_per_n, 1e-9);
  // A rig with another servo says so in its file, and the file round-trips it.
  RobotConfig other = robot;
  other.gripper.follower_servo_torque_constant_nm_per_a = 2.0;
  const RobotConfig again = RobotConfig::FromJson(other.ToJson(), "round trip");
  EXPECT_DOUBLE_EQ(again.gripper.follower_servo_torque_constant_nm_per_a, 2.0);
  other.gripper.follower_servo_torque_constant_nm_per_a = 0;
  EXPECT_THROW(RobotConfig::FromJson(other.ToJson(), "zero"), ConfigError);
}

TEST(RobotSpecTest, ClampsToJointLimits) {
  const RobotConfig config = RobotConfig::OriginalAloha();
  double position[aloha::kNumJoints] = {};
  position[1] = -5.0;  // shoulder below its limit
  position[13] = 1.5;  // gripper beyond open
  config.ClampToLimits(position);
  EXPECT_DOUBLE_EQ(position[1], config.lower_limit[1]);
  EXPECT_DOUBLE_EQ(position[13], 1.0);
}

TEST(RobotSpecTest, BadFilesGiveErrorsNamingTheProblem) {
  EXPECT_THROW(RobotConfig::LoadFile("/nonexistent/robot.json"), ConfigError);
  EXPECT_THROW(RobotConfig::FromJson("{not json", "x"), ConfigError);
  std::string json = RobotConfig::OriginalAloha().ToJson();
  try {
    RobotConfig::FromJson(json.replace(json.find("\"gripper\""), 9, "\"grip\""), "robot.json");
    FAIL() << "missing gripper accepted";
  } catch (const ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("robot.json"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find("gripper"), std::string::npos);
  }
  // Limits in the wrong order.
  std::string swapped = R"({"lower_limit": [1,1,1,1,1,1,1], "upper_limit": [0,0,0,0,0,0,0],
    "start_pose": [0,0,0,0,0,0,0], "gripper": {}})";
  EXPECT_THROW(RobotConfig::FromJson(swapped, "x"), ConfigError);
  // Arrays of the wrong length.
  std::string short_array = R"({"lower_limit": [0], "upper_limit": [1], "start_pose": [0]})";
  EXPECT_THROW(RobotConfig::FromJson(short_array, "x"), ConfigError);
  // JSON of another type than a field's: a ConfigError naming the file, no bare type_error.
  for (const std::string& text : {std::string("[1, 2]"), std::string("\"robot\""),
                                  json.replace(json.find("\"name\""), 6, "\"name\": 7, \"x\"")}) {
    try {
      RobotConfig::FromJson(text, "robot.json");
      ADD_FAILURE() << "accepted " << text;
    } catch (const ConfigError& error) {
      EXPECT_NE(std::string(error.what()).find("robot.json"), std::string::npos) << error.what();
    }
  }
}

}  // namespace
}  // namespace msact
