#include "services/arm_bridge/arm_config.h"

#include <gtest/gtest.h>

#include <cmath>

namespace msact::arm_bridge {
namespace {

constexpr int kGripper = static_cast<int>(aloha::ArmJoint::kGripper);

TEST(ArmBridgeConfigTest, TheShippedAlohaFileIsTheBuiltInLayout) {
  const ArmBridgeConfig file =
      ArmBridgeConfig::LoadFile(std::string(MSACT_SOURCE_DIR) + "/config/arm_bridge/aloha.json");
  EXPECT_EQ(file.ToJson(), ArmBridgeConfig::Aloha().ToJson());
}

TEST(ArmBridgeConfigTest, AlohaLayoutHasInterbotixIdsShadowsAndModes) {
  const ArmBridgeConfig dut = ArmBridgeConfig::Aloha();
  const uint8_t ids[] = {1, 2, 4, 6, 7, 8, 9};
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    EXPECT_EQ(dut.follower.joints[j].id, ids[j]);
    EXPECT_EQ(dut.leader.joints[j].id, ids[j]);
  }
  EXPECT_EQ(dut.follower.joints[1].shadow_id, std::optional<uint8_t>(3));
  EXPECT_EQ(dut.follower.joints[2].shadow_id, std::optional<uint8_t>(5));
  EXPECT_FALSE(dut.follower.joints[0].shadow_id.has_value());
  EXPECT_EQ(dut.follower.gripper_mode, dxl::OperatingMode::kCurrentBasedPosition);
  EXPECT_EQ(dut.leader.gripper_mode, dxl::OperatingMode::kPosition);
  EXPECT_GT(dut.follower.gripper_current_limit_ma, 0);
  EXPECT_EQ(dut.port(ArmRole::kLeader, aloha::Side::kRight), "/dev/ttyDXL_master_right");
}

TEST(ArmBridgeConfigTest, BadFilesNameTheFieldAtFault) {
  const std::string good = ArmBridgeConfig::Aloha().ToJson();
  auto expect_error = [](const std::string& text, const std::string& fragment) {
    try {
      ArmBridgeConfig::FromJson(text, "test.json");
      ADD_FAILURE() << "accepted: " << fragment;
    } catch (const ConfigError& error) {
      EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
    }
  };
  expect_error("{", "not valid JSON");
  auto with = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return text.replace(at, from.size(), to);
  };
  expect_error(with("\"XM540-W270\"", "\"XM999\""), "unknown servo model");
  expect_error(with("\"id\": 4", "\"id\": 2"), "unique servo ID");
  expect_error(with("\"name\": \"elbow\"", "\"name\": \"knee\""), "expected joint 'elbow'");
  expect_error(with("\"current_based_position\"", "\"teleport\""), "unknown operating mode");
  expect_error(with("\"gripper_arm_length_m\": 0.036", "\"gripper_arm_length_m\": 0.001"),
               "longer than the horn");
  // Values of another JSON type than the field's: a clear error naming the field, no bare
  // library type_error.
  expect_error(with("\"safe_pose\": [", "\"safe_pose\": [\"zero\", "), "'safe_pose' must hold 7");
  expect_error(with("\"follower_ports\": [", "\"follower_ports\": [3, "),
               "'follower_ports' must be [left, right]");
}

TEST(GripperGeometryTest, FollowerFingerPositionMatchesAlohaCalibration) {
  // ALOHA's constants are consistent through the Interbotix linkage: the follower gripper
  // joint at open/close puts the finger at the open/close position.
  const ArmBridgeConfig config = ArmBridgeConfig::Aloha();
  const RobotConfig robot = RobotConfig::OriginalAloha();
  const double r = config.follower.gripper_horn_radius_m;
  const double l = config.follower.gripper_arm_length_m;
  EXPECT_NEAR(GripperFingerPosition(robot.gripper.follower_joint_open_rad, r, l),
              robot.gripper.follower_position_open_m, 5e-4);
  EXPECT_NEAR(GripperFingerPosition(robot.gripper.follower_joint_close_rad, r, l),
              robot.gripper.follower_position_close_m, 5e-4);
  // The analytic slope agrees with a finite difference.
  for (double q : {-0.5, 0.0, 0.7, 1.4}) {
    const double h = 1e-6;
    const double numeric =
        (GripperFingerPosition(q + h, r, l) - GripperFingerPosition(q - h, r, l)) / (2 * h);
    EXPECT_NEAR(GripperFingerSlope(q, r, l), numeric, 1e-6);
  }
}

class ArmCodecTest : public ::testing::Test {
 protected:
  ArmBridgeConfig config_ = ArmBridgeConfig::Aloha();
  RobotConfig robot_ = RobotConfig::OriginalAloha();
};

TEST_F(ArmCodecTest, TicksAndRadiansRoundTripWithSignAndOffset) {
  config_.follower.joints[3].sign = -1.0;
  config_.follower.joints[3].offset_rad = 0.25;
  const ArmCodec dut(ArmRole::kFollower, &config_.follower, &robot_);
  EXPECT_DOUBLE_EQ(dut.JointFromTicks(0, 2048), 0.0);
  EXPECT_NEAR(dut.JointFromTicks(0, 3072), M_PI / 2, 1e-12);
  EXPECT_NEAR(dut.JointFromTicks(3, 2048), 0.25, 1e-12);
  EXPECT_NEAR(dut.JointFromTicks(3, 3072), 0.25 - M_PI / 2, 1e-12);
  for (int ticks : {0, 100, 2048, 3000, 4095}) {
    for (int j : {0, 3}) EXPECT_EQ(dut.TicksFromJoint(j, dut.JointFromTicks(j, ticks)), ticks);
  }
}

TEST_F(ArmCodecTest, GripperFollowsActsAsymmetry) {
  const ArmCodec follower(ArmRole::kFollower, &config_.follower, &robot_);
  const ArmCodec leader(ArmRole::kLeader, &config_.leader, &robot_);
  const GripperCalibration& g = robot_.gripper;
  // Commands are normalised gripper *joints*.
  EXPECT_NEAR(follower.JointFromCommand(kGripper, 1.0), g.follower_joint_open_rad, 1e-12);
  EXPECT_NEAR(follower.JointFromCommand(kGripper, 0.0), g.follower_joint_close_rad, 1e-12);
  EXPECT_NEAR(follower.CommandFromJoint(kGripper, g.follower_joint_open_rad), 1.0, 1e-12);
  // The follower's observed gripper is its normalised finger *position*.
  EXPECT_NEAR(follower.StatePosition(kGripper, g.follower_joint_open_rad), 1.0, 0.02);
  EXPECT_NEAR(follower.StatePosition(kGripper, g.follower_joint_close_rad), 0.0, 0.02);
  // A leader reports (and teleop forwards) its normalised gripper joint.
  const double mid = 0.5 * (g.leader_joint_open_rad + g.leader_joint_close_rad);
  EXPECT_NEAR(leader.StatePosition(kGripper, mid), 0.5, 1e-12);
  EXPECT_NEAR(leader.CommandFromJoint(kGripper, mid), 0.5, 1e-12);
  EXPECT_NEAR(leader.JointFromCommand(kGripper, 0.5), mid, 1e-12);
  // Arm joints pass through.
  EXPECT_DOUBLE_EQ(follower.StatePosition(1, -0.5), -0.5);
  EXPECT_DOUBLE_EQ(follower.JointFromCommand(1, -0.5), -0.5);
}

TEST_F(ArmCodecTest, EffortIsNewtonMetresForJointsAndMilliampsForTheGripper) {
  const ArmCodec dut(ArmRole::kFollower, &config_.follower, &robot_);
  EXPECT_NEAR(dut.StateEffort(0, 1000.0), 10.6 / 4.4, 1e-9);  // XM540-W270, 1 A
  EXPECT_DOUBLE_EQ(dut.StateEffort(kGripper, 250.0), 250.0);
}

}  // namespace
}  // namespace msact::arm_bridge
