#include "services/camera/test_pattern.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "services/common/image_codec.h"

namespace msact::camera {
namespace {

TEST(TestPatternTest, CounterReadsBackRawAndThroughJpeg) {
  ImageCodec codec;
  std::mt19937_64 rng(7);
  for (const auto& [width, height] :
       {std::pair{640, 480}, std::pair{160, 120}, std::pair{128, 96}}) {
    for (int trial = 0; trial < 20; ++trial) {
      const int64_t index = static_cast<int64_t>(rng() & 0xffffffffULL);
      Image frame;
      RenderTestPattern(index, "top", width, height, &frame);
      ASSERT_EQ(frame.width, width);
      ASSERT_EQ(frame.format, PixelFormat::kBgr8);
      EXPECT_EQ(ReadFrameCounter(ImageView::Of(frame)), index) << width << "x" << height;
      const Image decoded =
          codec.DecodeJpeg(codec.EncodeJpeg(ImageView::Of(frame), 50), PixelFormat::kRgb8);
      EXPECT_EQ(ReadFrameCounter(ImageView::Of(decoded)), index) << width << "x" << height;
      Image gray;
      ConvertPixels(ImageView::Of(decoded), PixelFormat::kGray8, &gray);
      EXPECT_EQ(ReadFrameCounter(ImageView::Of(gray)), index);
    }
  }
}

TEST(TestPatternTest, IndicesWrapToTheirLow32Bits) {
  Image frame;
  RenderTestPattern((int64_t{5} << 32) + 17, "front", 320, 240, &frame);
  EXPECT_EQ(ReadFrameCounter(ImageView::Of(frame)), 17);
}

TEST(TestPatternTest, ShapesMoveBetweenFrames) {
  Image a, b;
  RenderTestPattern(10, "top", 320, 240, &a);
  RenderTestPattern(11, "top", 320, 240, &b);
  int differing_rows = 0;  // below the code, where only the scene is
  for (int y = 48; y < 240; ++y) {
    for (int x = 0; x < 320 * 3; ++x) {
      if (a.data[y * 320 * 3 + x] != b.data[y * 320 * 3 + x]) {
        ++differing_rows;
        break;
      }
    }
  }
  EXPECT_GT(differing_rows, 10);
}

TEST(TestPatternTest, ImagesWithoutACodeReadAsNothing) {
  Image flat(320, 240, PixelFormat::kRgb8);
  EXPECT_EQ(ReadFrameCounter(ImageView::Of(flat)), std::nullopt);  // all black: check fails
  std::fill(flat.data.begin(), flat.data.end(), 255);
  EXPECT_EQ(ReadFrameCounter(ImageView::Of(flat)), std::nullopt);
  Image small(64, 48, PixelFormat::kRgb8);
  EXPECT_EQ(ReadFrameCounter(ImageView::Of(small)), std::nullopt);
  Image frame;
  EXPECT_THROW(RenderTestPattern(0, "top", 100, 100, &frame), std::invalid_argument);
}

}  // namespace
}  // namespace msact::camera
