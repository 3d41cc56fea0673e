// The subcommands of msact-arm-bridge that run in process (app.cc): bus kinds, port
// directories, `keygen`, and `scan` against emulated servos on a pty. `run` and `emulate` run as
// processes in bridge_process_test.
#include "services/arm_bridge/app.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>

#include "services/arm_bridge/emulated_bus.h"
#include "services/arm_control/command_auth.h"
#include "tests/common/test_support.h"

namespace msact::arm_bridge {
namespace {

TEST(ArmBridgeAppTest, BusKindsAreNamedAndAnythingElseIsAConfigError) {
  EXPECT_EQ(ParseBusKind("serial"), BusKind::kSerial);
  EXPECT_EQ(ParseBusKind("emulated"), BusKind::kEmulated);
  EXPECT_EQ(ParseBusKind("mirror"), BusKind::kMirror);
  EXPECT_THROW(ParseBusKind("Serial"), ConfigError);
  EXPECT_THROW(ParseBusKind(""), ConfigError);
}

TEST(ArmBridgeAppTest, APortDirectoryReplacesOnlyTheDirectoryOfEachPort) {
  const ArmBridgeConfig config = ArmBridgeConfig::Aloha();
  const auto as_configured = PortsIn(config, "");
  const auto moved = PortsIn(config, "/tmp/rig");
  for (const ArmRole role : {ArmRole::kFollower, ArmRole::kLeader}) {
    for (const aloha::Side side : {aloha::Side::kLeft, aloha::Side::kRight}) {
      const std::string& port = config.port(role, side);
      const int r = static_cast<int>(role), s = static_cast<int>(side);
      EXPECT_EQ(as_configured[r][s], port);
      EXPECT_EQ(moved[r][s], "/tmp/rig/" + port.substr(port.find_last_of('/') + 1));
    }
  }
}

TEST(ArmBridgeAppTest, KeygenWritesAPrivateKeyAndOverwritesOnlyWhenForced) {
  msact::testing::ScopedTempDir dir("msact_keygen");
  const std::string path = dir / "command.key";
  ASSERT_EQ(RunKeygen(path, /*force=*/false), 0);
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600);
  std::string warning;
  const arm_control::CommandKey key = arm_control::CommandKey::LoadFile(path, &warning);
  EXPECT_EQ(key.bytes().size(), arm_control::CommandKey::kGeneratedBytes);
  EXPECT_EQ(warning, "");
  EXPECT_EQ(RunKeygen(path, /*force=*/false), 1);  // never replaces a key by accident
  EXPECT_EQ(arm_control::CommandKey::LoadFile(path).ToHex(), key.ToHex());
  ASSERT_EQ(RunKeygen(path, /*force=*/true), 0);
  EXPECT_NE(arm_control::CommandKey::LoadFile(path).ToHex(), key.ToHex());
  EXPECT_EQ(RunKeygen(dir / "absent/command.key", false), 1);
}

TEST(ArmBridgeAppTest, ScanListsEveryServoOnTheBusWithItsModelAndShadow) {
  const ArmBridgeConfig config = ArmBridgeConfig::Aloha();
  const RobotConfig robot = RobotConfig::OriginalAloha();
  const ArmHardwareSpec& spec = config.spec(ArmRole::kFollower);
  dxl::EmulatedServoChain chain(
      EmulatedArmServos(ArmRole::kFollower, spec, robot, spec.safe_pose, 1'000'000));
  dxl::EmulatedBusServer server(&chain, dxl::EmulatedBusOptions{});
  ::testing::internal::CaptureStdout();
  const int code = RunScan({server.device_path(), 1'000'000});
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(code, 0) << out;
  for (const JointServoSpec& joint : spec.joints) {
    EXPECT_NE(out.find("\n" + std::to_string(joint.id) + " "), std::string::npos)
        << joint.name << "\n"
        << out;
    EXPECT_NE(out.find(joint.model), std::string::npos) << out;
  }
  // At another line rate nothing answers, and scan says what to check.
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(RunScan({server.device_path(), 57'600}), 1);
  EXPECT_NE(::testing::internal::GetCapturedStdout().find("no servo answered"), std::string::npos);
}

}  // namespace
}  // namespace msact::arm_bridge
