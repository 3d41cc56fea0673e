#include "services/recorder/recorder_service.h"

#include <spdlog/spdlog.h>

#include "services/common/channels.h"
#include "services/common/robot_spec.h"

namespace msact::recorder {

RecorderService::RecorderService(LcmNode* node, Recorder* recorder)
    : node_(node), recorder_(recorder) {
  node_->Subscribe<arm_state_t>(
      kStateChannel,
      [this](const arm_state_t& msg, const ReceiveInfo& info) {
        recorder_->OnState(msg, info.recv_utime, info.seq_gap);
      },
      kInputQueueCapacity);
  node_->Subscribe<arm_command_t>(
      kCommandChannel,
      [this](const arm_command_t& msg, const ReceiveInfo& info) {
        recorder_->OnCommand(msg, info.recv_utime);
      },
      kInputQueueCapacity);
  node_->Subscribe<arm_state_t>(
      kLeaderStateChannel,
      [this](const arm_state_t& msg, const ReceiveInfo&) { recorder_->OnLeaderState(msg); },
      kInputQueueCapacity);
  const auto& cameras = recorder_->assembler().config().camera_names;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const int index = static_cast<int>(c);
    node_->Subscribe<image_t>(
        CameraChannel(cameras[c]),
        [this, index](const image_t& msg, const ReceiveInfo& info) {
          recorder_->OnFrame(index, msg, info.recv_utime);
        },
        kInputQueueCapacity);
  }
  node_->Subscribe<recorder_control_t>(kRecorderControlChannel,
                                       [this](const recorder_control_t& msg, const ReceiveInfo&) {
                                         std::string error;
                                         if (!ApplyControl(msg, recorder_, &error)) {
                                           spdlog::warn("RECORDER_CONTROL refused: {}", error);
                                           node_->CountError();
                                         }
                                       });
  UpdateHeartbeat();
}

void RecorderService::Poll(int timeout_ms) {
  node_->HandleFor(timeout_ms);
  const recorder_status_t status = recorder_->Status();
  const bool changed = status.state != last_status_.state ||
                       status.episode_index != last_status_.episode_index ||
                       status.path != last_status_.path;
  if (changed || node_->clock().NowUtime() >= next_status_utime_) PublishStatus();
}

void RecorderService::PublishStatus() {
  recorder_status_t status = recorder_->Status();
  status.utime = node_->clock().NowUtime();
  node_->Publish(kRecorderStatusChannel, &status);
  last_status_ = status;
  next_status_utime_ = status.utime + kStatusPeriodUs;
  UpdateHeartbeat();
}

void RecorderService::UpdateHeartbeat() {
  const std::string pending = recorder_->PendingReason();
  if (recorder_->state() == Recorder::State::kError) {
    node_->SetState(service_heartbeat_t::STATE_ERROR, recorder_->last_error());
  } else if (!pending.empty()) {
    node_->SetState(service_heartbeat_t::STATE_DEGRADED, pending);
  } else {
    node_->SetState(service_heartbeat_t::STATE_RUNNING);
  }
  const recorder_status_t status = recorder_->Status();
  node_->SetMetric("episode_index", status.episode_index);
  node_->SetMetric("episode_ticks", static_cast<double>(status.ticks));
  node_->SetMetric("episode_dropped_ticks", static_cast<double>(status.dropped_ticks));
  node_->SetMetric("rejected_messages", static_cast<double>(recorder_->rejected_messages()));
}

}  // namespace msact::recorder
