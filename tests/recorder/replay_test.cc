#include "services/recorder/replay.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "services/common/episode_files.h"
#include "services/recorder/recorder_service.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

constexpr int kTicks = 12;

class ReplayTest : public RecorderFixture {
 protected:
  void SetUp() override {
    Recorder recorder(Config("original"));
    std::string error;
    ASSERT_TRUE(recorder.Start(Ticks(kTicks), &error));
    Feed(&recorder, 0, kTicks + 1, Jpeg(/*top_capture_offset_us=*/-3000));
    original_ = EpisodePath((dir_ / "original").string(), 0);
    ASSERT_TRUE(fs::exists(original_));
  }

  RecorderConfig Config(const std::string& out) const {
    RecorderConfig config = RecorderFixture::Config(out);
    config.storage = ImageStorage::kJpeg;
    // Stored as sent, so replay can send the very bytes (ALOHA's colours: the last test).
    config.jpeg_colour = JpegColour::kStandard;
    return config;
  }
  static FeedOptions Jpeg(int64_t top_capture_offset_us) {
    FeedOptions options;
    options.top_jpeg = options.front_jpeg = true;
    options.top_capture_offset_us = top_capture_offset_us;
    return options;
  }

  std::string original_;
};

TEST_F(ReplayTest, PublishesEveryTickAtTheRequestedPace) {
  FakeClock clock;
  LcmNode node("memq://", "replay-test", &clock);
  std::vector<arm_state_t> states;
  std::vector<arm_command_t> commands;
  std::vector<image_t> top;
  node.Subscribe<arm_state_t>(
      kStateChannel, [&](const arm_state_t& m, const ReceiveInfo&) { states.push_back(m); });
  node.Subscribe<arm_command_t>(
      kCommandChannel, [&](const arm_command_t& m, const ReceiveInfo&) { commands.push_back(m); });
  node.Subscribe<image_t>("CAMERA_TOP",
                          [&](const image_t& m, const ReceiveInfo&) { top.push_back(m); });
  ReplayConfig config;
  config.episode_path = original_;
  config.speed = 2;
  EpisodeReplayer dut(config, &node, &clock);
  const int64_t start_ns = clock.MonotonicNs();
  EXPECT_EQ(dut.Run({}), kTicks);
  EXPECT_EQ(clock.MonotonicNs() - start_ns, (kTicks - 1) * kPeriodUs * 1000 / 2);
  ASSERT_EQ(states.size(), static_cast<size_t>(kTicks));
  ASSERT_EQ(commands.size(), static_cast<size_t>(kTicks));
  ASSERT_EQ(top.size(), static_cast<size_t>(kTicks));
  EpisodeReader reader(original_);
  for (int t = 0; t < kTicks; ++t) {
    EXPECT_NEAR(states[t].position[4], StatePosition(t, 4), 1e-6);
    EXPECT_NEAR(commands[t].position[4], CommandPosition(t, 4), 1e-6);
    EXPECT_EQ(commands[t].observation_utime, states[t].utime);
    EXPECT_EQ(+top[t].pixel_format, +image_t::PIXEL_FORMAT_JPEG);
    EXPECT_EQ(top[t].data, reader.ReadStoredFrame("top", t));
    EXPECT_EQ(top[t].utime, states[t].utime - 1500) << "capture offsets are kept (scaled)";
    if (t > 0) {
      EXPECT_EQ(states[t].utime - states[t - 1].utime, kPeriodUs / 2);
    }
  }
}

TEST_F(ReplayTest, TheStopPredicateEndsTheReplayBetweenTicks) {
  FakeClock clock;
  LcmNode node("memq://", "replay-test", &clock);
  ReplayConfig config;
  config.episode_path = original_;
  config.speed = 0;
  EpisodeReplayer dut(config, &node, &clock);
  int asked = 0;
  EXPECT_EQ(dut.Run([&] { return ++asked > 5; }), 5);
}

TEST_F(ReplayTest, RecordingAReplayReproducesTheEpisode) {
  FakeClock clock;
  LcmNode node("memq://", "replay-test", &clock);
  Recorder recorder(Config("again"));
  RecorderService service(&node, &recorder);
  std::string error;
  ASSERT_TRUE(recorder.Start(EpisodeRequest{}, &error));
  ReplayConfig config;
  config.episode_path = original_;
  EpisodeReplayer dut(config, &node, &clock);
  dut.Run({});
  node.Drain();
  recorder.Stop();
  std::optional<EpisodeResult> result = recorder.TakeResult();
  ASSERT_TRUE(result && result->kept);
  EpisodeReader again(result->path), reader(original_);
  ASSERT_EQ(again.num_ticks(), kTicks);
  EXPECT_EQ(again.ReadJointArray("qpos"), reader.ReadJointArray("qpos"));
  EXPECT_EQ(again.ReadJointArray("action"), reader.ReadJointArray("action"));
  for (int t = 0; t < kTicks; ++t) {
    EXPECT_EQ(again.ReadStoredFrame("front", t), reader.ReadStoredFrame("front", t));
  }
  EXPECT_EQ(result->report.dropped_ticks, 0);
}

// An episode in ALOHA's JPEG colours goes out as cameras send JPEG: standard colours.
TEST_F(ReplayTest, AlohaColourFramesAreSentInStandardColours) {
  RecorderConfig config = Config("aloha");
  config.jpeg_colour = JpegColour::kAloha;
  {
    Recorder recorder(config);
    std::string error;
    ASSERT_TRUE(recorder.Start(Ticks(3), &error));
    Feed(&recorder, 0, 4, Jpeg(0));
  }
  FakeClock clock;
  LcmNode node("memq://", "replay-test", &clock);
  std::vector<image_t> top;
  node.Subscribe<image_t>("CAMERA_TOP",
                          [&](const image_t& m, const ReceiveInfo&) { top.push_back(m); });
  ReplayConfig replay;
  replay.episode_path = EpisodePath((dir_ / "aloha").string(), 0);
  replay.speed = 0;
  EpisodeReplayer dut(replay, &node, &clock);
  EXPECT_EQ(dut.Run({}), 3);
  node.Drain();
  ASSERT_EQ(top.size(), 3u);
  EpisodeReader reader(replay.episode_path);
  ASSERT_EQ(reader.layout().jpeg_colour, JpegColour::kAloha);
  ImageCodec codec;
  for (int t = 0; t < 3; ++t) {
    EXPECT_EQ(+top[t].pixel_format, +image_t::PIXEL_FORMAT_JPEG);
    const Image sent = codec.DecodeJpeg(top[t].data);
    Image stored;
    reader.ReadFrame("top", t, &stored);
    double error = 0;
    for (size_t i = 0; i < sent.data.size(); ++i) error += std::abs(sent.data[i] - stored.data[i]);
    EXPECT_LT(error / static_cast<double>(sent.data.size()), 4.0) << "tick " << t;
  }
}

}  // namespace
}  // namespace msact::recorder
