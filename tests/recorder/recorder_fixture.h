#pragma once
// The fixture the recorder's file-writing tests share: a scratch directory, a two-camera
// recorder configuration, and a feeder that plays the deterministic traffic of test_traffic.h
// into a Recorder tick by tick, as the service's LCM callbacks would.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <string>

#include "services/common/episode_files.h"
#include "services/recorder/recorder.h"
#include "tests/common/test_support.h"
#include "tests/recorder/test_traffic.h"

namespace msact::recorder {

class RecorderFixture : public ::testing::Test {
 protected:
  static constexpr int kWidth = 16;   ///< [px] of every test frame
  static constexpr int kHeight = 12;  ///< [px]
  /// [us] the first tick's time: a plausible wall-clock epoch, as a live stack's would be.
  static constexpr int64_t kT0Utime = 1'700'000'000'000'000;

  /// [us] when tick k is published.
  static int64_t Utime(int64_t k) { return kT0Utime + k * test_traffic::kPeriodUs; }

  /// Cameras top and front at kWidth x kHeight, writing under dir_/subdir.
  RecorderConfig Config(const std::string& subdir = "") const {
    RecorderConfig config;
    config.out_dir = subdir.empty() ? dir_.string() : (dir_ / subdir).string();
    config.alignment.camera_names = {"top", "front"};
    config.alignment.image_width_px = kWidth;
    config.alignment.image_height_px = kHeight;
    return config;
  }

  /// How Feed sends each tick; the defaults are a well-behaved live stack.
  struct FeedOptions {
    bool top_jpeg = false;
    bool front_jpeg = false;
    bool send_front = true;             ///< false withholds camera front's frames
    int64_t top_capture_offset_us = 0;  ///< top's capture time relative to the tick
    int64_t state_delay_us = 0;         ///< state received this long after the tick
    int64_t command_delay_us = 0;       ///< command received this long after the tick
  };

  /// The frame camera `camera` (0 = top, 1 = front) publishes at tick k.
  image_t FrameAt(int64_t k, int camera, bool jpeg, int64_t capture_offset_us = 0) {
    return test_traffic::Frame(&codec_, k, camera, camera == 0 ? "top" : "front", kWidth, kHeight,
                               jpeg, Utime(k) + capture_offset_us);
  }

  /// Ticks [first, last): both frames, the arm state and the command, in that order.
  void Feed(Recorder* recorder, int64_t first, int64_t last, const FeedOptions& options) {
    for (int64_t k = first; k < last; ++k) {
      recorder->OnFrame(0, FrameAt(k, 0, options.top_jpeg, options.top_capture_offset_us),
                        Utime(k));
      if (options.send_front) recorder->OnFrame(1, FrameAt(k, 1, options.front_jpeg), Utime(k));
      recorder->OnState(test_traffic::State(k, Utime(k)), Utime(k) + options.state_delay_us);
      recorder->OnCommand(test_traffic::Command(k, Utime(k)), Utime(k) + options.command_delay_us);
    }
  }
  void Feed(Recorder* recorder, int64_t first, int64_t last) {
    Feed(recorder, first, last, FeedOptions{});
  }

  /// A child process records `ticks` + 1 ticks (flushing every 5) and dies without closing, as
  /// a SIGKILLed recorder does; returns the .partial file it leaves.
  std::string CrashMidEpisode(ImageStorage storage, int ticks) {
    const pid_t child = fork();
    if (child == 0) {
      RecorderConfig config = Config();
      config.storage = storage;
      config.flush_interval_ticks = 5;
      Recorder recorder(config);
      std::string error;
      recorder.Start(EpisodeRequest{}, &error);
      FeedOptions options;
      options.front_jpeg = true;
      Feed(&recorder, 0, ticks + 1, options);
      _exit(0);
    }
    int status = 0;
    waitpid(child, &status, 0);
    EXPECT_TRUE(WIFEXITED(status));
    return EpisodePath(dir_.string(), 0) + ".partial";
  }

  static EpisodeRequest Ticks(int64_t num_ticks) {
    EpisodeRequest request;
    request.num_ticks = num_ticks;
    return request;
  }

  testing::ScopedTempDir temp_{
      std::string("msact_") +
      ::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name()};
  const std::filesystem::path dir_ = temp_.path();
  ImageCodec codec_;
};

}  // namespace msact::recorder
