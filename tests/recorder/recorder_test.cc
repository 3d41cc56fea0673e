#include "services/recorder/recorder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>

#include "services/common/episode_files.h"
#include "tests/common/act_layout.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

class RecorderTest : public RecorderFixture {
 protected:
  RecorderConfig Config(ImageStorage storage = ImageStorage::kRaw) const {
    RecorderConfig config = RecorderFixture::Config();
    config.storage = storage;
    config.sim = true;
    config.default_task = "transfer_cube";
    config.flush_interval_ticks = 5;
    config.source = "test";
    return config;
  }

  // Ticks [first, last): frames (camera 1 as JPEG), state, command, received a little late.
  void Run(Recorder* dut, int64_t first, int64_t last, bool front = true) {
    FeedOptions options;
    options.front_jpeg = true;
    options.send_front = front;
    options.state_delay_us = 100;
    options.command_delay_us = 200;
    Feed(dut, first, last, options);
  }
};

TEST_F(RecorderTest, RecordsAnEpisodeOfTheRequestedLengthWithItsQualityReport) {
  Recorder dut(Config());
  Run(&dut, 0, 5);
  std::string error;
  ASSERT_TRUE(dut.Start(Ticks(20), &error)) << error;
  EXPECT_EQ(dut.state(), Recorder::State::kStartPending);
  EXPECT_EQ(+dut.Status().state, +recorder_status_t::STATE_RECORDING);
  Run(&dut, 5, 40);
  EXPECT_EQ(dut.state(), Recorder::State::kIdle);
  std::optional<EpisodeResult> result = dut.TakeResult();
  ASSERT_TRUE(result);
  EXPECT_TRUE(result->kept);
  EXPECT_EQ(result->index, 0);
  EXPECT_EQ(result->report.num_ticks, 20);
  EXPECT_NEAR(result->report.mean_rate_hz, 50.0, 1e-6);
  EXPECT_EQ(result->report.dropped_ticks, 0);
  EXPECT_FALSE(dut.TakeResult());

  EpisodeReader reader(EpisodePath(dir_.string(), 0));
  ASSERT_EQ(reader.num_ticks(), 20);
  EXPECT_TRUE(reader.complete());
  EXPECT_TRUE(reader.metadata().sim);
  EXPECT_EQ(reader.metadata().task, "transfer_cube");
  const std::vector<float> qpos = reader.ReadJointArray("qpos");
  const std::vector<float> action = reader.ReadJointArray("action");
  const int64_t first = TickOf(qpos[0]);
  EXPECT_EQ(first, 5) << "the first state after Start is tick 0";
  Image frame;
  for (int64_t t = 0; t < 20; ++t) {
    const int64_t k = first + t;
    EXPECT_FLOAT_EQ(qpos[t * 14 + 13], static_cast<float>(StatePosition(k, 13)));
    EXPECT_FLOAT_EQ(action[t * 14 + 13], static_cast<float>(CommandPosition(k, 13)));
    reader.ReadFrame("top", t, &frame);
    EXPECT_EQ(frame.data, Pixels(k, 0, kWidth, kHeight));
    const Image decoded = codec_.DecodeJpeg(JpegPixels(&codec_, k, 1, kWidth, kHeight));
    reader.ReadFrame("front", t, &frame);
    EXPECT_EQ(frame.data, decoded.data) << "raw storage holds the decoded JPEG";
  }
  const auto attributes = ReadNumericRootAttributes(EpisodePath(dir_.string(), 0));
  EXPECT_DOUBLE_EQ(attributes.at("quality_num_ticks"), 20);
  EXPECT_DOUBLE_EQ(attributes.at("quality_rate_ok"), 1);
  EXPECT_DOUBLE_EQ(attributes.at("quality_dropped_frames_front"), 0);
  EXPECT_DOUBLE_EQ(attributes.at("quality_worst_gap_1_ms"), 20);
  EXPECT_NEAR(attributes.at("quality_state_latency_mean_ms"), 0.1, 1e-9);
  EXPECT_NEAR(attributes.at("quality_command_latency_mean_ms"), 0.2, 1e-9);
}

TEST_F(RecorderTest, StartWaitsUntilEveryCameraHasSentAFrame) {
  Recorder dut(Config());
  std::string error;
  ASSERT_TRUE(dut.Start(Ticks(3), &error));
  Run(&dut, 0, 4, /*front=*/false);
  EXPECT_EQ(dut.state(), Recorder::State::kStartPending);
  EXPECT_NE(dut.PendingReason().find("front"), std::string::npos) << dut.PendingReason();
  // A frame of the wrong size does not count as the camera's first, and the reason says why.
  dut.OnFrame(1, test_traffic::Frame(&codec_, 4, 1, "front", 2, 2, false, Utime(4)), Utime(4));
  EXPECT_NE(dut.PendingReason().find("front (its last frame was rejected: frame is 2x2"),
            std::string::npos)
      << dut.PendingReason();
  Run(&dut, 4, 9);
  ASSERT_EQ(dut.state(), Recorder::State::kIdle);
  EpisodeReader reader(EpisodePath(dir_.string(), 0));
  EXPECT_EQ(TickOf(reader.ReadJointArray("qpos")[0]), 4);
}

TEST_F(RecorderTest, IndicesContinueAfterTheHighestFileAndNeverOverwrite) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "episode_0.hdf5") << "x";
  std::ofstream(dir_ / "episode_3.hdf5.partial") << "x";
  std::ofstream(dir_ / "notes.txt") << "x";
  EXPECT_EQ(NextEpisodeIndex(dir_.string()), 4);
  const std::vector<EpisodeFileEntry> files = ListEpisodeFiles(dir_.string());
  ASSERT_EQ(files.size(), 2u);
  EXPECT_TRUE(files[1].partial);

  Recorder dut(Config());
  std::string error;
  EpisodeRequest request = Ticks(2);
  request.index = 3;
  EXPECT_FALSE(dut.Start(request, &error));
  EXPECT_NE(error.find("episode_3"), std::string::npos) << error;
  ASSERT_TRUE(dut.Start(Ticks(2), &error));
  EXPECT_EQ(dut.episode_index(), 4);
}

TEST_F(RecorderTest, EpisodeIndicesBeyondNineDigitsAreSeenAndNeverWritten) {
  fs::create_directories(dir_);
  // The file a corrupted RECORDER_CONTROL once produced: verify, info and the index must see it.
  std::ofstream(dir_ / "episode_2147483511.hdf5") << "x";
  const std::vector<EpisodeFileEntry> files = ListEpisodeFiles(dir_.string());
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0].index, 2147483511);
  EXPECT_EQ(NextEpisodeIndex(dir_.string()), 2147483512);
  Recorder dut(Config());
  std::string error;
  EXPECT_FALSE(dut.Start(Ticks(2), &error));
  EXPECT_NE(error.find("beyond 999999999"), std::string::npos) << error;
  fs::remove(dir_ / "episode_2147483511.hdf5");
  EpisodeRequest request = Ticks(2);
  request.index = 1'000'000'000;
  EXPECT_FALSE(dut.Start(request, &error));
  EXPECT_NE(error.find("beyond"), std::string::npos) << error;
}

TEST_F(RecorderTest, StopKeepsTheEpisodeSoFarAndDiscardDeletesIt) {
  Recorder dut(Config());
  std::string error;
  ASSERT_TRUE(dut.Start(Ticks(0), &error));
  Run(&dut, 0, 7);
  dut.Stop();
  std::optional<EpisodeResult> result = dut.TakeResult();
  ASSERT_TRUE(result && result->kept);
  EXPECT_EQ(EpisodeReader(result->path).num_ticks(), 7) << "the pending tick is kept too";

  ASSERT_TRUE(dut.Start(Ticks(0), &error));
  Run(&dut, 7, 12);
  EXPECT_EQ(dut.Status().ticks, 4);
  dut.Discard();
  result = dut.TakeResult();
  ASSERT_TRUE(result);
  EXPECT_FALSE(result->kept);
  EXPECT_FALSE(fs::exists(EpisodePath(dir_.string(), 1)));
  EXPECT_FALSE(fs::exists(EpisodePath(dir_.string(), 1) + ".partial"));
  EXPECT_EQ(NextEpisodeIndex(dir_.string()), 1);
}

TEST_F(RecorderTest, AFullDiskIsAClearErrorAndEarlierEpisodesStayIntact) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  Recorder dut(Config());
  std::string error;
  ASSERT_TRUE(dut.Start(Ticks(10), &error));
  Run(&dut, 0, 12);
  ASSERT_TRUE(dut.TakeResult()->kept);
  // /dev/full fails every write with ENOSPC, like a full disk.
  ASSERT_TRUE(dut.Start(Ticks(100), &error));
  EXPECT_EQ(dut.episode_index(), 1);
  fs::create_symlink("/dev/full", EpisodePath(dir_.string(), 1) + ".partial");
  Run(&dut, 12, 60);
  EXPECT_EQ(dut.state(), Recorder::State::kError);
  const recorder_status_t status = dut.Status();
  EXPECT_EQ(+status.state, +recorder_status_t::STATE_ERROR);
  EXPECT_NE(status.error.find("episode 1"), std::string::npos) << status.error;
  std::optional<EpisodeResult> result = dut.TakeResult();
  ASSERT_TRUE(result);
  EXPECT_FALSE(result->kept);
  EXPECT_FALSE(result->error.empty());
  EXPECT_FALSE(fs::exists(EpisodePath(dir_.string(), 1))) << "no finished file of a failed write";
  EXPECT_EQ(EpisodeReader(EpisodePath(dir_.string(), 0)).num_ticks(), 10);
  // The recorder accepts a new episode once space is back.
  fs::remove(EpisodePath(dir_.string(), 1) + ".partial");
  ASSERT_TRUE(dut.Start(Ticks(3), &error)) << error;
  Run(&dut, 60, 65);
  EXPECT_TRUE(dut.TakeResult()->kept);
}

TEST_F(RecorderTest, JpegStorageKeepsReceivedJpegBytesAndEncodesRawFrames) {
  RecorderConfig config = Config(ImageStorage::kJpeg);
  config.jpeg_quality = kJpegQuality;
  config.jpeg_colour = JpegColour::kStandard;
  Recorder dut(config);
  std::string error;
  ASSERT_TRUE(dut.Start(Ticks(5), &error));
  Run(&dut, 0, 7);
  EpisodeReader reader(EpisodePath(dir_.string(), 0));
  ASSERT_EQ(reader.layout().storage, ImageStorage::kJpeg);
  ASSERT_EQ(reader.layout().jpeg_colour, JpegColour::kStandard);
  const int64_t first = TickOf(reader.ReadJointArray("qpos")[0]);
  for (int64_t t = 0; t < 5; ++t) {
    EXPECT_EQ(reader.ReadStoredFrame("front", t),
              JpegPixels(&codec_, first + t, 1, kWidth, kHeight));
    EXPECT_EQ(reader.ReadStoredFrame("top", t), JpegPixels(&codec_, first + t, 0, kWidth, kHeight));
  }
}

// The default, ALOHA's colours: a camera's JPEG is re-encoded, and reads back as it was sent.
TEST_F(RecorderTest, JpegStorageInAlohasColoursReencodesCameraJpeg) {
  RecorderConfig config = Config(ImageStorage::kJpeg);
  config.jpeg_quality = 95;
  Recorder dut(config);
  std::string error;
  ASSERT_TRUE(dut.Start(Ticks(5), &error));
  Run(&dut, 0, 7);
  EpisodeReader reader(EpisodePath(dir_.string(), 0));
  ASSERT_EQ(reader.layout().jpeg_colour, JpegColour::kAloha);
  const int64_t first = TickOf(reader.ReadJointArray("qpos")[0]);
  for (int64_t t = 0; t < 5; ++t) {
    const std::vector<uint8_t> sent = JpegPixels(&codec_, first + t, 1, kWidth, kHeight);
    EXPECT_NE(reader.ReadStoredFrame("front", t), sent);
    const Image expected = codec_.DecodeJpeg(sent);
    Image stored;
    reader.ReadFrame("front", t, &stored);
    ASSERT_EQ(stored.data.size(), expected.data.size());
    double error = 0;
    for (size_t i = 0; i < stored.data.size(); ++i) {
      error += std::abs(stored.data[i] - expected.data[i]);
    }
    EXPECT_LT(error / static_cast<double>(stored.data.size()), 4.0) << "tick " << t;
  }
}

// A JPEG with a second scan after its image has a good header and a body TurboJPEG refuses
// ("Didn't expect more than one scan"; a body cut short only warns). Stored in ALOHA's colours
// it must be decoded to be re-encoded: it is one rejected frame (the tick takes the camera's
// previous one), never the end of the demonstration.
TEST_F(RecorderTest, ACameraJpegWithACorruptBodyIsOneRejectedFrameNotAFailedEpisode) {
  for (const ImageStorage storage : {ImageStorage::kJpeg, ImageStorage::kRaw}) {
    SCOPED_TRACE(storage == ImageStorage::kJpeg ? "jpeg" : "raw");
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    Recorder dut(Config(storage));
    std::string error;
    ASSERT_TRUE(dut.Start(Ticks(6), &error)) << error;
    Run(&dut, 0, 3);
    image_t cut = FrameAt(3, 1, /*jpeg=*/true);
    const uint8_t start_of_scan[] = {0xFF, 0xDA};
    const auto scan =
        std::search(cut.data.begin(), cut.data.end(), start_of_scan, start_of_scan + 2);
    ASSERT_NE(scan, cut.data.end());
    const std::vector<uint8_t> scan_header(scan, scan + 2 + (scan[2] << 8 | scan[3]));
    cut.data.resize(cut.data.size() - 2);  // its end-of-image marker
    cut.data.insert(cut.data.end(), scan_header.begin(), scan_header.end());
    cut.data.insert(cut.data.end(), {0x00, 0xFF, 0xD9});
    cut.size = static_cast<int32_t>(cut.data.size());
    dut.OnFrame(0, FrameAt(3, 0, false), Utime(3));
    dut.OnFrame(1, cut, Utime(3));
    dut.OnState(test_traffic::State(3, Utime(3)), Utime(3) + 100);
    dut.OnCommand(test_traffic::Command(3, Utime(3)), Utime(3) + 200);
    Run(&dut, 4, 8);
    EXPECT_EQ(dut.last_error(), "");
    EXPECT_EQ(dut.rejected_messages(), 1);
    EpisodeReader reader(EpisodePath(dir_.string(), 0));
    EXPECT_TRUE(reader.complete());
    EXPECT_EQ(reader.num_ticks(), 6);
  }
}

// The layout ACT's and LeRobot's loaders read: names, shapes, dtypes and the `sim` attribute.
TEST_F(RecorderTest, RecordedEpisodeHasActLayout) {
  Recorder dut(Config());
  std::string error;
  ASSERT_TRUE(dut.Start(Ticks(6), &error));
  Run(&dut, 0, 8);
  testing::ExpectActRawLayout(EpisodePath(dir_.string(), 0), 6, 14, {"top", "front"}, kHeight,
                              kWidth);
}

TEST_F(RecorderTest, ControlMessagesStartStopAndDiscard) {
  Recorder dut(Config());
  Run(&dut, 0, 2);
  recorder_control_t control{};
  control.command = recorder_control_t::COMMAND_START;
  control.episode_index = -1;
  control.task = "insertion";
  control.duration_s = 0.1;  // 5 ticks at 50 Hz
  std::string error;
  ASSERT_TRUE(ApplyControl(control, &dut, &error)) << error;
  EXPECT_FALSE(ApplyControl(control, &dut, &error)) << "already recording";
  Run(&dut, 2, 10);
  std::optional<EpisodeResult> result = dut.TakeResult();
  ASSERT_TRUE(result && result->kept);
  EpisodeReader reader(result->path);
  EXPECT_EQ(reader.num_ticks(), 5);
  EXPECT_EQ(reader.metadata().task, "insertion");
  control.duration_s = 0;
  ASSERT_TRUE(ApplyControl(control, &dut, &error));
  Run(&dut, 10, 13);
  control.command = recorder_control_t::COMMAND_DISCARD;
  ASSERT_TRUE(ApplyControl(control, &dut, &error));
  EXPECT_FALSE(dut.TakeResult()->kept);
  EXPECT_EQ(DurationTicks(20, 20'000), 1000);
  EXPECT_EQ(DurationTicks(0, 20'000), 0);
  // RECORDER_CONTROL's duration_s is any finite double that is not negative.
  EXPECT_EQ(DurationTicks(1e300, 20'000), static_cast<int64_t>(kMaxTicks));
  EXPECT_EQ(DurationTicks(std::numeric_limits<double>::max(), 1), static_cast<int64_t>(kMaxTicks));
}

}  // namespace
}  // namespace msact::recorder
