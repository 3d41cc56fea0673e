#include "services/viewer/camera_feed.h"

#include <gtest/gtest.h>

#include "tests/common/test_messages.h"

namespace msact::viewer {
namespace {

image_t Frame(const std::string& camera, int64_t seq, int64_t utime) {
  return testing::RgbFrame(camera, 4, 2, utime, seq, static_cast<uint8_t>(seq));
}

// One point at (x_px, 1) on a 5x3 frame, predicted to go to (1, 1) then (4, 2) [px].
attention_points_t Attention(const std::string& camera, int64_t frame_utime, float x_px) {
  attention_points_t a = testing::AttentionPoints(camera, 5, 3, frame_utime, {{x_px, 1.0f}}, 2);
  a.future_xy = {{{{0.25f, 0.5f}}, {{1.0f, 1.0f}}}};
  return a;
}

CameraFeeds::Config TopAndFront() {
  CameraFeeds::Config config;
  config.cameras = {"top", "front"};
  return config;
}

TEST(CameraFeedsTest, PointsGoOnTheFrameTheyWereComputedOnNotTheNewest) {
  CameraFeeds feeds(TopAndFront());
  for (int i = 0; i < 5; ++i) feeds.OnFrame("top", Frame("top", i, 1000 + 20 * i), 10'000 + i);
  feeds.OnAttention(Attention("top", 1040, 2.0f));  // computed on frame seq 2
  const auto summaries = feeds.Summaries(10'010);
  ASSERT_EQ(summaries.size(), 1u);
  ASSERT_TRUE(summaries[0].overlay);
  EXPECT_EQ(summaries[0].latest_seq, 4);
  EXPECT_EQ(summaries[0].overlay->frame_seq, 2);
  EXPECT_EQ(summaries[0].overlay->frame_utime, 1040);
  EXPECT_FLOAT_EQ(summaries[0].overlay->points_px[0][0], 2.0f);
  // Future points are normalised to the full image: x * (W - 1), y * (H - 1).
  ASSERT_EQ(summaries[0].overlay->future_px.size(), 2u);
  EXPECT_FLOAT_EQ(summaries[0].overlay->future_px[0][0][0], 1.0f);
  EXPECT_FLOAT_EQ(summaries[0].overlay->future_px[1][0][1], 2.0f);
  EXPECT_EQ(feeds.Frame("top", 2)->data[0], 2);
}

TEST(CameraFeedsTest, PointsWhoseFrameIsNotHeldAreShownOverNoFrame) {
  CameraFeeds feeds(TopAndFront());
  feeds.OnFrame("top", Frame("top", 0, 1000), 10'000);
  feeds.OnAttention(Attention("top", 999, 1.0f));
  EXPECT_EQ(feeds.Summaries(10'000)[0].overlay->frame_seq, -1);
  // The frame arriving after its points (packets crossing) still gets them.
  feeds.OnAttention(Attention("top", 1020, 1.0f));
  EXPECT_EQ(feeds.Summaries(10'000)[0].overlay->frame_seq, -1);
  feeds.OnFrame("top", Frame("top", 1, 1020), 10'020);
  EXPECT_EQ(feeds.Summaries(10'020)[0].overlay->frame_seq, 1);
}

TEST(CameraFeedsTest, AnOverlayLosesItsFrameWhenTheRingDropsIt) {
  CameraFeeds::Config config = TopAndFront();
  config.frames_per_camera = 3;
  CameraFeeds feeds(config);
  feeds.OnFrame("top", Frame("top", 0, 1000), 1);
  feeds.OnAttention(Attention("top", 1000, 1.0f));
  EXPECT_EQ(feeds.Summaries(1)[0].overlay->frame_seq, 0);
  for (int i = 1; i < 4; ++i) feeds.OnFrame("top", Frame("top", i, 1000 + i), 1 + i);
  EXPECT_EQ(feeds.Summaries(5)[0].overlay->frame_seq, -1);
  EXPECT_EQ(feeds.Frame("top", 0), nullptr);
  EXPECT_EQ(feeds.Frame("top", -1)->seq, 3);
}

TEST(CameraFeedsTest, StaleAfterTheLimitAndRatesAndDropsCounted) {
  CameraFeeds::Config config = TopAndFront();
  config.stale_after_us = 500'000;
  CameraFeeds feeds(config);
  // 50 Hz for one second, with seq 10 and 11 lost.
  for (int i = 0; i < 52; ++i) {
    if (i == 10 || i == 11) continue;
    feeds.OnFrame("front", Frame("front", i, 20'000 * i), 1'000'000 + 20'000 * i);
  }
  const int64_t last_recv = 1'000'000 + 20'000 * 51;
  CameraSummary s = feeds.Summaries(last_recv)[0];
  EXPECT_FALSE(s.stale);
  EXPECT_EQ(s.dropped, 2);
  EXPECT_EQ(s.frames, 50);
  EXPECT_NEAR(s.fps, 49, 1.5);
  s = feeds.Summaries(last_recv + 500'001)[0];
  EXPECT_TRUE(s.stale);
  EXPECT_NEAR(s.age_ms, 500, 1);
  EXPECT_NEAR(s.fps, 25, 1.5);  // the last second still holds half the frames
  EXPECT_EQ(feeds.Summaries(last_recv + 1'000'001)[0].fps, 0);
}

TEST(CameraFeedsTest, ACameraKnownOnlyFromPointsIsStale) {
  CameraFeeds feeds(TopAndFront());
  feeds.OnAttention(Attention("front", 5, 1.0f));
  const auto s = feeds.Summaries(10);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_TRUE(s[0].stale);
  EXPECT_EQ(s[0].frames, 0);
  EXPECT_EQ(feeds.Frame("front", -1), nullptr);
}

// A peer naming cameras nobody asked for cannot grow the viewer's memory.
TEST(CameraFeedsTest, CamerasNotConfiguredAreIgnoredAndCounted) {
  CameraFeeds feeds(TopAndFront());
  for (int i = 0; i < 100; ++i) {
    feeds.OnFrame("camera_" + std::to_string(i), Frame("x", i, i), i);
    feeds.OnAttention(Attention("camera_" + std::to_string(i), i, 1.0f));
  }
  EXPECT_TRUE(feeds.Summaries(100).empty());
  EXPECT_EQ(feeds.ignored(), 200);
  // The channel decides which camera a frame is, not the name inside it.
  feeds.OnFrame("top", Frame("front", 0, 5), 5);
  ASSERT_EQ(feeds.Summaries(5).size(), 1u);
  EXPECT_EQ(feeds.Summaries(5)[0].name, "top");
}

}  // namespace
}  // namespace msact::viewer
