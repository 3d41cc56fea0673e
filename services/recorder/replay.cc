#include "services/recorder/replay.h"

#include "services/common/channels.h"
#include "services/common/episode_io.h"
#include "services/common/image_codec.h"
#include "services/common/robot_spec.h"
#include "services/recorder/recorder_service.h"

namespace msact::recorder {

struct EpisodeReplayer::Impl {
  ReplayConfig config;
  LcmNode* node;
  Clock* clock;
  EpisodeReader reader;

  Impl(const ReplayConfig& c, LcmNode* n, Clock* k)
      : config(c), node(n), clock(k), reader(c.episode_path) {}
};

EpisodeReplayer::EpisodeReplayer(const ReplayConfig& config, LcmNode* node, Clock* clock)
    : impl_(std::make_unique<Impl>(config, node, clock)) {}

EpisodeReplayer::~EpisodeReplayer() = default;

int64_t EpisodeReplayer::num_ticks() const { return impl_->reader.num_ticks(); }

int64_t EpisodeReplayer::Run(const StopPredicate& should_stop) {
  const ReplayConfig& config = impl_->config;
  const EpisodeReader& reader = impl_->reader;
  LcmNode& node = *impl_->node;
  Clock& clock = *impl_->clock;
  const EpisodeLayout& layout = reader.layout();
  const int64_t ticks = reader.num_ticks();
  const size_t joints = layout.num_joints;
  const std::vector<float> qpos = reader.ReadJointArray("qpos");
  const std::vector<float> qvel = reader.ReadJointArray("qvel");
  const std::vector<float> effort = reader.ReadJointArray("effort");
  const std::vector<float> action = reader.ReadJointArray("action");
  std::vector<int64_t> utime = reader.ReadTickUtime();
  if (utime.empty()) {
    for (int64_t t = 0; t < ticks; ++t) utime.push_back(t * aloha::kControlPeriodUs);
  }
  std::vector<std::vector<int64_t>> image_utime;
  for (const auto& camera : layout.camera_names)
    image_utime.push_back(reader.ReadImageUtime(camera));

  const double speed = config.speed > 0 ? config.speed : 0;
  const int64_t start_ns = clock.MonotonicNs();
  const int64_t start_utime = clock.NowUtime();
  const int64_t origin = ticks > 0 ? utime[0] : 0;
  // Recorded time -> replay time.
  auto shifted = [&](int64_t recorded) {
    const double offset = speed > 0 ? (recorded - origin) / speed : 0;
    return start_utime + static_cast<int64_t>(offset);
  };
  const bool jpeg_out = layout.storage == ImageStorage::kJpeg && !config.decode_jpeg;
  // Cameras send JPEG in standard colours: stored ALOHA colours are re-encoded (see JpegColour).
  constexpr int kReencodeQuality = 90;
  ImageCodec codec;
  const std::array<std::string, aloha::kNumJoints>& names = aloha::JointNames();
  Image frame;
  int64_t published = 0;
  for (int64_t t = 0; t < ticks && !StopRequested(should_stop); ++t) {
    if (speed > 0) {
      clock.SleepUntilNs(start_ns + static_cast<int64_t>((utime[t] - origin) * 1000 / speed));
    }
    const int64_t state_utime = speed > 0 ? shifted(utime[t]) : clock.NowUtime();
    for (size_t c = 0; c < layout.camera_names.size(); ++c) {
      const std::string& camera = layout.camera_names[c];
      image_t image;
      const bool has_utime = !image_utime[c].empty() && speed > 0;
      image.utime = has_utime ? shifted(image_utime[c][t]) : state_utime;
      image.camera_name = camera;
      image.frame_index = t;
      if (jpeg_out) {
        image.data = reader.ReadFrameAsStandardJpeg(camera, t, kReencodeQuality, &codec);
        image.pixel_format = image_t::PIXEL_FORMAT_JPEG;
        image.row_stride = 0;
      } else {
        reader.ReadFrame(camera, t, &frame);
        image.data = std::move(frame.data);
        image.pixel_format = image_t::PIXEL_FORMAT_RGB8;
        image.row_stride = layout.image_width * 3;
      }
      image.width = layout.image_width;
      image.height = layout.image_height;
      image.size = static_cast<int32_t>(image.data.size());
      node.Publish(CameraChannel(camera), &image);
    }
    arm_state_t state;
    state.utime = state_utime;
    state.num_joints = static_cast<int32_t>(joints);
    for (size_t j = 0; j < joints; ++j) {
      state.joint_names.push_back(j < names.size() ? names[j] : "joint_" + std::to_string(j));
      state.position.push_back(qpos[t * joints + j]);
      state.velocity.push_back(qvel[t * joints + j]);
      state.effort.push_back(effort[t * joints + j]);
    }
    state.status = arm_state_t::STATUS_OK;
    node.Publish(kStateChannel, &state);
    if (config.publish_commands) {
      arm_command_t command;
      command.utime = state_utime;
      command.source = config.command_source;
      command.observation_utime = state.utime;
      command.observation_seq = state.seq;
      command.num_joints = state.num_joints;
      command.position.assign(action.begin() + t * joints, action.begin() + (t + 1) * joints);
      command.auth_size = 0;
      node.Publish(kCommandChannel, &command);
    }
    node.HandleFor(0);  // heartbeat when due
    ++published;
  }
  return published;
}

}  // namespace msact::recorder
