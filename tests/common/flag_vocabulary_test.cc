#include "services/common/flag_vocabulary.h"

#include <gtest/gtest.h>

namespace msact {
namespace {

TEST(FlagVocabularyTest, ADurationIsANumberAndItsUnit) {
  EXPECT_DOUBLE_EQ(*ParseDurationS("20s"), 20);
  EXPECT_DOUBLE_EQ(*ParseDurationS("60ms"), 0.06);
  EXPECT_DOUBLE_EQ(*ParseDurationS("1.5min"), 90);
  EXPECT_DOUBLE_EQ(*ParseDurationS("500us"), 5e-4);
  EXPECT_DOUBLE_EQ(*ParseDurationS("2h"), 7200);
  EXPECT_DOUBLE_EQ(*ParseDurationS("0s"), 0);
  for (const char* refused :
       {"60", "", "ms", "20 s", "20sec", "-1s", "25h", "nans", "infs", "1e400s"}) {
    EXPECT_FALSE(ParseDurationS(refused)) << refused;
  }
}

TEST(FlagVocabularyTest, DurationTextReadsBackAsTheSameDuration) {
  for (double seconds : {0.0, 5e-4, 0.06, 0.25, 1.0, 20.0, 120.0}) {
    EXPECT_DOUBLE_EQ(*ParseDurationS(DurationText(seconds)), seconds) << DurationText(seconds);
  }
  EXPECT_EQ(DurationText(0.06), "60ms");
  EXPECT_EQ(DurationText(20), "20s");
}

// Flags as a user types them, through CLI11: the field gets its own unit, a malformed value is
// a parse error (exit 2 via ParseFlags), and the help shows the default in the vocabulary.
TEST(FlagVocabularyTest, DurationFlagsFillTheirFieldInItsUnit) {
  CLI::App app;
  int64_t watchdog_us = 60'000;
  double timeout_s = 2.5;
  AddDurationOption(&app, "--watchdog", &watchdog_us, "hold after this");
  CLI::Option* timeout = AddDurationOption(&app, "--timeout", &timeout_s, "give up after this");
  EXPECT_EQ(timeout->get_default_str(), "2.5s");
  app.parse("--timeout 1.5min --watchdog 0.1s", false);
  EXPECT_EQ(watchdog_us, 100'000);
  EXPECT_DOUBLE_EQ(timeout_s, 90);

  CLI::App bare;
  int64_t field_us = 0;
  AddDurationOption(&bare, "--watchdog", &field_us, "");
  EXPECT_THROW(bare.parse("--watchdog 60", false), CLI::ValidationError);
  EXPECT_EQ(field_us, 0);
}

TEST(FlagVocabularyTest, AnImageSizeIsHeightByWidth) {
  CLI::App app;
  std::string image;
  app.add_option("--image", image)->check(ImageSizeCheck());
  app.parse("--image 480x640", false);
  EXPECT_EQ(image, "480x640");
  for (const char* refused : {"640", "480x", "x640", "480x640x3", "0x640", "480by640"}) {
    CLI::App again;
    again.add_option("--image", image)->check(ImageSizeCheck());
    EXPECT_THROW(again.parse(std::string("--image ") + refused, false), CLI::ValidationError)
        << refused;
  }
}

}  // namespace
}  // namespace msact
