#include "services/arm_bridge/emulated_servo_chain.h"

#include <gtest/gtest.h>

namespace msact::dxl {
namespace {

namespace a = address;
constexpr int64_t kMs = 1'000'000;  // [ns]

// A chain answered directly, without a pty: instruction packets in, status packets out, on a
// simulated clock.
class EmulatedChainTest : public ::testing::Test {
 protected:
  EmulatedChainTest()
      : dut_({{1, "XM540-W270"},
              {2, "XM540-W270"},
              {3, "XM540-W270", /*secondary_id=*/2},
              {9, "XM430-W350"},
              {8, "XL430-W250"}}) {}

  std::vector<Packet> Send(const std::vector<uint8_t>& instruction) {
    Packet packet;
    EXPECT_TRUE(DecodePacket(instruction, &packet));
    std::vector<Packet> replies;
    for (const EmulatedServoChain::Reply& reply : dut_.Handle(packet, now_)) {
      Packet status;
      if (DecodePacket(reply.bytes, &status)) {
        replies.push_back(status);
      } else {
        replies.push_back(Packet{0xFF, 0, 0xFF, {}});  // marks an undecodable (bad CRC) reply
      }
    }
    return replies;
  }
  uint8_t WriteError(uint8_t id, uint16_t address, std::vector<uint8_t> data) {
    const std::vector<Packet> replies = Send(WritePacket(id, address, data));
    EXPECT_EQ(replies.size(), 1u);
    return replies.empty() ? 0xFF : replies[0].error;
  }
  void Advance(int64_t ns) {
    now_ += ns;
    dut_.AdvanceTo(now_);
  }
  static std::vector<uint8_t> Le(uint32_t value, size_t size) {
    std::vector<uint8_t> out;
    AppendLe(&out, value, size);
    return out;
  }

  EmulatedServoChain dut_;
  int64_t now_ = 0;
};

TEST_F(EmulatedChainTest, PingAnswersModelAndBroadcastPingAnswersInIdOrder) {
  std::vector<Packet> replies = Send(PingPacket(1));
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(ReadLe(replies[0].params.data(), 2), 1120u);  // XM540-W270
  replies = Send(PingPacket(kBroadcastId));
  ASSERT_EQ(replies.size(), 5u);
  EXPECT_EQ(replies[0].id, 1);
  EXPECT_EQ(replies[2].id, 3);
  EXPECT_EQ(replies[4].id, 9);
  EXPECT_TRUE(Send(PingPacket(42)).empty());
}

TEST_F(EmulatedChainTest, EepromIsLockedWhileTorqueIsOnAndRangesAreChecked) {
  EXPECT_EQ(WriteError(1, a::kOperatingMode, {5}), 0);
  EXPECT_EQ(WriteError(1, a::kTorqueEnable, {1}), 0);
  EXPECT_EQ(WriteError(1, a::kOperatingMode, {3}), static_cast<uint8_t>(StatusError::kAccessError));
  EXPECT_EQ(WriteError(1, a::kTorqueEnable, {0}), 0);
  EXPECT_EQ(WriteError(1, a::kOperatingMode, {2}),
            static_cast<uint8_t>(StatusError::kDataRangeError));
  EXPECT_EQ(WriteError(1, a::kPresentPosition, Le(0, 4)),
            static_cast<uint8_t>(StatusError::kAccessError));
  EXPECT_EQ(WriteError(1, a::kGoalPosition, Le(0, 2)),
            static_cast<uint8_t>(StatusError::kDataLengthError));
  EXPECT_EQ(WriteError(9, a::kCurrentLimit, Le(2000, 2)),
            static_cast<uint8_t>(StatusError::kDataRangeError));
  EXPECT_EQ(WriteError(9, a::kCurrentLimit, Le(300, 2)), 0);
  EXPECT_EQ(*dut_.CurrentLimit(9), 300);
  // XL430-W250: no current sensing, so no current-based position mode.
  EXPECT_EQ(WriteError(8, a::kOperatingMode, {5}),
            static_cast<uint8_t>(StatusError::kDataRangeError));
  // Position mode keeps goals within the position limits.
  EXPECT_EQ(WriteError(1, a::kOperatingMode, {3}), 0);
  EXPECT_EQ(WriteError(1, a::kGoalPosition, Le(5000, 4)),
            static_cast<uint8_t>(StatusError::kDataLimitError));
}

TEST_F(EmulatedChainTest, ShadowFollowsItsSecondaryIdSilentlyAndOnlyInRam) {
  EXPECT_EQ(WriteError(2, a::kTorqueEnable, {1}), 0);  // ID 3 (secondary 2) turns on too
  EXPECT_TRUE(*dut_.TorqueEnabled(3));
  const std::vector<Packet> replies =
      Send(SyncWritePacket(a::kGoalPosition, 4, {{2, Le(2500, 4)}}));
  EXPECT_TRUE(replies.empty());
  EXPECT_EQ(*dut_.GoalPosition(2), 2500);
  EXPECT_EQ(*dut_.GoalPosition(3), 2500);
  Advance(1000 * kMs);
  EXPECT_NEAR(*dut_.PresentPosition(3), 2500, 2);
  EXPECT_NEAR(*dut_.PresentPosition(2), 2500, 2);
  // A read of the shadow's own ID is answered by the shadow.
  const std::vector<Packet> read = Send(ReadPacket(3, a::kPresentPosition, 4));
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].id, 3);
  // EEPROM is out of the secondary ID's reach.
  EXPECT_EQ(WriteError(2, a::kTorqueEnable, {0}), 0);
  EXPECT_EQ(WriteError(2, a::kOperatingMode, {4}), 0);
  EXPECT_EQ(*dut_.Mode(2), OperatingMode::kExtendedPosition);
  EXPECT_EQ(*dut_.Mode(3), OperatingMode::kPosition);
}

TEST_F(EmulatedChainTest, MovesTowardTheGoalUnderTheVelocityLimit) {
  WriteError(1, a::kTorqueEnable, {1});
  const int32_t start = *dut_.PresentPosition(1);
  WriteError(1, a::kGoalPosition, Le(static_cast<uint32_t>(start + 2000), 4));
  Advance(200 * kMs);
  const int32_t after_200ms = *dut_.PresentPosition(1);
  // Velocity limit 131 x 0.229 rpm = 2048 ticks/s: at most ~410 ticks in 200 ms.
  EXPECT_GT(after_200ms - start, 300);
  EXPECT_LT(after_200ms - start, 430);
  const std::vector<Packet> velocity = Send(ReadPacket(1, a::kPresentVelocity, 4));
  EXPECT_GT(ReadLeSigned(velocity[0].params.data(), 4), 100);
  Advance(2000 * kMs);
  EXPECT_NEAR(*dut_.PresentPosition(1), start + 2000, 2);
}

TEST_F(EmulatedChainTest, BlockedGripperSaturatesAtGoalCurrentInCurrentBasedPositionMode) {
  WriteError(9, a::kOperatingMode, {static_cast<uint8_t>(OperatingMode::kCurrentBasedPosition)});
  WriteError(9, a::kCurrentLimit, Le(300, 2));
  WriteError(9, a::kTorqueEnable, {1});
  const int32_t start = *dut_.PresentPosition(9);
  dut_.SetObstacle(9, start - 200);  // an object between the fingers
  WriteError(9, a::kGoalPosition, Le(static_cast<uint32_t>(start - 1000), 4));
  Advance(3000 * kMs);
  EXPECT_NEAR(*dut_.PresentPosition(9), start - 200, 1);
  EXPECT_EQ(*dut_.PresentCurrent(9), -300);  // squeezing at the limit, not more
  EXPECT_EQ(*dut_.HardwareError(9), 0);
  EXPECT_TRUE(*dut_.TorqueEnabled(9));
}

TEST_F(EmulatedChainTest, BlockedServoInPositionModeOverloadsAndNeedsAReboot) {
  WriteError(9, a::kTorqueEnable, {1});
  const int32_t start = *dut_.PresentPosition(9);
  dut_.SetObstacle(9, start - 200);
  WriteError(9, a::kGoalPosition, Le(static_cast<uint32_t>(start - 1000), 4));
  Advance(500 * kMs);
  EXPECT_EQ(*dut_.HardwareError(9), 0);
  Advance(1500 * kMs);
  EXPECT_EQ(*dut_.HardwareError(9), hardware_error::kOverload);
  EXPECT_FALSE(*dut_.TorqueEnabled(9));
  std::vector<Packet> replies = Send(ReadPacket(9, a::kHardwareErrorStatus, 1));
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].error, kAlertBit);
  EXPECT_EQ(replies[0].params[0], hardware_error::kOverload);
  EXPECT_EQ(WriteError(9, a::kTorqueEnable, {1}) & 0x7F,
            static_cast<uint8_t>(StatusError::kResultFail));
  replies = Send(RebootPacket(9));
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(*dut_.HardwareError(9), 0);
  EXPECT_EQ(Send(PingPacket(9))[0].error, 0);
}

TEST_F(EmulatedChainTest, SyncAndBulkReadAnswerInRequestOrder) {
  std::vector<Packet> replies = Send(SyncReadPacket(a::kPresentPosition, 4, {9, 1, 3}));
  ASSERT_EQ(replies.size(), 3u);
  EXPECT_EQ(replies[0].id, 9);
  EXPECT_EQ(replies[1].id, 1);
  EXPECT_EQ(replies[2].id, 3);
  EXPECT_EQ(replies[1].params.size(), 4u);
  replies = Send(BulkReadPacket({{2, a::kModelNumber, 2}, {9, a::kPresentTemperature, 1}}));
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(ReadLe(replies[0].params.data(), 2), 1120u);
  EXPECT_EQ(replies[1].params.size(), 1u);
}

TEST_F(EmulatedChainTest, InjectedFaultsShapeTheReplies) {
  dut_.DropReplies(1, 1);
  EXPECT_TRUE(Send(PingPacket(1)).empty());
  EXPECT_EQ(Send(PingPacket(1)).size(), 1u);
  dut_.CorruptReplies(1, 1);
  std::vector<Packet> replies = Send(PingPacket(1));
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].error, 0xFF);  // did not decode
  dut_.Unplug(2);
  replies = Send(SyncReadPacket(a::kPresentPosition, 4, {1, 2, 3}));
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[0].id, 1);
  EXPECT_EQ(replies[1].id, 3);
  WriteError(1, a::kTorqueEnable, {1});
  dut_.Replug(2);
  EXPECT_FALSE(*dut_.TorqueEnabled(2));
  EXPECT_EQ(Send(PingPacket(2)).size(), 1u);
  EXPECT_EQ(dut_.HandleCorrupted(1).size(), 1u);
}

TEST_F(EmulatedChainTest, StatusReturnLevelOneAnswersReadsOnly) {
  Send(WritePacket(1, a::kStatusReturnLevel, {1}));
  EXPECT_TRUE(Send(WritePacket(1, a::kLed, {1})).empty());
  EXPECT_EQ(Send(ReadPacket(1, a::kLed, 1)).size(), 1u);
  EXPECT_EQ(Send(PingPacket(1)).size(), 1u);
}

}  // namespace
}  // namespace msact::dxl
