#include "tests/camera/scripted_source.h"

#include "services/camera/test_pattern.h"
#include "services/common/image_codec.h"

namespace msact::camera::testing {
namespace {

constexpr int kDistinctJpegs = 8;
constexpr int64_t kStallWaitNs = 20'000'000;

}  // namespace

ScriptedSource::ScriptedSource(const CameraConfig& camera, bool jpeg, ScriptControl* control,
                               Clock* clock)
    : camera_(camera),
      jpeg_(jpeg),
      control_(control),
      clock_(clock),
      pacer_(camera.frame_rate_hz, clock) {
  if (!jpeg_) return;
  ImageCodec codec;
  Image image;
  for (int i = 0; i < kDistinctJpegs; ++i) {
    RenderTestPattern(i, camera.name, camera.width_px, camera.height_px, &image);
    jpegs_.push_back(codec.EncodeJpeg(ImageView::Of(image), 80));
  }
}

void ScriptedSource::Open() {
  if (control_->mode == ScriptMode::kUnplugged) {
    ++control_->failed_opens;
    throw CameraError(camera_.name + ": scripted device is unplugged");
  }
  ++control_->opens;
  pacer_.Restart();
}

ReadResult ScriptedSource::Read(CapturedFrame* frame) {
  switch (control_->mode.load()) {
    case ScriptMode::kStall:
      clock_->SleepUntilNs(clock_->MonotonicNs() + kStallWaitNs);
      return {ReadStatus::kTimeout, "scripted stall"};
    case ScriptMode::kUnplugged:
      return {ReadStatus::kDeviceError, "scripted unplug"};
    case ScriptMode::kEnd:
      return {ReadStatus::kEndOfStream, "scripted end"};
    case ScriptMode::kDeliver:
    case ScriptMode::kGarbage:
      break;
  }
  const int64_t frame_ns = pacer_.WaitNextFrameNs();
  frame->frame_index = next_index_++;
  frame->capture_utime = MonotonicToUtime(frame_ns, *clock_);
  frame->device_timestamp = true;
  frame->width_px = camera_.width_px;
  frame->height_px = camera_.height_px;
  if (jpeg_) {
    frame->format = PixelFormat::kJpeg;
    frame->data = jpegs_[frame->frame_index % kDistinctJpegs];
    std::lock_guard<std::mutex> lock(control_->mutex);
    control_->delivered[frame->frame_index] = frame->data;
  } else {
    Image image;
    RenderTestPattern(frame->frame_index, camera_.name, camera_.width_px, camera_.height_px,
                      &image);
    frame->format = PixelFormat::kBgr8;
    frame->data = std::move(image.data);
  }
  if (control_->mode == ScriptMode::kGarbage) frame->data.resize(frame->data.size() / 2);
  ++control_->frames;
  return {};
}

}  // namespace msact::camera::testing
