#include <gtest/gtest.h>

#include "services/recorder/app.h"
#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

using RecorderFlagsTest = RecorderFixture;

TEST_F(RecorderFlagsTest, TheFlagsBecomeTheRecorderConfigInItsUnits) {
  RecorderFlags flags;
  flags.out_dir = dir_.string();
  flags.cameras = {"top"};
  flags.image = "48x64";
  flags.storage = "jpeg";
  flags.jpeg_colour = "standard";
  flags.max_frame_age_us = 25'000;
  flags.frame_lead_us = 2'500;
  flags.flush_ticks = 7;
  const RecorderConfig config = MakeRecorderConfig(flags, "{}", "live");
  EXPECT_EQ(config.alignment.image_height_px, 48);
  EXPECT_EQ(config.alignment.image_width_px, 64);
  EXPECT_EQ(config.alignment.max_frame_age_us, 25'000);
  EXPECT_EQ(config.alignment.frame_lead_tolerance_us, 2'500);
  EXPECT_EQ(config.alignment.tick_period_us, aloha::kControlPeriodUs);
  EXPECT_EQ(config.storage, ImageStorage::kJpeg);
  EXPECT_EQ(config.jpeg_colour, JpegColour::kStandard);
  EXPECT_EQ(config.flush_interval_ticks, 7);
  EXPECT_EQ(config.source, "live");

  flags.image = "48by64";
  EXPECT_THROW(MakeRecorderConfig(flags, "{}", "live"), std::invalid_argument);
}

// Without --image, a recorder adding to a dataset takes the size of its episodes, so that a
// session is not refused for frames of the size the dataset already has.
TEST_F(RecorderFlagsTest, WithoutImageTheSizeOfTheEpisodesAlreadyThereIsUsed) {
  {
    Recorder recorder(Config());
    std::string error;
    ASSERT_TRUE(recorder.Start(Ticks(3), &error)) << error;
    Feed(&recorder, 0, 5);
  }
  RecorderFlags flags;
  flags.out_dir = dir_.string();
  flags.cameras = {"top", "front"};
  const RecorderConfig config = MakeRecorderConfig(flags, "{}", "live");
  EXPECT_EQ(config.alignment.image_height_px, kHeight);
  EXPECT_EQ(config.alignment.image_width_px, kWidth);
}

}  // namespace
}  // namespace msact::recorder
