#include "services/common/clock.h"

#include <gtest/gtest.h>

#include <chrono>

namespace msact {
namespace {

TEST(ClockTest, SystemClockGivesEpochMicrosecondsAndSleepsToItsDeadline) {
  SystemClock clock;
  // Bracketed by the wall clock at full resolution: time() reads the coarse clock, which can
  // still show the previous second a few milliseconds after a second boundary.
  const auto epoch_us = [] {
    return std::chrono::duration_cast<std::chrono::microseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
  };
  const int64_t before_us = epoch_us();
  const int64_t utime = clock.NowUtime();
  const int64_t after_us = epoch_us();
  EXPECT_GE(utime, before_us);  // microseconds since the epoch, not ns or ms
  EXPECT_LE(utime, after_us);
  const int64_t start_ns = clock.MonotonicNs();
  const int64_t deadline_ns = start_ns + 2'000'000;
  clock.SleepUntilNs(deadline_ns);
  EXPECT_GE(clock.MonotonicNs(), deadline_ns);
  const int64_t past_ns = clock.MonotonicNs();
  clock.SleepUntilNs(start_ns);  // already passed: returns at once, time does not go back
  EXPECT_GE(clock.MonotonicNs(), past_ns);
  EXPECT_EQ(&DefaultClock(), &DefaultClock());
}

TEST(ClockTest, FakeClockMovesOnlyWhenSleptOrAdvanced) {
  FakeClock clock(5'000'000);
  EXPECT_EQ(clock.NowUtime(), 5'000'000);
  EXPECT_EQ(clock.MonotonicNs(), 0);
  clock.SleepUntilNs(3'000'000);
  EXPECT_EQ(clock.MonotonicNs(), 3'000'000);
  EXPECT_EQ(clock.NowUtime(), 5'003'000);
  clock.SleepUntilNs(1'000'000);  // a deadline in the past changes nothing
  EXPECT_EQ(clock.MonotonicNs(), 3'000'000);
  clock.AdvanceNs(500);
  EXPECT_EQ(clock.MonotonicNs(), 3'000'500);
  EXPECT_EQ(clock.NowUtime(), 5'003'000);  // utime has microsecond resolution
}

TEST(ClockTest, CpuTimesGrowWithWorkAndAThreadsNeverExceedsTheProcesss) {
  // The process's interval encloses the thread's: read outside in.
  const int64_t process_start = ProcessCpuNs();
  const int64_t thread_start = ThreadCpuNs();
  volatile double sink = 0;
  while (ThreadCpuNs() - thread_start < 20'000'000) {  // 20 ms of this thread's CPU
    for (int i = 0; i < 10000; ++i) sink = sink + i * 0.5;
  }
  const int64_t thread_used = ThreadCpuNs() - thread_start;
  const int64_t process_used = ProcessCpuNs() - process_start;
  EXPECT_GE(thread_used, 20'000'000);
  // Both clocks count the running slice to the nanosecond (getrusage, used before, lagged by
  // up to 0.2 ms under load).
  EXPECT_GE(process_used, thread_used);
}

}  // namespace
}  // namespace msact
