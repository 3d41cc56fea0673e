#include "services/sim/episode_trace.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "services/common/channels.h"
#include "tests/common/test_messages.h"
#include "tests/common/test_support.h"

namespace msact::sim {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kWidth = 32, kHeight = 24;
constexpr int64_t kUtime0 = 1'000'000;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// An episode of the sim traced tick by tick, with the policy's messages for some of its
// observations arriving over (in-process) LCM, as SimService drives the tracer.
class EpisodeTraceTest : public ::testing::Test {
 protected:
  EpisodeTraceTest() { sim_.Reset(1); }

  // Observes `ticks` ticks (frames uniformly 10, 11, ...), stepping the sim between them.
  void Observe(int ticks) {
    for (int t = 0; t < ticks; ++t) {
      Image frame(kWidth, kHeight, PixelFormat::kRgb8);
      std::fill(frame.data.begin(), frame.data.end(), static_cast<uint8_t>(10 + t));
      dut_.OnObservation(sim_, sim_.CameraId("top"), ObservationUtime(sim_.tick()), frame);
      sim_.Step();
    }
  }
  static int64_t ObservationUtime(int64_t tick) { return kUtime0 + 20'000 * tick; }
  void PublishPoints(const std::string& camera, int64_t tick, int future_steps) {
    attention_points_t points = testing::AttentionPoints(
        camera, kWidth, kHeight, ObservationUtime(tick), {{3, 4}, {31, 23}}, future_steps);
    points.observation_utime = ObservationUtime(tick);
    node_.Publish(kAttentionChannel, &points);
  }
  void PublishIntensity(int64_t tick) {
    modality_attention_t m{};
    m.observation_utime = ObservationUtime(tick);
    m.num_modalities = 2;
    m.modality_names = {"joints", "camera"};
    m.token_counts = {1, 12};
    m.intensity = {0.25f, 0.75f};
    node_.Publish(kModalityAttentionChannel, &m);
  }
  json Trace() {
    dut_.WriteEpisode(dir_.path().string());
    return json::parse(ReadFile(dir_.path() / "trace.json"));
  }

  testing::ScopedTempDir dir_{"msact_episode_trace"};
  FakeClock clock_;
  LcmNode node_{"memq://", "msact-sim", &clock_};
  AlohaSim sim_{{}, TaskId::kTransferCube, RobotConfig::OriginalAloha()};
  EpisodeTracer dut_{&node_, "top"};
};

TEST_F(EpisodeTraceTest, EveryTickHasItsStageAndWhereObjectsAndGrippersAppear) {
  dut_.BeginEpisode();
  Observe(5);
  const json trace = Trace();
  EXPECT_EQ(trace["camera"], "top");
  EXPECT_EQ(trace["width"], kWidth);
  EXPECT_EQ(trace["height"], kHeight);
  ASSERT_EQ(trace["ticks"].size(), 5u);
  for (int t = 0; t < 5; ++t) {
    const json& tick = trace["ticks"][t];
    EXPECT_EQ(tick["tick"], t);
    EXPECT_EQ(tick["stage"], 0);
    ASSERT_EQ(tick["objects_px"].size(), 1u) << "the cube";
    ASSERT_EQ(tick["grippers_px"].size(), 2u) << "left, right";
    for (const json& p : {tick["objects_px"][0], tick["grippers_px"][0], tick["grippers_px"][1]}) {
      EXPECT_GE(p[0].get<double>(), 0) << p;
      EXPECT_LT(p[0].get<double>(), kWidth) << p;
      EXPECT_GE(p[1].get<double>(), 0) << p;
      EXPECT_LT(p[1].get<double>(), kHeight) << p;
    }
    EXPECT_FALSE(tick.contains("points_px")) << "the policy sent nothing";
  }
  // The left gripper is on the image's left, the right one on its right (top camera).
  EXPECT_LT(trace["ticks"][0]["grippers_px"][0][0].get<double>(),
            trace["ticks"][0]["grippers_px"][1][0].get<double>());
}

// Frames are kept at the first and the last tick (and where a new stage is first reached), as
// binary PPM named in the tick's entry.
TEST_F(EpisodeTraceTest, TheFirstAndLastFramesAreWrittenAsPpm) {
  dut_.BeginEpisode();
  Observe(4);
  const json trace = Trace();
  EXPECT_EQ(trace["ticks"][0]["frame"], "frame_0.ppm");
  EXPECT_EQ(trace["ticks"][3]["frame"], "frame_3.ppm");
  EXPECT_FALSE(trace["ticks"][1].contains("frame"));
  EXPECT_FALSE(fs::exists(dir_.path() / "frame_1.ppm"));
  const std::string header = "P6\n32 24\n255\n";
  const std::string first = ReadFile(dir_.path() / "frame_0.ppm");
  ASSERT_EQ(first.size(), header.size() + kWidth * kHeight * 3);
  EXPECT_EQ(first.substr(0, header.size()), header);
  EXPECT_EQ(first[header.size()], 10);
  EXPECT_EQ(ReadFile(dir_.path() / "frame_3.ppm")[header.size()], 13);
  EXPECT_FALSE(fs::exists(dir_.path() / "trace.json.partial"));
}

// The policy's messages are matched to ticks by observation utime, whenever they arrive; only
// the traced camera's points count, and future points come with the ticks that have a frame.
TEST_F(EpisodeTraceTest, ThePolicysPointsAndIntensitiesGoWithTheTickTheyAnswer) {
  dut_.BeginEpisode();
  Observe(4);
  PublishPoints("top", 0, 2);
  PublishPoints("top", 1, 2);
  PublishPoints("front", 2, 0);
  PublishIntensity(1);
  node_.HandleFor(0);
  node_.Drain();
  const json trace = Trace();
  const json& t0 = trace["ticks"][0];
  EXPECT_EQ(t0["points_px"], json::parse("[[3.0, 4.0], [31.0, 23.0]]"));
  ASSERT_TRUE(t0.contains("future_px")) << "tick 0 has a frame";
  ASSERT_EQ(t0["future_px"].size(), 2u);
  EXPECT_NEAR(t0["future_px"][1][1][0].get<double>(), 31, 1e-4);
  EXPECT_NEAR(t0["future_px"][1][1][1].get<double>(), 23, 1e-4);
  const json& t1 = trace["ticks"][1];
  EXPECT_EQ(t1["points_px"].size(), 2u);
  EXPECT_FALSE(t1.contains("future_px")) << "no frame at tick 1";
  EXPECT_EQ(t1["intensity"], json::parse("[0.25, 0.75]"));
  EXPECT_FALSE(trace["ticks"][2].contains("points_px")) << "another camera's points";
  EXPECT_FALSE(trace["ticks"][3].contains("intensity"));
  EXPECT_EQ(trace["modality_names"], json::array({"joints", "camera"}));
  EXPECT_EQ(trace["modality_token_counts"], json::array({1, 12}));
}

TEST_F(EpisodeTraceTest, ANewEpisodeForgetsThePreviousOnesTicksAndMessages) {
  dut_.BeginEpisode();
  Observe(3);
  PublishPoints("top", 0, 0);
  node_.HandleFor(0);
  dut_.WriteEpisode((dir_.path() / "first").string());
  sim_.Reset(1);
  dut_.BeginEpisode();
  Observe(2);
  const json trace = Trace();
  ASSERT_EQ(trace["ticks"].size(), 2u);
  EXPECT_FALSE(trace["ticks"][0].contains("points_px")) << "the points were the last episode's";
  EXPECT_TRUE(fs::exists(dir_.path() / "first/trace.json"));
  EXPECT_TRUE(fs::exists(dir_.path() / "frame_1.ppm"));
  EXPECT_FALSE(fs::exists(dir_.path() / "frame_2.ppm"));
}

TEST_F(EpisodeTraceTest, ADirectoryThatCannotBeCreatedIsAnError) {
  dut_.BeginEpisode();
  Observe(1);
  std::ofstream(dir_.path() / "a_file") << "x";
  EXPECT_THROW(dut_.WriteEpisode((dir_.path() / "a_file/trace").string()), std::runtime_error);
}

}  // namespace
}  // namespace msact::sim
