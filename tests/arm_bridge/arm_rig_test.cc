#include "services/arm_bridge/arm_rig.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <set>

#include "tests/arm_bridge/emulated_rig_fixture.h"
#include "tests/common/test_support.h"

namespace msact::arm_bridge {
namespace {

constexpr std::array<aloha::Side, 2> kSides = {aloha::Side::kLeft, aloha::Side::kRight};

TEST(ArmRigTest, EmulatedServosAreTheSpecsIdsWithShadowsAnsweringForTheirPrimary) {
  const ArmBridgeConfig config = ArmBridgeConfig::Aloha();
  const RobotConfig robot = RobotConfig::OriginalAloha();
  const ArmHardwareSpec& spec = config.spec(ArmRole::kFollower);
  const std::vector<dxl::EmulatedServoSpec> servos =
      EmulatedArmServos(ArmRole::kFollower, spec, robot, spec.safe_pose, 1'000'000);
  std::set<int> primaries, shadows;
  for (const dxl::EmulatedServoSpec& servo : servos) {
    EXPECT_EQ(servo.baud_register, 3) << "1 Mbps";
    (servo.secondary_id < 253 ? shadows : primaries).insert(servo.id);
  }
  for (const JointServoSpec& joint : spec.joints) {
    EXPECT_EQ(primaries.count(joint.id), 1u) << joint.name;
    if (joint.shadow_id) {
      EXPECT_EQ(shadows.count(*joint.shadow_id), 1u) << joint.name;
      const auto shadow = std::find_if(servos.begin(), servos.end(),
                                       [&](const auto& s) { return s.id == *joint.shadow_id; });
      EXPECT_EQ(shadow->secondary_id, joint.id);
      EXPECT_EQ(shadow->model, joint.model);
    }
  }
  EXPECT_EQ(servos.size(), spec.joints.size() + shadows.size());
  // A rate the X series has no register value for falls back to 1 Mbps.
  EXPECT_EQ(EmulatedArmServos(ArmRole::kLeader, config.spec(ArmRole::kLeader), robot,
                              config.spec(ArmRole::kLeader).safe_pose, 12345)[0]
                .baud_register,
            3);
}

TEST(ArmRigTest, ARigOpensOnlyTheArmsThatHaveAPathAndStartsThemAtTheSafePose) {
  EmulatedRigFixture rig(/*leaders=*/false);
  for (const aloha::Side side : kSides) {
    EXPECT_EQ(rig.arm(ArmRole::kLeader, side), nullptr);
    EXPECT_EQ(rig.rig->bus(ArmRole::kLeader, side), nullptr);
    EXPECT_EQ(rig.chain(ArmRole::kLeader, side), nullptr);
    DynamixelArm* arm = rig.arm(ArmRole::kFollower, side);
    ASSERT_NE(arm, nullptr);
    ASSERT_TRUE(arm->Read()) << arm->last_error();
    const ArmHardwareSpec& spec = rig.config.spec(ArmRole::kFollower);
    for (int j = 0; j < aloha::kJointsPerArm - 1; ++j) {  // arm joints [rad]
      EXPECT_NEAR(arm->state().position[j], spec.safe_pose[j], 0.01) << spec.joints[j].name;
    }
  }
  const auto paths = rig.emulated->paths();
  EXPECT_TRUE(paths[static_cast<int>(ArmRole::kLeader)][0].empty());
  EXPECT_NE(paths[static_cast<int>(ArmRole::kFollower)][0],
            paths[static_cast<int>(ArmRole::kFollower)][1]);
}

TEST(ArmRigTest, AnEmulatedRigLinksEachArmUnderItsConfiguredPortName) {
  const ArmBridgeConfig config = ArmBridgeConfig::Aloha();
  const RobotConfig robot = RobotConfig::OriginalAloha();
  msact::testing::ScopedTempDir dir("msact_arm_rig");
  EmulatedRig rig(config, robot, /*with_leaders=*/true, dxl::EmulatedBusOptions{},
                  dir.path().string());
  for (const ArmRole role : {ArmRole::kFollower, ArmRole::kLeader}) {
    for (const aloha::Side side : kSides) {
      const std::string& port = config.port(role, side);
      const std::string link = dir / port.substr(port.find_last_of('/') + 1);
      EXPECT_EQ(rig.paths()[static_cast<int>(role)][static_cast<int>(side)], link);
      EXPECT_EQ(access(link.c_str(), R_OK | W_OK), 0) << link;
    }
  }
}

TEST(ArmRigTest, AMissingDeviceIsASerialErrorNamingIt) {
  const ArmBridgeConfig config = ArmBridgeConfig::Aloha();
  const RobotConfig robot = RobotConfig::OriginalAloha();
  std::array<std::array<std::string, aloha::kNumArms>, 2> paths;
  paths[0][0] = "/dev/msact_no_such_adapter";
  try {
    ArmRig rig(&config, &robot, paths, ArmRig::Options{});
    FAIL() << "opened a missing device";
  } catch (const dxl::SerialError& error) {
    EXPECT_NE(std::string(error.what()).find("/dev/msact_no_such_adapter"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace msact::arm_bridge
