#include "services/camera/frame_timing.h"

#include <gtest/gtest.h>

namespace msact::camera {
namespace {

constexpr int64_t kStartUtime = 1'700'000'000'000'000;  // [us] FakeClock's epoch offset

TEST(FrameTimingTest, PeriodsMatchTheRateLoopsMicrosecondGrid) {
  EXPECT_EQ(PeriodNs(50), 20'000'000);
  EXPECT_EQ(PeriodNs(30), 33'333'000);
}

TEST(FrameTimingTest, MonotonicTimesConvertThroughTheClocksOffset) {
  FakeClock clock(kStartUtime);
  clock.AdvanceNs(5'000'000'000);
  EXPECT_EQ(MonotonicToUtime(clock.MonotonicNs(), clock), clock.NowUtime());
  EXPECT_EQ(MonotonicToUtime(4'000'000'000, clock), clock.NowUtime() - 1'000'000);
}

TEST(FrameTimingTest, V4l2TimestampsAreConvertedOrReplacedByTheReadTime) {
  FakeClock clock(kStartUtime);
  clock.AdvanceNs(100'000'000'000);  // 100 s of "uptime"
  const int64_t read_ns = clock.MonotonicNs();
  const int64_t read_utime = clock.NowUtime();
  // A CLOCK_MONOTONIC buffer stamp 30 ms before the read returned.
  CaptureTime t = V4l2TimestampToUtime(99'970.0, read_ns, clock);
  EXPECT_TRUE(t.from_device);
  EXPECT_EQ(t.utime, read_utime - 30'000);
  // A driver stamping CLOCK_REALTIME: already utime.
  t = V4l2TimestampToUtime(static_cast<double>(read_utime - 12'000) / 1000.0, read_ns, clock);
  EXPECT_TRUE(t.from_device);
  EXPECT_EQ(t.utime, read_utime - 12'000);
  // No stamp, a stamp in the future, and one far too old: the read time, flagged.
  for (const double bad_ms : {0.0, 100'500.0, 50'000.0}) {
    t = V4l2TimestampToUtime(bad_ms, read_ns, clock);
    EXPECT_FALSE(t.from_device) << bad_ms;
    EXPECT_EQ(t.utime, read_utime) << bad_ms;
  }
}

TEST(FrameTimingTest, PacerDeliversEverySlotHalfAPeriodAfterTheGridInOrder) {
  FakeClock clock(kStartUtime);
  clock.AdvanceNs(1'234'567);
  FramePacer dut(50, &clock);
  dut.Restart();
  EXPECT_EQ(dut.WaitNextFrameNs(), 30'000'000);
  EXPECT_EQ(clock.MonotonicNs(), 30'000'000);  // slept to the slot
  const int64_t first_slot = dut.slot();
  EXPECT_EQ(dut.frame_index(), 0);
  EXPECT_EQ(dut.WaitNextFrameNs(), 50'000'000);
  // The reader falls 3 periods behind: the late slots come back to back, none skipped.
  clock.AdvanceNs(60'000'000);
  EXPECT_EQ(dut.WaitNextFrameNs(), 70'000'000);
  EXPECT_EQ(dut.WaitNextFrameNs(), 90'000'000);
  EXPECT_EQ(dut.slot(), first_slot + 3);
  EXPECT_EQ(dut.frame_index(), 3);
  // A restart continues at the next slot from now; the frame counter counts the time away.
  clock.AdvanceNs(1'000'000'000);
  dut.Restart();
  EXPECT_EQ(dut.WaitNextFrameNs(), 1'130'000'000);  // now 1.110 s: slot 56
  EXPECT_EQ(dut.frame_index(), 55);
}

TEST(FrameTimingTest, TimestampCounterShowsFramesTheDeviceDidNotDeliver) {
  TimestampFrameCounter dut(30);  // 33.3 ms nominal
  EXPECT_EQ(dut.Next(1'000'000), 0);
  EXPECT_EQ(dut.Next(1'033'400), 1);
  EXPECT_EQ(dut.Next(1'066'000), 2);   // jitter stays one step
  EXPECT_EQ(dut.Next(1'133'000), 4);   // the camera halved its rate: one frame missing
  EXPECT_EQ(dut.Next(1'133'500), 5);   // back to back: still a step
  EXPECT_EQ(dut.Next(2'133'500), 35);  // a second away (re-open): 29 missing
}

}  // namespace
}  // namespace msact::camera
