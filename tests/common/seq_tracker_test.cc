#include "services/common/seq_tracker.h"

#include <gtest/gtest.h>

#include <limits>

namespace msact {
namespace {

TEST(SeqTrackerTest, CountsGapsAndResetsAndIgnoresAbsurdJumps) {
  SeqTracker dut;
  EXPECT_EQ(dut.Observe(10), 0);
  EXPECT_EQ(dut.Observe(11), 0);
  EXPECT_EQ(dut.Observe(14), 2);  // 12 and 13 lost
  EXPECT_EQ(dut.Observe(3), 0);   // the publisher restarted
  EXPECT_EQ(dut.dropped(), 2);
  EXPECT_EQ(dut.resets(), 1);
  // One message from a peer with a huge seq is a reset, not 1.8e15 lost messages.
  EXPECT_EQ(dut.Observe(1'800'000'000'000'000), 0);
  EXPECT_EQ(dut.dropped(), 2);
  EXPECT_EQ(dut.resets(), 2);
  EXPECT_EQ(dut.Observe(std::numeric_limits<int64_t>::max()), 0);  // no overflow either
  EXPECT_EQ(dut.Observe(std::numeric_limits<int64_t>::min()), 0);
  EXPECT_EQ(dut.resets(), 4);
  EXPECT_EQ(dut.Observe(std::numeric_limits<int64_t>::min() + 1 + SeqTracker::kMaxGap),
            SeqTracker::kMaxGap);  // the largest gap still counted
}

}  // namespace
}  // namespace msact
