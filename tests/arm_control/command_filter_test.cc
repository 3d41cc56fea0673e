#include "services/arm_control/command_filter.h"

#include <gtest/gtest.h>

#include <limits>

namespace msact::arm_control {
namespace {

constexpr int64_t kNow = 1'700'000'000'000'000;  // [us]

arm_command_t Command(int64_t seq, int64_t utime = kNow, const std::string& source = "policy") {
  arm_command_t msg;
  msg.utime = utime;
  msg.seq = seq;
  msg.source = source;
  msg.num_joints = aloha::kNumJoints;
  msg.position.assign(aloha::kNumJoints, 0.0);
  msg.auth_size = 0;
  return msg;
}

class CommandFilterTest : public ::testing::Test {
 protected:
  CommandFilter dut_{CommandFilterOptions{}};
};

TEST_F(CommandFilterTest, AcceptsWellFormedCommandsInOrder) {
  EXPECT_FALSE(dut_.Check(Command(0), kNow).has_value());
  EXPECT_FALSE(dut_.Check(Command(1, kNow + 20'000), kNow + 20'000).has_value());
  EXPECT_FALSE(dut_.Check(Command(5, kNow + 40'000), kNow + 40'000).has_value());  // gaps are fine
  EXPECT_EQ(dut_.accepted(), 3);
  EXPECT_EQ(dut_.rejected_total(), 0);
}

TEST_F(CommandFilterTest, RejectsAndCountsEachKindOfBadCommand) {
  arm_command_t wrong_length = Command(1);
  wrong_length.num_joints = 7;
  wrong_length.position.resize(7);
  arm_command_t nan = Command(2);
  nan.position[4] = std::numeric_limits<double>::quiet_NaN();
  arm_command_t inf = Command(3);
  inf.position[13] = std::numeric_limits<double>::infinity();

  EXPECT_EQ(dut_.Check(Command(0, kNow, "scripted"), kNow), Rejection::kWrongSource);
  EXPECT_EQ(dut_.Check(wrong_length, kNow), Rejection::kWrongLength);
  EXPECT_EQ(dut_.Check(nan, kNow), Rejection::kNonFinite);
  EXPECT_EQ(dut_.Check(inf, kNow), Rejection::kNonFinite);
  EXPECT_EQ(dut_.Check(Command(4, kNow - 300'000), kNow), Rejection::kStale);
  EXPECT_EQ(dut_.Check(Command(5, kNow + 100'000), kNow), Rejection::kFromFuture);
  EXPECT_EQ(dut_.accepted(), 0);
  EXPECT_EQ(dut_.rejected(Rejection::kWrongSource), 1);
  EXPECT_EQ(dut_.rejected(Rejection::kWrongLength), 1);
  EXPECT_EQ(dut_.rejected(Rejection::kNonFinite), 2);
  EXPECT_EQ(dut_.rejected(Rejection::kStale), 1);
  EXPECT_EQ(dut_.rejected(Rejection::kFromFuture), 1);
  EXPECT_EQ(dut_.rejected_total(), 6);
}

TEST_F(CommandFilterTest, RejectsReplayedAndReorderedCommands) {
  ASSERT_FALSE(dut_.Check(Command(10), kNow).has_value());
  EXPECT_EQ(dut_.Check(Command(10), kNow + 1000), Rejection::kOutOfOrder);             // replay
  EXPECT_EQ(dut_.Check(Command(9, kNow + 500), kNow + 1000), Rejection::kOutOfOrder);  // late
  EXPECT_FALSE(dut_.Check(Command(11, kNow + 20'000), kNow + 20'000).has_value());
  EXPECT_EQ(dut_.rejected(Rejection::kOutOfOrder), 2);
}

TEST_F(CommandFilterTest, AcceptsAPublisherRestartOnlyAfterSilenceAndWithNewerTime) {
  ASSERT_FALSE(dut_.Check(Command(500), kNow).has_value());
  // Soon after: seq 0 is a reorder, not a restart.
  EXPECT_EQ(dut_.Check(Command(0, kNow + 100'000), kNow + 100'000), Rejection::kOutOfOrder);
  // After a second of silence, a fresh seq 0 is a restarted publisher...
  const int64_t later = kNow + 1'500'000;
  EXPECT_FALSE(dut_.Check(Command(0, later), later).has_value());
  EXPECT_EQ(dut_.publisher_restarts(), 1);
  // ...but an old message replayed after a silence is not: stale with a freshness window,
  // and older than the last accepted one without.
  const int64_t much_later = later + 2'000'000;
  EXPECT_EQ(dut_.Check(Command(0, later - 1), much_later), Rejection::kStale);
  CommandFilterOptions no_window;
  no_window.max_age_us = 0;
  CommandFilter dut(no_window);
  ASSERT_FALSE(dut.Check(Command(7, kNow), kNow).has_value());
  EXPECT_EQ(dut.Check(Command(3, kNow - 5'000'000), kNow + 5'000'000), Rejection::kOutOfOrder);
}

TEST_F(CommandFilterTest, EmptySourceListAcceptsEverySource) {
  CommandFilterOptions options;
  options.allowed_sources.clear();
  CommandFilter dut(options);
  EXPECT_FALSE(dut.Check(Command(0, kNow, "anything"), kNow).has_value());
}

class AuthenticatedFilterTest : public ::testing::Test {
 protected:
  AuthenticatedFilterTest() : key_(CommandKey::Generate()), dut_(Options(key_)) {}
  static CommandFilterOptions Options(const CommandKey& key) {
    CommandFilterOptions options;
    options.key = key;
    return options;
  }
  arm_command_t Signed(int64_t seq, int64_t utime = kNow) {
    arm_command_t msg = Command(seq, utime);
    SignCommand(&msg, key_);
    return msg;
  }
  CommandKey key_;
  CommandFilter dut_;
};

TEST_F(AuthenticatedFilterTest, ValidSignatureAccepted) {
  EXPECT_FALSE(dut_.Check(Signed(0), kNow).has_value());
  EXPECT_TRUE(dut_.authenticating());
}

TEST_F(AuthenticatedFilterTest, UnsignedForgedAlteredReplayedAndStaleRejected) {
  EXPECT_EQ(dut_.Check(Command(0), kNow), Rejection::kUnauthenticated);
  arm_command_t forged = Command(1);
  SignCommand(&forged, CommandKey::Generate());
  EXPECT_EQ(dut_.Check(forged, kNow), Rejection::kBadSignature);
  arm_command_t altered = Signed(2);
  altered.position[0] = 1.0;
  EXPECT_EQ(dut_.Check(altered, kNow), Rejection::kBadSignature);
  arm_command_t renumbered = Signed(3);
  renumbered.seq = 100;  // an attacker cannot move the seq forward either
  EXPECT_EQ(dut_.Check(renumbered, kNow), Rejection::kBadSignature);

  const arm_command_t genuine = Signed(4);
  EXPECT_FALSE(dut_.Check(genuine, kNow).has_value());
  EXPECT_EQ(dut_.Check(genuine, kNow + 1000), Rejection::kOutOfOrder);  // replayed at once
  // Replayed after the silence that allows a publisher restart: too old by then.
  EXPECT_EQ(dut_.Check(genuine, kNow + 2'000'000), Rejection::kStale);
  EXPECT_EQ(dut_.Check(Signed(5, kNow - 1'000'000), kNow), Rejection::kStale);
  EXPECT_EQ(dut_.accepted(), 1);
}

TEST(CommandFilterOptionsTest, AKeyNeedsAFreshnessWindow) {
  CommandFilterOptions options;
  options.key = CommandKey::Generate();
  options.max_age_us = 0;
  EXPECT_THROW(CommandFilter{options}, ConfigError);
}

}  // namespace
}  // namespace msact::arm_control
