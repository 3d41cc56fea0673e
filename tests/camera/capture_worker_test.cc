#include "services/camera/capture_worker.h"

#include <gtest/gtest.h>

#include <memory>

#include "tests/camera/scripted_source.h"
#include "tests/camera/wait_for.h"

namespace msact::camera {
namespace {

using testing::ScriptControl;
using testing::ScriptedSource;
using testing::ScriptMode;
using testing::WaitFor;

TEST(ReopenBackoffTest, DoublesUpToTheMaximumAndResets) {
  ReopenBackoff dut(250, 1000);
  EXPECT_EQ(dut.NextDelayUs(), 250);
  EXPECT_EQ(dut.NextDelayUs(), 500);
  EXPECT_EQ(dut.NextDelayUs(), 1000);
  EXPECT_EQ(dut.NextDelayUs(), 1000);
  dut.Reset();
  EXPECT_EQ(dut.NextDelayUs(), 250);
}

// Capture threads need a thread-safe clock: these tests run on the system clock and wait for
// conditions, never for fixed times.
class CaptureWorkerTest : public ::testing::Test {
 protected:
  std::unique_ptr<CaptureWorker> Start(double frame_rate_hz, int64_t stall_timeout_us) {
    CameraConfig camera;
    camera.name = "front";
    camera.width_px = 160;
    camera.height_px = 120;
    camera.frame_rate_hz = frame_rate_hz;
    auto source = std::make_unique<ScriptedSource>(camera, /*jpeg=*/false, &control_, &clock_);
    source->Open();
    CaptureWorker::Options options;
    options.camera_name = "front";
    options.width_px = 160;
    options.height_px = 120;
    options.stall_timeout_us = stall_timeout_us;
    options.reopen_min_delay_us = 20'000;
    options.reopen_max_delay_us = 80'000;
    return std::make_unique<CaptureWorker>(options, std::move(source), &clock_);
  }

  SystemClock clock_;
  ScriptControl control_;
};

TEST_F(CaptureWorkerTest, TheNewestFrameWinsAndReplacedOnesAreCounted) {
  auto dut = Start(/*frame_rate_hz=*/200, /*stall_timeout_us=*/60'000'000);
  ASSERT_TRUE(WaitFor([&] { return dut->counters().captured >= 20; }));
  control_.mode = ScriptMode::kStall;  // freeze the counters
  ASSERT_TRUE(WaitFor([&] {
    const int64_t before = dut->counters().captured;
    clock_.SleepUntilNs(clock_.MonotonicNs() + 50'000'000);
    return dut->counters().captured == before;
  }));
  const CaptureCounters c = dut->counters();
  std::optional<ReadyFrame> frame = dut->TakeNewest();
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->msg.frame_index, c.captured - 1);
  EXPECT_EQ(c.overwritten, c.captured - 1);
  EXPECT_EQ(c.device_gap_frames, 0);
  EXPECT_EQ(c.corrupt_frames, 0);
  EXPECT_GT(c.last_frame_ns, 0);
  EXPECT_GT(c.cpu_ns, 0);
  EXPECT_EQ(+frame->msg.pixel_format, +image_t::PIXEL_FORMAT_JPEG);
  EXPECT_FALSE(dut->TakeNewest().has_value());  // one slot, now empty
  EXPECT_EQ(dut->status().state, CaptureState::kStreaming);
}

TEST_F(CaptureWorkerTest, ASilentDeviceIsClosedAndReopenedWithBackoff) {
  auto dut = Start(100, /*stall_timeout_us=*/100'000);
  ASSERT_TRUE(WaitFor([&] { return dut->counters().captured >= 3; }));
  control_.mode = ScriptMode::kStall;
  ASSERT_TRUE(WaitFor([&] { return dut->counters().device_errors >= 1; }));
  EXPECT_GE(control_.closes.load(), 1);
  const int64_t captured = dut->counters().captured;
  control_.mode = ScriptMode::kDeliver;
  ASSERT_TRUE(WaitFor([&] {
    return dut->counters().reopens >= 1 && dut->counters().captured > captured &&
           dut->status().state == CaptureState::kStreaming;
  }));
  EXPECT_GE(control_.opens.load(), 2);
}

// Frames keep coming, but none can be used: that is no better than none, and the device is
// closed and opened again as a silent one is.
TEST_F(CaptureWorkerTest, ADeviceThatSendsOnlyUnusableFramesIsReopened) {
  auto dut = Start(100, /*stall_timeout_us=*/100'000);
  ASSERT_TRUE(WaitFor([&] { return dut->counters().captured >= 3; }));
  control_.mode = ScriptMode::kGarbage;
  ASSERT_TRUE(WaitFor([&] { return dut->counters().device_errors >= 1; }));
  EXPECT_GE(dut->counters().corrupt_frames, 5);
  EXPECT_GE(control_.closes.load(), 1);
  control_.mode = ScriptMode::kDeliver;
  ASSERT_TRUE(WaitFor([&] {
    return dut->counters().reopens >= 1 && dut->status().state == CaptureState::kStreaming;
  }));
}

TEST_F(CaptureWorkerTest, AnUnpluggedDeviceIsRetriedUntilItIsBack) {
  auto dut = Start(100, 10'000'000);
  ASSERT_TRUE(WaitFor([&] { return dut->counters().captured >= 3; }));
  control_.mode = ScriptMode::kUnplugged;
  ASSERT_TRUE(WaitFor([&] {
    const CaptureStatus status = dut->status();
    return status.state == CaptureState::kReopening &&
           status.detail.find("scripted device is unplugged") != std::string::npos;
  }));
  const int opens = control_.opens;
  control_.mode = ScriptMode::kDeliver;
  ASSERT_TRUE(WaitFor([&] { return dut->status().state == CaptureState::kStreaming; }));
  EXPECT_EQ(control_.opens.load(), opens + 1);
  EXPECT_EQ(dut->counters().reopens, 1);
}

TEST_F(CaptureWorkerTest, TheEndOfAStreamEndsTheThread) {
  auto dut = Start(100, 10'000'000);
  ASSERT_TRUE(WaitFor([&] { return dut->counters().captured >= 1; }));
  control_.mode = ScriptMode::kEnd;
  ASSERT_TRUE(WaitFor([&] { return dut->status().state == CaptureState::kEnded; }));
  EXPECT_EQ(dut->status().detail, "scripted end");
  dut.reset();  // joins an already finished thread, closes the source
  EXPECT_GE(control_.closes.load(), 1);
}

TEST_F(CaptureWorkerTest, DestructionStopsAStalledThread) {
  auto dut = Start(100, 60'000'000);
  control_.mode = ScriptMode::kStall;
  dut.reset();  // must return: the stalled Read() comes back within its timeout
  EXPECT_GE(control_.closes.load(), 1);
}

}  // namespace
}  // namespace msact::camera
