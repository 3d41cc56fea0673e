#include <spdlog/spdlog.h>

#include "services/common/episode_files.h"
#include "services/common/image_size.h"
#include "services/common/robot_spec.h"
#include "services/recorder/app.h"

namespace msact::recorder {

RecorderConfig MakeRecorderConfig(const RecorderFlags& flags, const std::string& robot_config_json,
                                  const std::string& source) {
  RecorderConfig config;
  config.out_dir = flags.out_dir;
  config.alignment.camera_names = flags.cameras;
  if (!flags.image.empty()) {
    ParseImageSize(flags.image, &config.alignment.image_height_px,
                   &config.alignment.image_width_px);
  } else if (const auto size = DatasetImageSize(flags.out_dir)) {
    config.alignment.image_height_px = size->height_px;
    config.alignment.image_width_px = size->width_px;
  }
  spdlog::info("recording {}x{} frames", config.alignment.image_height_px,
               config.alignment.image_width_px);
  config.alignment.num_joints = aloha::kNumJoints;
  config.alignment.tick_period_us = aloha::kControlPeriodUs;
  config.alignment.max_frame_age_us = flags.max_frame_age_us;
  config.alignment.frame_lead_tolerance_us = flags.frame_lead_us;
  config.storage = flags.storage == "jpeg" ? ImageStorage::kJpeg : ImageStorage::kRaw;
  config.jpeg_quality = flags.jpeg_quality;
  config.jpeg_colour = flags.jpeg_colour == "aloha" ? JpegColour::kAloha : JpegColour::kStandard;
  config.flush_interval_ticks = flags.flush_ticks;
  config.sim = flags.sim;
  config.default_task = flags.task;
  config.robot_config_json = robot_config_json;
  config.source = source;
  return config;
}

}  // namespace msact::recorder
