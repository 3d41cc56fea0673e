#include "services/arm_bridge/emulated_bus.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <memory>

#include "services/arm_bridge/arm_rig.h"
#include "services/arm_bridge/dynamixel_bus.h"
#include "services/arm_bridge/protocol2.h"
#include "services/arm_bridge/serial_port.h"
#include "tests/common/test_support.h"

namespace msact::dxl {
namespace {

using arm_bridge::ArmBridgeConfig;
using arm_bridge::ArmRole;
using arm_bridge::EmulatedArmServos;

// One emulated follower arm (9 servos) at 1 Mbps, served on a pty.
class EmulatedBusTest : public ::testing::Test {
 protected:
  EmulatedBusTest()
      : config_(ArmBridgeConfig::Aloha()),
        robot_(RobotConfig::OriginalAloha()),
        chain_(EmulatedArmServos(ArmRole::kFollower, config_.follower, robot_, StartPose(),
                                 1'000'000)) {}

  std::array<double, 7> StartPose() const {
    std::array<double, 7> pose{};
    std::copy_n(robot_.start_pose.begin(), 7, pose.begin());
    return pose;
  }

  // Writes `instruction` to `port` and decodes what comes back within 200 ms.
  static std::vector<Packet> Exchange(SerialPort* port, const std::vector<uint8_t>& instruction) {
    EXPECT_TRUE(port->Write(instruction.data(), instruction.size()));
    PacketParser parser;
    std::vector<Packet> replies;
    uint8_t buffer[256];
    for (int reads = 0; reads < 20 && replies.empty(); ++reads) {
      const ssize_t n = port->Read(buffer, sizeof(buffer), 10'000);
      if (n > 0) parser.Feed(buffer, static_cast<size_t>(n));
      Packet packet;
      while (parser.Next(&packet) == PacketParser::Event::kPacket) replies.push_back(packet);
    }
    return replies;
  }

  ArmBridgeConfig config_;
  RobotConfig robot_;
  EmulatedServoChain chain_;
  msact::testing::ScopedTempDir dir_{"msact_emulated_bus"};
};

TEST_F(EmulatedBusTest, AnswersAPingOnThePtyAsTheServoWould) {
  EmulatedBusServer dut(&chain_, EmulatedBusOptions{});
  EXPECT_EQ(dut.device_path(), dut.pty_path());
  SerialPort port(dut.device_path(), SerialOptions{});
  const std::vector<Packet> replies = Exchange(&port, PingPacket(1));
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_TRUE(replies[0].is_status());
  EXPECT_EQ(replies[0].id, 1);
  EXPECT_EQ(replies[0].error, 0);
  EXPECT_EQ(replies[0].params.size(), 3u);  // model number (2 bytes), firmware version
  // An ID nobody has gets no answer.
  EXPECT_TRUE(Exchange(&port, PingPacket(42)).empty());
}

TEST_F(EmulatedBusTest, ThePtySurvivesTheClientClosingAndReopeningIt) {
  EmulatedBusServer dut(&chain_, EmulatedBusOptions{});
  {
    SerialPort first(dut.device_path(), SerialOptions{});
    ASSERT_EQ(Exchange(&first, PingPacket(2)).size(), 1u);
  }
  SerialPort second(dut.device_path(), SerialOptions{});
  EXPECT_EQ(Exchange(&second, PingPacket(2)).size(), 1u);
}

TEST_F(EmulatedBusTest, ALinkNamedLikeTheDeviceReplacesAnOldLinkAndGoesAway) {
  const std::string link = dir_ / "ttyDXL_puppet_left";
  ASSERT_EQ(symlink("/dev/null", link.c_str()), 0);  // left behind by a killed emulator
  {
    EmulatedBusOptions options;
    options.link_path = link;
    EmulatedBusServer dut(&chain_, options);
    EXPECT_EQ(dut.device_path(), link);
    char target[128] = {};
    ASSERT_GT(readlink(link.c_str(), target, sizeof(target) - 1), 0);
    EXPECT_EQ(std::string(target), dut.pty_path());
    SerialPort port(dut.device_path(), SerialOptions{});
    EXPECT_EQ(Exchange(&port, PingPacket(1)).size(), 1u);
  }
  struct stat st {};
  EXPECT_NE(lstat(link.c_str(), &st), 0) << "the link outlived the server";
}

TEST_F(EmulatedBusTest, ARealFileWhereTheLinkShouldBeIsLeftAloneAndNamed) {
  const std::string path = dir_ / "ttyDXL_puppet_left";
  std::ofstream(path) << "not a link";
  EmulatedBusOptions options;
  options.link_path = path;
  try {
    EmulatedBusServer dut(&chain_, options);
    FAIL() << "replaced a regular file";
  } catch (const SerialError& error) {
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
  }
  std::ifstream kept(path);
  std::string text;
  std::getline(kept, text);
  EXPECT_EQ(text, "not a link");
}

TEST_F(EmulatedBusTest, AWrongLineRateGetsNoAnswer) {
  // The emulated servos listen at their Baud Rate register's 1 Mbps only, as real servos
  // ignore what arrives at another rate.
  EmulatedBusServer server(&chain_, EmulatedBusOptions{});
  SerialOptions slow;
  slow.baud_rate = 57'600;
  SerialPort port(server.device_path(), slow);
  DynamixelBus bus(&port, BusOptions{});
  EXPECT_EQ(bus.Ping(1).result, CommResult::kTimeout);
  EXPECT_GT(server.ignored_wrong_baud(), 0);
}

}  // namespace
}  // namespace msact::dxl
