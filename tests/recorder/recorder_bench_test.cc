#include "services/recorder/recorder_bench.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "services/common/episode_files.h"
#include "services/common/robot_spec.h"
#include "tests/common/test_support.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;

// A clock on which every reception of a tick's messages (the bench reads the wall clock once
// per tick it hands to the recorder) takes `work_ns`: a recorder that cannot keep up.
class SlowReceiveClock final : public Clock {
 public:
  explicit SlowReceiveClock(int64_t work_ns) : work_ns_(work_ns) {}
  int64_t NowUtime() const override {
    monotonic_ns_ += work_ns_;
    return 1'700'000'000'000'000 + monotonic_ns_ / 1000;
  }
  int64_t MonotonicNs() const override { return monotonic_ns_; }
  void SleepUntilNs(int64_t deadline_ns) override {
    if (deadline_ns > monotonic_ns_) monotonic_ns_ = deadline_ns;
  }

 private:
  int64_t work_ns_;
  mutable int64_t monotonic_ns_ = 0;
};

class RecorderBenchTest : public ::testing::Test {
 protected:
  RecorderBenchTest() {
    config_.out_dir = (temp_.path() / "bench").string();
    config_.num_cameras = 2;
    config_.width = 32;
    config_.height = 24;
    config_.ticks = 20;
  }
  testing::ScopedTempDir temp_{"msact_recorder_bench"};
  RecorderBenchConfig config_;
};

// On a fake clock the recorder never falls behind: every tick is written, none dropped, the
// figures follow from the clock, and the scratch episode is removed afterwards.
TEST_F(RecorderBenchTest, OnTimeEveryTickIsWrittenAndTheScratchFileRemoved) {
  FakeClock clock;
  const RecorderBenchResult result = RunRecorderBench(config_, &clock);
  EXPECT_EQ(result.ticks_offered, 20);
  EXPECT_EQ(result.ticks_written, 20);
  EXPECT_EQ(result.ticks_dropped, 0);
  EXPECT_EQ(result.tick_mean_ms, 0) << "the fake clock does not move while the recorder works";
  EXPECT_EQ(result.tick_max_ms, 0);
  EXPECT_DOUBLE_EQ(result.wall_s, 19 * 0.02) << "paced at 50 Hz: the last tick at 19 periods";
  EXPECT_EQ(result.rss_mb.size(), 4u) << "at 25, 50, 75 and 100 %";
  EXPECT_GE(result.file_mb * 1024 * 1024, 20.0 * 2 * 32 * 24 * 3) << "raw frames";
  EXPECT_DOUBLE_EQ(result.write_mb_per_s, result.file_mb / result.wall_s);
  EXPECT_TRUE(ListEpisodeFiles(config_.out_dir).empty());
}

// With keep_file the episode stays, at the directory's next free index, and holds the bench's
// traffic: its cameras (ALOHA's names, then numbered ones), size and storage.
TEST_F(RecorderBenchTest, AKeptEpisodeHoldsTheBenchsCamerasAtTheNextFreeIndex) {
  fs::create_directories(config_.out_dir);
  std::ofstream(fs::path(config_.out_dir) / "episode_4.hdf5") << "an earlier episode";
  config_.keep_file = true;
  config_.num_cameras = 6;
  config_.storage = ImageStorage::kJpeg;
  config_.jpeg_input = true;
  config_.jpeg_colour = JpegColour::kStandard;
  FakeClock clock;
  RunRecorderBench(config_, &clock);
  EXPECT_EQ(fs::file_size(fs::path(config_.out_dir) / "episode_4.hdf5"), 18u) << "left alone";
  const EpisodeReader reader(EpisodePath(config_.out_dir, 5));
  EXPECT_EQ(reader.num_ticks(), 20);
  const std::vector<std::string> cameras = {aloha::CameraNames()[0],
                                            aloha::CameraNames()[1],
                                            aloha::CameraNames()[2],
                                            aloha::CameraNames()[3],
                                            "camera_4",
                                            "camera_5"};
  EXPECT_EQ(reader.layout().camera_names, cameras);
  EXPECT_EQ(reader.layout().image_width, 32);
  EXPECT_EQ(reader.layout().image_height, 24);
  EXPECT_EQ(reader.layout().storage, ImageStorage::kJpeg);
  EXPECT_EQ(reader.layout().jpeg_colour, JpegColour::kStandard);
}

// A tick that arrives while the recorder is more than queue_ticks behind is lost, as when the
// LCM queue overflows; each tick the recorder takes costs it exactly the clock's work.
TEST_F(RecorderBenchTest, TicksArrivingWhileTheRecorderIsTooFarBehindAreDropped) {
  config_.ticks = 40;
  config_.queue_ticks = 2;
  SlowReceiveClock clock(50'000'000);  // 2.5 periods per tick
  const RecorderBenchResult result = RunRecorderBench(config_, &clock);
  EXPECT_GT(result.ticks_dropped, 0);
  EXPECT_GT(result.ticks_offered, 0);
  EXPECT_EQ(result.ticks_offered + result.ticks_dropped, 40);
  EXPECT_DOUBLE_EQ(result.tick_mean_ms, 50);
  EXPECT_DOUBLE_EQ(result.tick_max_ms, 50);
  EXPECT_LE(result.ticks_written, result.ticks_offered);
  // Keeping up with 2.5 periods of work per tick leaves room for 2 of every 5 ticks.
  EXPECT_NEAR(static_cast<double>(result.ticks_offered) / 40, 0.4, 0.05);
}

TEST_F(RecorderBenchTest, TheReportNamesTheCaseAndEveryFigure) {
  config_.storage = ImageStorage::kJpeg;
  RecorderBenchResult result;
  result.ticks_written = 19;
  result.ticks_dropped = 1;
  result.tick_mean_ms = 1.25;
  result.tick_p99_ms = 3;
  result.tick_max_ms = 4;
  result.close_ms = 12;
  result.rss_mb = {10, 11, 12, 13};
  result.peak_rss_mb = 14;
  result.file_mb = 2;
  result.write_mb_per_s = 5;
  result.cpu_percent = 30;
  result.wall_s = 0.4;
  EXPECT_EQ(FormatBenchResult(config_, result),
            "2 cameras 32x24 raw in -> JPEG (ALOHA colours) storage, 20 ticks (0.4 s at 50 Hz)\n"
            "  ticks written 19, dropped 1 (queue 25 ticks)\n"
            "  per-tick processing [ms]: mean 1.2, p99 3.0, max 4.0 (budget 20.0)\n"
            "  close (flush + fsync + rename) [ms]: 12.0\n"
            "  resident memory [MiB] at 25/50/75/100 %: 10.0 11.0 12.0 13.0; peak 14.0\n"
            "  file 2.0 MiB, write throughput 5.0 MiB/s, CPU 30.0 % of one core over 0.4 s\n");
}

}  // namespace
}  // namespace msact::recorder
