#include "services/arm_control/command_auth.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <functional>

#include "services/common/robot_spec.h"

namespace msact::arm_control {
namespace {

arm_command_t Command() {
  arm_command_t msg;
  msg.utime = 1'700'000'000'000'000;
  msg.seq = 42;
  msg.source = "policy";
  msg.observation_utime = msg.utime - 5000;
  msg.observation_seq = 41;
  msg.num_joints = aloha::kNumJoints;
  msg.position.assign(aloha::kNumJoints, 0.1);
  msg.auth_size = 0;
  return msg;
}

const CommandKey& Key() {
  static const CommandKey key =
      CommandKey::FromHex("00112233445566778899aabbccddeeff0011223344556677");
  return key;
}

TEST(CommandAuthTest, SignedCommandsVerify) {
  arm_command_t msg = Command();
  SignCommand(&msg, Key());
  EXPECT_EQ(msg.auth_size, 32);
  ASSERT_EQ(msg.auth.size(), 32u);
  EXPECT_TRUE(VerifyCommand(msg, Key()));
  // The MAC covers the message with auth_size = 0: recomputing it over the signed message
  // gives the same bytes.
  const auto mac = ComputeCommandMac(msg, Key());
  EXPECT_TRUE(std::equal(mac.begin(), mac.end(), msg.auth.begin()));
}

TEST(CommandAuthTest, AnyAlteredFieldOrOtherKeyFails) {
  arm_command_t signed_msg = Command();
  SignCommand(&signed_msg, Key());
  const std::vector<std::function<void(arm_command_t*)>> alterations = {
      [](arm_command_t* m) { m->position[3] += 1e-9; },
      [](arm_command_t* m) { m->seq += 1; },
      [](arm_command_t* m) { m->utime += 1; },
      [](arm_command_t* m) { m->source = "policx"; },
      [](arm_command_t* m) { m->observation_seq += 1; },
      [](arm_command_t* m) { m->auth[0] ^= 1; },
  };
  for (const auto& alter : alterations) {
    arm_command_t msg = signed_msg;
    alter(&msg);
    EXPECT_FALSE(VerifyCommand(msg, Key()));
  }
  EXPECT_FALSE(VerifyCommand(signed_msg, CommandKey::Generate()));
  arm_command_t unsigned_msg = Command();
  EXPECT_FALSE(VerifyCommand(unsigned_msg, Key()));
}

TEST(CommandKeyTest, HexParsingAndLengthChecks) {
  EXPECT_EQ(CommandKey::FromHex(" 00112233445566778899AABBCCDDEEFF\n").ToHex(),
            "00112233445566778899aabbccddeeff");
  EXPECT_THROW(CommandKey::FromHex("0011"), ConfigError);  // too short
  EXPECT_THROW(CommandKey::FromHex("zz112233445566778899aabbccddeeff"), ConfigError);
  EXPECT_THROW(CommandKey::FromHex("0011223344556677889"), ConfigError);  // odd
  EXPECT_EQ(CommandKey::Generate().bytes().size(), CommandKey::kGeneratedBytes);
  EXPECT_NE(CommandKey::Generate().ToHex(), CommandKey::Generate().ToHex());
}

TEST(CommandKeyTest, LoadFileWarnsWhenOthersCanRead) {
  const std::string path = testing::TempDir() + "/msact_key_test.hex";
  {
    std::ofstream out(path);
    out << Key().ToHex() << "\n";
  }
  chmod(path.c_str(), 0644);
  std::string warning;
  EXPECT_EQ(CommandKey::LoadFile(path, &warning).ToHex(), Key().ToHex());
  EXPECT_NE(warning.find("readable by other users"), std::string::npos);
  chmod(path.c_str(), 0600);
  warning.clear();
  CommandKey::LoadFile(path, &warning);
  EXPECT_TRUE(warning.empty());
  std::remove(path.c_str());
  EXPECT_THROW(CommandKey::LoadFile(path), ConfigError);
}

}  // namespace
}  // namespace msact::arm_control
