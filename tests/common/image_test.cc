#include "services/common/image.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "msact/image_t.hpp"

namespace msact {
namespace {

TEST(ImageTest, PixelFormatsMatchTheWireAndKnowTheirBytesPerPixel) {
  EXPECT_EQ(static_cast<int>(PixelFormat::kRgb8), +image_t::PIXEL_FORMAT_RGB8);
  EXPECT_EQ(static_cast<int>(PixelFormat::kBgr8), +image_t::PIXEL_FORMAT_BGR8);
  EXPECT_EQ(static_cast<int>(PixelFormat::kGray8), +image_t::PIXEL_FORMAT_GRAY8);
  EXPECT_EQ(static_cast<int>(PixelFormat::kJpeg), +image_t::PIXEL_FORMAT_JPEG);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kRgb8), 3);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kBgr8), 3);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kGray8), 1);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kJpeg), 0);
}

TEST(ImageTest, ARawImageIsTightlyPackedAndItsViewBorrowsIt) {
  const Image rgb(5, 3, PixelFormat::kRgb8);
  EXPECT_EQ(rgb.data.size(), 45u);
  EXPECT_EQ(rgb.row_stride(), 15);
  EXPECT_FALSE(rgb.empty());
  const Image gray(5, 3, PixelFormat::kGray8);
  EXPECT_EQ(gray.row_stride(), 5);
  const ImageView view = ImageView::Of(rgb);
  EXPECT_EQ(view.data, rgb.data.data());
  EXPECT_EQ(view.row_stride, 15);
  EXPECT_EQ(view.width, 5);
  EXPECT_EQ(view.height, 3);
  EXPECT_TRUE(Image().empty());
  EXPECT_TRUE(Image(0, 4, PixelFormat::kRgb8).empty());
}

TEST(ImageTest, AJpegOrNegativelySizedRawImageIsRefused) {
  EXPECT_THROW(Image(4, 4, PixelFormat::kJpeg), std::invalid_argument);
  EXPECT_THROW(Image(-1, 4, PixelFormat::kRgb8), std::invalid_argument);
  EXPECT_THROW(Image(4, -1, PixelFormat::kGray8), std::invalid_argument);
}

}  // namespace
}  // namespace msact
