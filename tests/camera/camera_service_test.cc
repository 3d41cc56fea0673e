// The service end to end in one process over memq:// (the node's own subscriptions receive what
// it publishes), with scripted sources beside real pattern sources.
#include "services/camera/camera_service.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "services/camera/pattern_source.h"
#include "tests/camera/scripted_source.h"
#include "tests/camera/wait_for.h"

namespace msact::camera {
namespace {

using testing::ScriptControl;
using testing::ScriptedSource;
using testing::ScriptMode;

constexpr int64_t kTestDeadlineNs = 20'000'000'000;  // only a broken build gets there

CameraConfig SmallCamera(const std::string& name, double frame_rate_hz) {
  CameraConfig camera;
  camera.name = name;
  camera.width_px = 160;
  camera.height_px = 120;
  camera.frame_rate_hz = frame_rate_hz;
  return camera;
}

double Metric(const service_heartbeat_t& beat, const std::string& name) {
  for (int i = 0; i < beat.num_metrics; ++i) {
    if (beat.metric_names[i] == name) return beat.metric_values[i];
  }
  ADD_FAILURE() << "no metric " << name;
  return -1;
}

class CameraServiceTest : public ::testing::Test {
 protected:
  CameraServiceTest() {
    config_.rate_hz = 50;
    config_.stall_timeout_us = 300'000;
    config_.reopen_min_delay_us = 50'000;
    config_.reopen_max_delay_us = 200'000;
    config_.startup_timeout_us = 2'000'000;
    node_.Subscribe<service_heartbeat_t>(
        "SERVICE_HEARTBEAT",
        [this](const service_heartbeat_t& beat, const ReceiveInfo&) { beats_.push_back(beat); },
        1000);
  }

  void Listen(const std::string& camera) {
    node_.Subscribe<image_t>(
        CameraChannel(camera),
        [this, camera](const image_t& msg, const ReceiveInfo&) { frames_[camera].push_back(msg); },
        1000);
  }

  // Runs `service` until `done` holds (checked every tick) or the deadline passes.
  void RunUntil(CameraService* service, const std::function<bool()>& done) {
    const int64_t deadline = node_.clock().MonotonicNs() + kTestDeadlineNs;
    service->Run([&] { return done() || node_.clock().MonotonicNs() > deadline; });
    node_.Drain();  // what Run() sent last (the STOPPING heartbeat)
  }

  // What the E that constructing a service over `sources` throws says; a failure if it starts.
  template <typename E>
  std::string StartError(std::vector<std::unique_ptr<CameraSource>> sources) {
    try {
      CameraService dut(config_, std::move(sources), &node_);
    } catch (const E& error) {
      return error.what();
    }
    ADD_FAILURE() << "started";
    return "";
  }

  // Frames come in capture order, published one after another; a frame index skipped is a
  // frame the service overwrote because its loop was late (a loaded machine, a sanitizer), and
  // every one of them must be counted as a service drop in `report`.
  static void ExpectConsecutive(const std::vector<image_t>& frames, const CameraReport& report,
                                const std::string& what) {
    int64_t skipped = 0;
    for (size_t i = 1; i < frames.size(); ++i) {
      EXPECT_GT(frames[i].frame_index, frames[i - 1].frame_index) << what << " at " << i;
      skipped += frames[i].frame_index - frames[i - 1].frame_index - 1;
      EXPECT_GT(frames[i].utime, frames[i - 1].utime) << what << " at " << i;
      EXPECT_EQ(frames[i].seq, frames[i - 1].seq + 1) << what << " at " << i;
    }
    EXPECT_LE(skipped, report.service_drop_frames()) << what << ": frames lost uncounted";
  }

  CameraServiceConfig config_;
  LcmNode node_{"memq://", "msact-camera-test"};
  ScriptControl control_;
  std::vector<service_heartbeat_t> beats_;
  std::map<std::string, std::vector<image_t>> frames_;
};

// Tests that expect no gap run the cameras well below the 50 Hz publish rate (as real 30 fps
// cameras are): a frame is then lost only if a thread stalls for most of 100 ms, which even a
// heavily loaded machine does not do.
constexpr double kSlowFps = 10;

TEST_F(CameraServiceTest, MjpegFramesArePublishedAsDelivered) {
  config_.cameras = {SmallCamera("top", kSlowFps)};
  std::vector<std::unique_ptr<CameraSource>> sources;
  sources.push_back(std::make_unique<ScriptedSource>(config_.cameras[0], /*jpeg=*/true, &control_,
                                                     &node_.clock()));
  Listen("top");
  CameraService dut(config_, std::move(sources), &node_);
  RunUntil(&dut, [&] { return frames_["top"].size() >= 15; });

  const std::vector<image_t>& frames = frames_["top"];
  ASSERT_GE(frames.size(), 15u);
  std::lock_guard<std::mutex> lock(control_.mutex);
  for (const image_t& msg : frames) {
    ASSERT_EQ(control_.delivered.count(msg.frame_index), 1u);
    EXPECT_EQ(msg.data, control_.delivered.at(msg.frame_index)) << "frame " << msg.frame_index;
    EXPECT_EQ(+msg.pixel_format, +image_t::PIXEL_FORMAT_JPEG);
    EXPECT_EQ(msg.camera_name, "top");
  }
  ExpectConsecutive(frames, dut.Report(0), "top");
}

TEST_F(CameraServiceTest, AStalledCameraIsReportedReopenedAndTheOthersKeepRunning) {
  config_.cameras = {SmallCamera("top", kSlowFps), SmallCamera("front", kSlowFps)};
  std::vector<std::unique_ptr<CameraSource>> sources;
  sources.push_back(std::make_unique<PatternSource>(config_.cameras[0], &node_.clock()));
  sources.push_back(std::make_unique<ScriptedSource>(config_.cameras[1], /*jpeg=*/false, &control_,
                                                     &node_.clock()));
  Listen("top");
  Listen("front");
  CameraService dut(config_, std::move(sources), &node_);

  // The script, advanced once per tick: deliver, stall, unplug while stalled, come back.
  enum class Phase { kWarmUp, kStalled, kUnplugged, kBack, kDone } phase = Phase::kWarmUp;
  size_t top_frames_at_stall = 0;
  size_t top_frames_while_away = 0;
  size_t front_frames_before = 0;
  const auto degraded_naming_front = [&] {
    return !beats_.empty() && beats_.back().state == service_heartbeat_t::STATE_DEGRADED &&
           beats_.back().state_detail.find("front: no frame for") != std::string::npos &&
           Metric(beats_.back(), "front.stalled") == 1.0;
  };
  RunUntil(&dut, [&] {
    switch (phase) {
      case Phase::kWarmUp:
        if (frames_["front"].size() >= 3) {
          front_frames_before = frames_["front"].size();
          top_frames_at_stall = frames_["top"].size();
          control_.mode = ScriptMode::kStall;
          phase = Phase::kStalled;
        }
        break;
      case Phase::kStalled:
        if (degraded_naming_front()) {
          control_.mode = ScriptMode::kUnplugged;
          phase = Phase::kUnplugged;
        }
        break;
      case Phase::kUnplugged:
        if (control_.failed_opens > 0) {  // the worker tried to re-open it, in vain
          top_frames_while_away = frames_["top"].size() - top_frames_at_stall;
          control_.mode = ScriptMode::kDeliver;
          phase = Phase::kBack;
        }
        break;
      case Phase::kBack:
        if (frames_["front"].size() >= front_frames_before + 3 && !beats_.empty() &&
            beats_.back().state == service_heartbeat_t::STATE_RUNNING) {
          phase = Phase::kDone;
        }
        break;
      case Phase::kDone:
        return true;
    }
    return false;
  });
  ASSERT_EQ(phase, Phase::kDone);
  // Reported: a DEGRADED heartbeat named the camera; it was re-opened; then RUNNING again.
  EXPECT_TRUE(std::any_of(beats_.begin(), beats_.end(), [](const service_heartbeat_t& b) {
    return b.state == service_heartbeat_t::STATE_DEGRADED &&
           b.state_detail.find("front") != std::string::npos &&
           b.state_detail.find("top") == std::string::npos;
  }));
  const CameraReport front = dut.Report(1);
  EXPECT_GE(front.capture.reopens, 1);
  EXPECT_GE(control_.opens.load(), 2);
  EXPECT_GE(front.capture.device_errors, 1);
  EXPECT_EQ(Metric(beats_.back(), "front.stalled"), 0.0);
  EXPECT_GE(Metric(beats_.back(), "front.reopens"), 1.0);
  // The other camera never missed a frame, and kept publishing while front was away.
  EXPECT_GT(top_frames_while_away, 0u);
  ExpectConsecutive(frames_["top"], dut.Report(0), "top");
  EXPECT_EQ(dut.Report(0).capture.device_errors, 0);
  EXPECT_FALSE(dut.Report(0).stalled);
}

TEST_F(CameraServiceTest, HeartbeatCarriesEveryCamerasAccounting) {
  config_.cameras = {SmallCamera("top", 50), SmallCamera("left_wrist", 25)};
  std::vector<std::unique_ptr<CameraSource>> sources;
  for (const CameraConfig& camera : config_.cameras) {
    sources.push_back(std::make_unique<PatternSource>(camera, &node_.clock()));
  }
  Listen("top");
  Listen("left_wrist");
  CameraService dut(config_, std::move(sources), &node_);
  // Two 1 Hz windows, so the second heartbeat has a full window behind it.
  RunUntil(&dut, [&] {
    return std::count_if(beats_.begin(), beats_.end(), [](const service_heartbeat_t& b) {
             return b.state == service_heartbeat_t::STATE_RUNNING;
           }) >= 3;
  });
  ASSERT_GE(beats_.size(), 4u);
  EXPECT_EQ(+beats_.back().state, +service_heartbeat_t::STATE_STOPPING);  // Run() said goodbye
  const service_heartbeat_t& beat = beats_[beats_.size() - 2];            // the last full window
  EXPECT_EQ(+beat.state, +service_heartbeat_t::STATE_RUNNING);
  EXPECT_EQ(beat.service, "msact-camera-test");
  for (const char* name : {"top", "left_wrist"}) {
    const std::string camera = name;
    for (const char* metric :
         {"delivered_hz", "published", "device_gap_frames", "service_drop_frames", "corrupt_frames",
          "encode_us_mean", "encode_us_max", "latency_us_p50", "latency_us_p99", "frame_bytes_mean",
          "cpu_percent", "stalled", "since_frame_ms", "device_errors", "reopens",
          "estimated_timestamps"}) {
      EXPECT_GE(Metric(beat, camera + "." + metric), 0.0) << camera << "." << metric;
    }
    EXPECT_GT(Metric(beat, camera + ".frame_bytes_mean"), 0.0);
    EXPECT_GT(Metric(beat, camera + ".delivered_hz"), 0.0);
    EXPECT_EQ(Metric(beat, camera + ".stalled"), 0.0);
  }
  Metric(beat, "publish_overruns");
  Metric(beat, "publish_jitter_us_p99");
  // Honest accounting: every captured frame is published, dropped (and counted), or pending.
  for (size_t i = 0; i < dut.num_cameras(); ++i) {
    const CameraReport r = dut.Report(i);
    const int64_t accounted = r.published + r.service_drop_frames() + r.capture.corrupt_frames +
                              r.overwritten_before_start;
    EXPECT_GE(r.capture.captured, accounted) << r.name;
    EXPECT_LE(r.capture.captured, accounted + 1) << r.name;  // one may wait in the slot
    EXPECT_EQ(static_cast<int64_t>(frames_[r.name].size()), r.published) << r.name;
  }
}

TEST_F(CameraServiceTest, BadConfigurationFailsBeforeAnyDeviceIsOpened) {
  config_.cameras = {SmallCamera("top", 25), SmallCamera("top", 25)};
  std::vector<std::unique_ptr<CameraSource>> sources;
  for (const CameraConfig& camera : config_.cameras) {
    sources.push_back(
        std::make_unique<ScriptedSource>(camera, /*jpeg=*/false, &control_, &node_.clock()));
  }
  const std::string what = StartError<CameraConfigError>(std::move(sources));
  EXPECT_NE(what.find("camera 'top' is configured twice"), std::string::npos) << what;
  EXPECT_EQ(control_.opens.load(), 0);
}

TEST_F(CameraServiceTest, ADeviceThatCannotOpenStopsTheStartNamingIt) {
  config_.cameras = {SmallCamera("top", 25), SmallCamera("right_wrist", 25)};
  control_.mode = ScriptMode::kUnplugged;
  ScriptControl healthy;
  std::vector<std::unique_ptr<CameraSource>> sources;
  sources.push_back(
      std::make_unique<ScriptedSource>(config_.cameras[0], false, &healthy, &node_.clock()));
  sources.push_back(
      std::make_unique<ScriptedSource>(config_.cameras[1], false, &control_, &node_.clock()));
  Listen("top");
  const std::string what = StartError<CameraError>(std::move(sources));
  EXPECT_NE(what.find("right_wrist"), std::string::npos) << what;
  EXPECT_EQ(healthy.frames.load(), 0);  // no capture thread ran
  node_.Drain();
  EXPECT_TRUE(frames_["top"].empty());
  EXPECT_TRUE(beats_.empty());
}

TEST_F(CameraServiceTest, ACameraWithoutAFirstFrameStopsTheStartNamingIt) {
  config_.cameras = {SmallCamera("top", 25), SmallCamera("front", 25)};
  config_.startup_timeout_us = 200'000;
  control_.mode = ScriptMode::kStall;
  std::vector<std::unique_ptr<CameraSource>> sources;
  sources.push_back(std::make_unique<PatternSource>(config_.cameras[0], &node_.clock()));
  sources.push_back(
      std::make_unique<ScriptedSource>(config_.cameras[1], false, &control_, &node_.clock()));
  Listen("top");
  const std::string what = StartError<CameraError>(std::move(sources));
  EXPECT_NE(what.find("front: no frame within 0.2 s"), std::string::npos) << what;
  EXPECT_EQ(what.find("top:"), std::string::npos) << what;
  node_.Drain();
  EXPECT_TRUE(frames_["top"].empty());
}

}  // namespace
}  // namespace msact::camera
