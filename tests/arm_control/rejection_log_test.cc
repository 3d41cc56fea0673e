#include "services/arm_control/rejection_log.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/common/captured_log.h"

namespace msact::arm_control {
namespace {

arm_command_t Command(int64_t seq, const std::string& source) {
  arm_command_t msg{};
  msg.seq = seq;
  msg.source = source;
  return msg;
}

TEST(RejectionLogTest, NamesTheCommandAndReasonAndCountsWhatItLeftOut) {
  const testing::CapturedLog log;
  RejectionLog dut(1'000'000);
  dut.Report(Command(7, "teleop"), Rejection::kWrongSource, 10'000'000);
  for (int i = 0; i < 5; ++i) {
    dut.Report(Command(8 + i, "policy"), Rejection::kStale, 10'100'000 + i * 20'000);
  }
  ASSERT_EQ(log.Lines().size(), 1u);  // the flood within the interval is left out
  dut.Report(Command(20, "policy"), Rejection::kOutOfOrder, 11'000'000);
  const std::vector<std::string> lines = log.Lines();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], "rejected ALOHA_COMMAND seq 7 from 'teleop': " +
                          DescribeRejection(Rejection::kWrongSource) + " (0 more suppressed)");
  EXPECT_EQ(lines[1], "rejected ALOHA_COMMAND seq 20 from 'policy': " +
                          DescribeRejection(Rejection::kOutOfOrder) + " (5 more suppressed)");
}

}  // namespace
}  // namespace msact::arm_control
