#include "services/common/rate_loop.h"

#include <gtest/gtest.h>

#include <vector>

namespace msact {
namespace {

constexpr int64_t kPeriodUs = 20000;  // 50 Hz

TEST(RateLoopTest, KeepsItsPeriodWhenWorkFits) {
  FakeClock clock;
  RateLoop dut(kPeriodUs, &clock);
  dut.Start();
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(dut.Wait(), i);
    clock.AdvanceNs(5'000'000);  // 5 ms of work
  }
  const RateLoopStats stats = dut.stats();
  EXPECT_EQ(stats.ticks, 100);
  EXPECT_EQ(stats.overruns, 0);
  EXPECT_DOUBLE_EQ(stats.mean_period_us, kPeriodUs);
  EXPECT_DOUBLE_EQ(stats.max_abs_jitter_us, 0);
}

TEST(RateLoopTest, ReportsOverrunsAndSkipsMissedDeadlines) {
  FakeClock clock;
  RateLoop dut(kPeriodUs, &clock);
  dut.Start();
  for (int i = 0; i < 50; ++i) {
    dut.Wait();
    // Every fifth tick's work takes 45 ms: 2.25 periods.
    clock.AdvanceNs(i % 5 == 4 ? 45'000'000 : 1'000'000);
  }
  const RateLoopStats stats = dut.stats();
  EXPECT_EQ(stats.ticks, 50);
  EXPECT_EQ(stats.overruns, 9);  // the overrun after tick 49 is never waited for
  // The work starts on a tick, so it ends 25 ms past the next deadline: one deadline missed.
  EXPECT_EQ(stats.skipped_ticks, 9);
  EXPECT_GT(stats.mean_period_us, kPeriodUs);
  EXPECT_NEAR(stats.max_abs_jitter_us, 45000 - kPeriodUs, 1.0);
  EXPECT_GT(stats.p99_abs_jitter_us, 0);
}

TEST(RateLoopTest, WaitHandlingHandlesUntilJustBeforeTheDeadlineAndAlsoAfterAnOverrun) {
  FakeClock clock;
  RateLoop dut(kPeriodUs, &clock);
  dut.Start();
  std::vector<int> timeouts_ms;
  const auto handle = [&](int timeout_ms) {
    timeouts_ms.push_back(timeout_ms);
    clock.AdvanceNs(timeout_ms * 1'000'000LL);  // nothing arrived: the handler waited it out
  };
  EXPECT_EQ(dut.WaitHandling(handle), 0);
  EXPECT_EQ(timeouts_ms, std::vector<int>{19}) << "the last millisecond is slept precisely";
  EXPECT_EQ(clock.MonotonicNs(), 20'000'000);

  timeouts_ms.clear();
  clock.AdvanceNs(30'000'000);  // the work overran the next deadline
  EXPECT_EQ(dut.WaitHandling(handle), 1);
  EXPECT_EQ(timeouts_ms, std::vector<int>{0}) << "input is still taken, without waiting";
  EXPECT_EQ(dut.stats().overruns, 1);
}

TEST(RateLoopTest, StartAtAnchorsTheFirstDeadline) {
  FakeClock clock;
  RateLoop dut(kPeriodUs, &clock);
  clock.AdvanceNs(3'000'000);
  dut.StartAt(50'000'000);
  dut.Wait();
  EXPECT_EQ(clock.MonotonicNs(), 50'000'000);
  dut.Wait();
  EXPECT_EQ(clock.MonotonicNs(), 70'000'000);
}

// On the real clock only what a loaded machine cannot break: a wait never returns early, so 50
// ticks take at least 49 periods (how late they are is the benchmarks' business).
TEST(RateLoopTest, OnTheRealClockNoTickComesEarly) {
  RateLoop dut(2000, &DefaultClock());
  dut.Start();
  const int64_t start_ns = DefaultClock().MonotonicNs();
  for (int i = 0; i < 50; ++i) dut.Wait();
  EXPECT_GE(DefaultClock().MonotonicNs() - start_ns, 49 * 2'000'000);
}

TEST(RateLoopTest, PercentileByNearestRank) {
  EXPECT_DOUBLE_EQ(Percentile(std::vector<float>{}, 50), 0);
  EXPECT_DOUBLE_EQ(Percentile(std::vector<float>{5, 1, 3, 2, 4}, 50), 3);
  EXPECT_DOUBLE_EQ(Percentile(std::vector<float>{5, 1, 3, 2, 4}, 100), 5);
  EXPECT_DOUBLE_EQ(Percentile(std::vector<float>{5, 1, 3, 2, 4}, 0), 1);
}

}  // namespace
}  // namespace msact
