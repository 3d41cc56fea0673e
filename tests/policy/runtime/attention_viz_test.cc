#include "services/policy/runtime/attention_viz.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "services/common/channels.h"
#include "tests/common/test_messages.h"
#include "tests/common/test_support.h"

namespace msact::policy {
namespace {

// Pixels of `image` (RGB8) within 60 of `rgb` in every channel, in columns [x_begin, x_end).
int CountNear(const Image& image, const std::array<int, 3>& rgb, int x_begin, int x_end) {
  int count = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = x_begin; x < x_end; ++x) {
      const uint8_t* p = &image.data[(y * image.width + x) * 3];
      bool near = true;
      for (int c = 0; c < 3; ++c) near = near && std::abs(p[c] - rgb[c]) < 60;
      count += near;
    }
  }
  return count;
}

constexpr std::array<int, 3> kGreen{0, 255, 0}, kYellow{255, 220, 0};

TEST(AttentionVizTest, APointIsAGreenCircleWithAYellowArrowToWhereItGoesNext) {
  Image image(160, 120, PixelFormat::kRgb8);
  // One point on the left third, predicted to move to the right edge.
  DrawAttentionPoints({0.2f, 0.5f}, {0.9f, 0.5f}, &image);
  EXPECT_GT(CountNear(image, kGreen, 0, 53), 10);
  EXPECT_EQ(CountNear(image, kGreen, 107, 160), 0);
  EXPECT_GT(CountNear(image, kYellow, 107, 160), 5);  // the arrow's far end
  // Without a prediction: the circle only.
  Image still(160, 120, PixelFormat::kRgb8);
  DrawAttentionPoints({0.2f, 0.5f}, {}, &still);
  EXPECT_GT(CountNear(still, kGreen, 0, 53), 10);
  EXPECT_EQ(CountNear(still, kYellow, 0, 160), 0);
}

class AttentionViewerTest : public ::testing::Test {
 protected:
  // Publishes a frame of `camera` and then its attention points, and handles both.
  void PublishPair(const std::string& camera, int64_t utime) {
    image_t frame = msact::testing::RgbFrame(camera, 64, 48, utime, seq_++, 40);
    node_.Publish(CameraChannel(camera), &frame);
    attention_points_t points = msact::testing::AttentionPoints(
        camera, 64, 48, utime, {{10.f, 20.f}, {50.f, 30.f}}, /*num_future_steps=*/3);
    node_.Publish(kAttentionChannel, &points);
    node_.Drain();
  }
  int Pngs() const {
    int count = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir_.path())) {
      count += entry.path().extension() == ".png";
    }
    return count;
  }
  msact::testing::ScopedTempDir dir_{"msact_attention_viz"};
  LcmNode node_{"memq://", "msact-viz-test"};
  int64_t seq_ = 0;
};

TEST_F(AttentionViewerTest, EachAttentionMessageOfItsCameraBecomesAPngUntilEnough) {
  AttentionViewer dut("top", dir_.path().string(), 2, &node_);
  attention_points_t early = msact::testing::AttentionPoints("top", 64, 48, 1, {{10.f, 20.f}}, 0);
  node_.Publish(kAttentionChannel, &early);
  node_.Drain();
  EXPECT_EQ(dut.written(), 0) << "no frame to draw on yet";
  PublishPair("front", 2'000'000);  // another camera's points
  EXPECT_EQ(dut.written(), 0);
  PublishPair("top", 3'000'000);
  EXPECT_EQ(dut.written(), 1);
  EXPECT_FALSE(dut.done());
  PublishPair("top", 4'000'000);
  PublishPair("top", 5'000'000);
  EXPECT_EQ(dut.written(), 2);
  EXPECT_TRUE(dut.done());
  EXPECT_EQ(Pngs(), 2);
  const cv::Mat first = cv::imread((dir_.path() / "attention_000000.png").string());
  ASSERT_FALSE(first.empty());
  EXPECT_EQ(first.cols, 64);
  EXPECT_EQ(first.rows, 48);
  const cv::Vec3b background = first.at<cv::Vec3b>(47, 32);
  EXPECT_EQ(background, cv::Vec3b(40, 40, 40)) << "the frame's own pixels";
}

TEST(AttentionVizPngTest, AnUnwritablePathIsAnError) {
  const Image image(8, 8, PixelFormat::kRgb8);
  EXPECT_THROW(WritePng(image, "/nonexistent_dir_msact/x.png"), std::runtime_error);
}

}  // namespace
}  // namespace msact::policy
