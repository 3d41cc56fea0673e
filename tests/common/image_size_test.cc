#include "services/common/image_size.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace msact {
namespace {

TEST(ImageSizeTest, ParsesHeightByWidthAndRejectsEverythingElse) {
  int height = 0, width = 0;
  ParseImageSize("480x640", &height, &width);
  EXPECT_EQ(height, 480);
  EXPECT_EQ(width, 640);
  for (const char* bad : {"", "480", "480x", "x640", "0x640", "480x-1", "480x640x3", "480 x 640",
                          "480x640px", "axb"}) {
    EXPECT_THROW(ParseImageSize(bad, &height, &width), std::invalid_argument) << bad;
  }
  EXPECT_EQ(height, 480);  // untouched by a failed parse
}

}  // namespace
}  // namespace msact
