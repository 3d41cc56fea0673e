#include "services/arm_bridge/dynamixel_bus.h"

#include <gtest/gtest.h>

#include <memory>

#include "services/arm_bridge/arm_rig.h"
#include "services/arm_bridge/emulated_bus.h"

namespace msact::dxl {
namespace {

namespace a = address;
using arm_bridge::ArmBridgeConfig;
using arm_bridge::ArmRole;
using arm_bridge::EmulatedArmServos;

// One emulated follower arm (9 servos, shadows 3 and 5) behind a pty, at 1 Mbps wire timing,
// talked to through the same SerialPort and DynamixelBus the bridge uses with a U2D2.
class DynamixelBusTest : public ::testing::Test {
 protected:
  DynamixelBusTest()
      : config_(ArmBridgeConfig::Aloha()),
        robot_(RobotConfig::OriginalAloha()),
        chain_(EmulatedArmServos(ArmRole::kFollower, config_.follower, robot_, StartPose(),
                                 1'000'000)),
        server_(&chain_, EmulatedBusOptions{}),
        port_(server_.device_path(), SerialOptions{}),
        dut_(&port_, TestBusOptions()) {}

  // A generous margin: on a loaded test machine the emulator thread may wait for a CPU.
  static BusOptions TestBusOptions() {
    BusOptions options;
    options.timeout_margin_us = 50'000;
    return options;
  }

  std::array<double, 7> StartPose() const {
    std::array<double, 7> pose{};
    std::copy_n(robot_.start_pose.begin(), 7, pose.begin());
    return pose;
  }
  static std::vector<uint8_t> Le(uint32_t value, size_t size) {
    std::vector<uint8_t> out;
    AppendLe(&out, value, size);
    return out;
  }

  ArmBridgeConfig config_;
  RobotConfig robot_;
  EmulatedServoChain chain_;
  EmulatedBusServer server_;
  SerialPort port_;
  DynamixelBus dut_;
  const std::vector<uint8_t> all_ids_ = {1, 2, 4, 6, 7, 8, 9, 3, 5};
};

TEST_F(DynamixelBusTest, PingReadAndWriteOverThePty) {
  PingInfo info;
  ASSERT_TRUE(dut_.Ping(9, &info).ok());
  EXPECT_EQ(info.model_number, 1020);  // the gripper's XM430-W350
  ASSERT_TRUE(dut_.Write1(9, a::kLed, 1).accepted());
  const Reply led = dut_.Read(9, a::kLed, 1);
  ASSERT_TRUE(led.accepted());
  EXPECT_EQ(led.data[0], 1);
  const Reply refused = dut_.Write1(9, a::kModelNumber, 0);
  ASSERT_TRUE(refused.ok());
  EXPECT_EQ(refused.error, static_cast<uint8_t>(StatusError::kAccessError));
  EXPECT_EQ(dut_.Ping(77).result, CommResult::kTimeout);
}

TEST_F(DynamixelBusTest, ScanFindsAllNineServos) {
  const std::vector<PingInfo> found = dut_.Scan();
  ASSERT_EQ(found.size(), 9u);
  for (uint8_t id = 1; id <= 9; ++id) EXPECT_EQ(found[id - 1].id, id);
}

TEST_F(DynamixelBusTest, SyncReadOfAllServosAndSyncWriteMovesPrimariesAndShadows) {
  MultiReadResult result = dut_.SyncRead(kStateBlockAddress, kStateBlockSize, all_ids_);
  ASSERT_TRUE(result.all_ok());
  ASSERT_EQ(result.replies.size(), 9u);
  for (const Reply& reply : result.replies) EXPECT_EQ(reply.data.size(), kStateBlockSize);
  // Position mode everywhere, torque on through the primaries (the shadows follow).
  for (uint8_t id : {1, 2, 4, 6, 7, 8, 9}) {
    const Reply reply = dut_.Write1(id, a::kTorqueEnable, 1);
    ASSERT_TRUE(reply.accepted()) << int(id) << " " << CommResultName(reply.result) << " "
                                  << DescribeStatusError(reply.error);
  }
  EXPECT_TRUE(*chain_.TorqueEnabled(3));
  EXPECT_TRUE(*chain_.TorqueEnabled(5));
  std::vector<std::pair<uint8_t, std::vector<uint8_t>>> goals;
  for (uint8_t id : {1, 2, 4, 6, 7, 8, 9}) goals.emplace_back(id, Le(2100u + id, 4));
  ASSERT_TRUE(dut_.SyncWrite(a::kGoalPosition, 4, goals));
  usleep(1'500'000);
  result = dut_.SyncRead(a::kPresentPosition, 4, all_ids_);
  ASSERT_TRUE(result.all_ok());
  for (uint8_t id : {1, 2, 4, 6, 7, 8, 9}) {
    EXPECT_NEAR(ReadLeSigned(result.Find(id)->data.data(), 4), 2100 + id, 2) << int(id);
  }
  EXPECT_NEAR(ReadLeSigned(result.Find(3)->data.data(), 4), 2102, 2);  // shoulder shadow
  EXPECT_NEAR(ReadLeSigned(result.Find(5)->data.data(), 4), 2104, 2);  // elbow shadow
}

TEST_F(DynamixelBusTest, SplitSyncReadWaitsAtLeastTheWireTime) {
  const int64_t start = DefaultClock().MonotonicNs();
  ASSERT_TRUE(dut_.StartSyncRead(kStateBlockAddress, kStateBlockSize, all_ids_));
  const MultiReadResult result = dut_.FinishSyncRead();
  const int64_t elapsed_us = (DefaultClock().MonotonicNs() - start) / 1000;
  ASSERT_TRUE(result.all_ok());
  // 23 request bytes + 9 x 21 reply bytes at 10 us each: the emulator honours the wire time.
  EXPECT_GE(elapsed_us, 2000);
}

TEST_F(DynamixelBusTest, ALostReplyIsRetriedAndCounted) {
  chain_.DropReplies(4, 1);
  const MultiReadResult result = dut_.SyncRead(kStateBlockAddress, kStateBlockSize, all_ids_);
  EXPECT_TRUE(result.all_ok());
  EXPECT_EQ(dut_.counters().timeouts, 1);
  EXPECT_EQ(dut_.counters().retries, 1);
  chain_.DropReplies(9, 1);
  EXPECT_TRUE(dut_.Read(9, a::kPresentPosition, 4).ok());
  EXPECT_EQ(dut_.counters().retries, 2);
}

TEST_F(DynamixelBusTest, ABadCrcIsRetriedAndCounted) {
  chain_.CorruptReplies(6, 1);
  const MultiReadResult result = dut_.SyncRead(kStateBlockAddress, kStateBlockSize, all_ids_);
  EXPECT_TRUE(result.all_ok());
  EXPECT_EQ(dut_.counters().crc_errors, 1);
  chain_.CorruptReplies(6, 5);  // more than the retries
  const Reply reply = dut_.Read(6, a::kPresentPosition, 4);
  EXPECT_EQ(reply.result, CommResult::kCrcError);
}

TEST_F(DynamixelBusTest, AnUnpluggedServoTimesOutWhileTheOthersAnswer) {
  chain_.Unplug(3);
  const MultiReadResult result = dut_.SyncRead(kStateBlockAddress, kStateBlockSize, all_ids_);
  EXPECT_FALSE(result.all_ok());
  EXPECT_EQ(result.Find(3)->result, CommResult::kTimeout);
  for (uint8_t id : {1, 2, 4, 5, 6, 7, 8, 9}) EXPECT_TRUE(result.Find(id)->ok()) << int(id);
}

TEST_F(DynamixelBusTest, AnOverloadRaisesTheAlertBitAndReadsAsOverload) {
  chain_.LatchHardwareError(9, hardware_error::kOverload);
  const MultiReadResult result = dut_.SyncRead(kStateBlockAddress, kStateBlockSize, all_ids_);
  ASSERT_TRUE(result.all_ok());
  EXPECT_TRUE(result.Find(9)->alert());
  EXPECT_FALSE(result.Find(8)->alert());
  const Reply status = dut_.Read(9, a::kHardwareErrorStatus, 1);
  ASSERT_TRUE(status.ok());
  EXPECT_NE(DescribeHardwareError(status.data[0]).find("overload"), std::string::npos);
  EXPECT_TRUE(dut_.Reboot(9).ok());
  EXPECT_FALSE(dut_.Ping(9).alert());
}

TEST_F(DynamixelBusTest, BulkReadMixesAddressesAndLengths) {
  const MultiReadResult result =
      dut_.BulkRead({{1, a::kModelNumber, 2}, {9, a::kPresentTemperature, 1}});
  ASSERT_TRUE(result.all_ok());
  EXPECT_EQ(ReadLe(result.replies[0].data.data(), 2), 1120u);
  EXPECT_EQ(result.replies[1].data.size(), 1u);
}

}  // namespace
}  // namespace msact::dxl
