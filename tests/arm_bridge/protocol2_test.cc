#include "services/arm_bridge/protocol2.h"

#include <gtest/gtest.h>

#include <random>

#include "services/arm_bridge/control_table.h"

namespace msact::dxl {
namespace {

using Bytes = std::vector<uint8_t>;

// The example packets printed in the ROBOTIS e-Manual, "Protocol 2.0", Instruction Details.
const Bytes kPingId1 = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E};
const Bytes kPingStatusId1 = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00,
                              0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D};
const Bytes kPingBroadcast = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x03, 0x00, 0x01, 0x31, 0x42};
const Bytes kPingStatusId2 = {0xFF, 0xFF, 0xFD, 0x00, 0x02, 0x07, 0x00,
                              0x55, 0x00, 0x06, 0x04, 0x26, 0x6F, 0x6D};
const Bytes kRead = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00,
                     0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15};
const Bytes kReadStatus = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x08, 0x00, 0x55,
                           0x00, 0xA6, 0x00, 0x00, 0x00, 0x8C, 0xC0};
const Bytes kWrite = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03,
                      0x74, 0x00, 0x00, 0x02, 0x00, 0x00, 0xCA, 0x89};
const Bytes kEmptyStatus = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x04, 0x00, 0x55, 0x00, 0xA1, 0x0C};
const Bytes kRegWrite = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x04,
                         0x68, 0x00, 0xC8, 0x00, 0x00, 0x00, 0xAE, 0x8E};
const Bytes kAction = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x05, 0x02, 0xCE};
const Bytes kReboot = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x08, 0x2F, 0x4E};
const Bytes kFactoryReset = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x04, 0x00, 0x06, 0x01, 0xA1, 0xE6};
const Bytes kClear = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x08, 0x00, 0x10,
                      0x01, 0x44, 0x58, 0x4C, 0x22, 0xB1, 0xDC};
const Bytes kSyncRead = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x09, 0x00, 0x82,
                         0x84, 0x00, 0x04, 0x00, 0x01, 0x02, 0xCE, 0xFA};
const Bytes kSyncReadStatusId2 = {0xFF, 0xFF, 0xFD, 0x00, 0x02, 0x08, 0x00, 0x55,
                                  0x00, 0x1F, 0x08, 0x00, 0x00, 0xBA, 0xBE};
const Bytes kSyncWrite = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x11, 0x00, 0x83, 0x74, 0x00, 0x04, 0x00,
                          0x01, 0x96, 0x00, 0x00, 0x00, 0x02, 0xAA, 0x00, 0x00, 0x00, 0x82, 0x87};
const Bytes kBulkRead = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x0D, 0x00, 0x92, 0x01, 0x90,
                         0x00, 0x02, 0x00, 0x02, 0x92, 0x00, 0x01, 0x00, 0x1A, 0x05};
const Bytes kBulkReadStatusId1 = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x06, 0x00,
                                  0x55, 0x00, 0x77, 0x00, 0xC3, 0x69};
const Bytes kBulkReadStatusId2 = {0xFF, 0xFF, 0xFD, 0x00, 0x02, 0x05,
                                  0x00, 0x55, 0x00, 0x24, 0x8B, 0xA9};
const Bytes kBulkWrite = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x10, 0x00, 0x93, 0x01, 0x20, 0x00, 0x02,
                          0x00, 0xA0, 0x00, 0x02, 0x1F, 0x00, 0x01, 0x00, 0x50, 0xB7, 0x68};

uint16_t CrcOf(const Bytes& packet) {
  return static_cast<uint16_t>(packet[packet.size() - 2] | (packet[packet.size() - 1] << 8));
}

TEST(Crc16Test, MatchesEveryExamplePacketOfTheManual) {
  for (const Bytes* packet : {&kPingId1,
                              &kPingStatusId1,
                              &kPingBroadcast,
                              &kPingStatusId2,
                              &kRead,
                              &kReadStatus,
                              &kWrite,
                              &kEmptyStatus,
                              &kRegWrite,
                              &kAction,
                              &kReboot,
                              &kFactoryReset,
                              &kClear,
                              &kSyncRead,
                              &kSyncReadStatusId2,
                              &kSyncWrite,
                              &kBulkRead,
                              &kBulkReadStatusId1,
                              &kBulkReadStatusId2,
                              &kBulkWrite}) {
    EXPECT_EQ(Crc16(packet->data(), packet->size() - 2), CrcOf(*packet)) << HexString(*packet);
  }
}

TEST(Protocol2EncodeTest, InstructionBuildersReproduceTheManualsPackets) {
  EXPECT_EQ(PingPacket(1), kPingId1);
  EXPECT_EQ(PingPacket(kBroadcastId), kPingBroadcast);
  EXPECT_EQ(ReadPacket(1, address::kPresentPosition, 4), kRead);
  EXPECT_EQ(WritePacket(1, address::kGoalPosition, {0x00, 0x02, 0x00, 0x00}), kWrite);
  EXPECT_EQ(RegWritePacket(1, address::kGoalVelocity, {0xC8, 0x00, 0x00, 0x00}), kRegWrite);
  EXPECT_EQ(ActionPacket(1), kAction);
  EXPECT_EQ(RebootPacket(1), kReboot);
  EXPECT_EQ(EncodeInstruction(1, Instruction::kFactoryReset, {0x01}), kFactoryReset);
  EXPECT_EQ(EncodeInstruction(1, Instruction::kClear, {0x01, 0x44, 0x58, 0x4C, 0x22}), kClear);
  EXPECT_EQ(SyncReadPacket(address::kPresentPosition, 4, {1, 2}), kSyncRead);
  EXPECT_EQ(SyncWritePacket(address::kGoalPosition, 4,
                            {{1, {0x96, 0x00, 0x00, 0x00}}, {2, {0xAA, 0x00, 0x00, 0x00}}}),
            kSyncWrite);
  EXPECT_EQ(
      BulkReadPacket({{1, address::kPresentInputVoltage, 2}, {2, address::kPresentTemperature, 1}}),
      kBulkRead);
  EXPECT_EQ(BulkWritePacket({{1, address::kMaxVoltageLimit, {0xA0, 0x00}},
                             {2, address::kTemperatureLimit, {0x50}}}),
            kBulkWrite);
}

TEST(Protocol2EncodeTest, StatusPacketsReproduceTheManualsPackets) {
  EXPECT_EQ(EncodeStatus(1, 0, {0x06, 0x04, 0x26}), kPingStatusId1);
  EXPECT_EQ(EncodeStatus(2, 0, {0x06, 0x04, 0x26}), kPingStatusId2);
  EXPECT_EQ(EncodeStatus(1, 0, {0xA6, 0x00, 0x00, 0x00}), kReadStatus);
  EXPECT_EQ(EncodeStatus(1, 0), kEmptyStatus);
  EXPECT_EQ(EncodeStatus(2, 0, {0x1F, 0x08, 0x00, 0x00}), kSyncReadStatusId2);
  EXPECT_EQ(EncodeStatus(1, 0, {0x77, 0x00}), kBulkReadStatusId1);
  EXPECT_EQ(EncodeStatus(2, 0, {0x24}), kBulkReadStatusId2);
}

TEST(Protocol2DecodeTest, DecodesTheManualsStatusPackets) {
  Packet packet;
  ASSERT_TRUE(DecodePacket(kReadStatus, &packet));
  EXPECT_TRUE(packet.is_status());
  EXPECT_EQ(packet.id, 1);
  EXPECT_EQ(packet.error, 0);
  ASSERT_EQ(packet.params.size(), 4u);
  EXPECT_EQ(ReadLeSigned(packet.params.data(), 4), 166);  // Present Position = 166

  ASSERT_TRUE(DecodePacket(kSyncReadStatusId2, &packet));
  EXPECT_EQ(packet.id, 2);
  EXPECT_EQ(ReadLeSigned(packet.params.data(), 4), 2079);

  ASSERT_TRUE(DecodePacket(kPingStatusId1, &packet));
  EXPECT_EQ(ReadLe(packet.params.data(), 2), 1030u);  // XM430-W210
  EXPECT_EQ(packet.params[2], 38);

  ASSERT_TRUE(DecodePacket(kSyncWrite, &packet));
  EXPECT_FALSE(packet.is_status());
  EXPECT_EQ(packet.id, kBroadcastId);
  EXPECT_EQ(packet.instruction, static_cast<uint8_t>(Instruction::kSyncWrite));
  EXPECT_EQ(packet.params.size(), 14u);
}

TEST(Protocol2StuffingTest, HeaderPatternInDataIsStuffedCountedAndCovered) {
  // Goal Position bytes FF FF FD 00 would look like a header: a 0xFD is inserted after them.
  const Bytes packet = WritePacket(1, address::kGoalPosition, {0xFF, 0xFF, 0xFD, 0x00});
  const Bytes expected_region = {0x03, 0x74, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x00};
  ASSERT_EQ(packet.size(), kHeaderSize + expected_region.size() + 2);
  EXPECT_EQ(Bytes(packet.begin() + kHeaderSize, packet.end() - 2), expected_region);
  EXPECT_EQ(packet[5], expected_region.size() + 2);  // LEN counts the stuffed bytes
  EXPECT_EQ(Crc16(packet.data(), packet.size() - 2), CrcOf(packet));  // CRC over stuffed bytes
  Packet decoded;
  ASSERT_TRUE(DecodePacket(packet, &decoded));
  EXPECT_EQ(decoded.params, (Bytes{0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x00}));
}

TEST(Protocol2StuffingTest, StuffingRoundTripsAwkwardPatterns) {
  const std::vector<Bytes> regions = {
      {0xFF, 0xFF, 0xFD},
      {0xFF, 0xFF, 0xFD, 0xFD},
      {0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD},
      {0xFF, 0xFF, 0xFF, 0xFD, 0xFD, 0xFD},
      {0x00, 0xFF, 0xFF},
  };
  for (const Bytes& region : regions) {
    EXPECT_EQ(RemoveStuffing(AddStuffing(region)), region) << HexString(region);
  }
  EXPECT_EQ(AddStuffing({0xFF, 0xFF, 0xFD, 0xFD}), (Bytes{0xFF, 0xFF, 0xFD, 0xFD, 0xFD}));
}

TEST(Protocol2RoundTripTest, EveryInstructionAndRandomPayloadsSurviveEncodeDecode) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  const Instruction instructions[] = {
      Instruction::kPing,      Instruction::kRead,     Instruction::kWrite,
      Instruction::kRegWrite,  Instruction::kAction,   Instruction::kFactoryReset,
      Instruction::kReboot,    Instruction::kClear,    Instruction::kSyncRead,
      Instruction::kSyncWrite, Instruction::kBulkRead, Instruction::kBulkWrite};
  for (Instruction instruction : instructions) {
    for (int trial = 0; trial < 50; ++trial) {
      Packet packet;
      packet.id = static_cast<uint8_t>(byte(rng) % 253);
      packet.instruction = static_cast<uint8_t>(instruction);
      packet.params.resize(static_cast<size_t>(byte(rng) % 40));
      // Bias towards the header bytes so that stuffing is exercised.
      for (uint8_t& b : packet.params)
        b = (byte(rng) % 3 == 0) ? 0xFD : (byte(rng) % 2 ? 0xFF : byte(rng));
      Packet decoded;
      ASSERT_TRUE(DecodePacket(EncodePacket(packet), &decoded));
      EXPECT_EQ(decoded, packet);
    }
  }
  Packet status;
  status.id = 3;
  status.instruction = static_cast<uint8_t>(Instruction::kStatus);
  status.error = kAlertBit | 0x01;
  status.params = {0xFF, 0xFF, 0xFD, 0x01};
  Packet decoded;
  ASSERT_TRUE(DecodePacket(EncodePacket(status), &decoded));
  EXPECT_EQ(decoded, status);
}

TEST(PacketParserTest, FindsPacketsInNoiseAcrossSplitReadsAndSkipsCorruptOnes) {
  Bytes stream = {0x00, 0x12, 0xFF, 0xFF};  // noise, including a partial header
  Bytes corrupted = kReadStatus;
  corrupted[10] ^= 0x01;  // flips a data bit: the CRC no longer matches
  stream.insert(stream.end(), corrupted.begin(), corrupted.end());
  stream.insert(stream.end(), kPingStatusId2.begin(), kPingStatusId2.end());
  stream.insert(stream.end(), kReadStatus.begin(), kReadStatus.end());

  PacketParser dut;
  std::vector<Packet> packets;
  int crc_errors = 0;
  for (size_t i = 0; i < stream.size(); i += 3) {  // three bytes at a time
    dut.Feed(stream.data() + i, std::min<size_t>(3, stream.size() - i));
    Packet packet;
    PacketParser::Event event;
    while ((event = dut.Next(&packet)) != PacketParser::Event::kNeedMore) {
      if (event == PacketParser::Event::kPacket) packets.push_back(packet);
      if (event == PacketParser::Event::kCrcError) ++crc_errors;
    }
  }
  EXPECT_EQ(crc_errors, 1);
  ASSERT_EQ(packets.size(), 2u);
  EXPECT_EQ(packets[0].id, 2);
  EXPECT_EQ(packets[1].id, 1);
  EXPECT_EQ(ReadLeSigned(packets[1].params.data(), 4), 166);
  EXPECT_GT(dut.skipped_bytes(), 0);
}

TEST(PacketParserTest, RejectsImpossibleLengthsWithoutWaitingForever) {
  Bytes bogus = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0xFF};  // LEN = 65535
  bogus.insert(bogus.end(), kPingStatusId1.begin(), kPingStatusId1.end());
  PacketParser dut;
  dut.Feed(bogus.data(), bogus.size());
  Packet packet;
  EXPECT_EQ(dut.Next(&packet), PacketParser::Event::kMalformed);
  EXPECT_EQ(dut.Next(&packet), PacketParser::Event::kPacket);
  EXPECT_EQ(packet.id, 1);
}

TEST(Protocol2ErrorTextTest, StatusErrorsReadAsSentences) {
  EXPECT_EQ(DescribeStatusError(0), "no error");
  EXPECT_NE(DescribeStatusError(0x07).find("access error"), std::string::npos);
  EXPECT_NE(DescribeStatusError(0x80).find("hardware error"), std::string::npos);
  EXPECT_NE(DescribeStatusError(0x84).find("data range"), std::string::npos);
}

TEST(Protocol2LittleEndianTest, SignedValuesSignExtend) {
  const Bytes minus_one = {0xFF, 0xFF};
  EXPECT_EQ(ReadLeSigned(minus_one.data(), 2), -1);
  const Bytes negative = {0x00, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(ReadLeSigned(negative.data(), 4), -256);
  Bytes out;
  AppendLe(&out, static_cast<uint32_t>(-300), 4);
  EXPECT_EQ(ReadLeSigned(out.data(), 4), -300);
}

}  // namespace
}  // namespace msact::dxl
