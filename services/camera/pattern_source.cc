#include "services/camera/pattern_source.h"

#include "services/camera/test_pattern.h"

namespace msact::camera {

PatternSource::PatternSource(const CameraConfig& camera, Clock* clock)
    : camera_(camera), clock_(clock), pacer_(camera.frame_rate_hz, clock) {}

void PatternSource::Open() {
  if (camera_.width_px < kMinPatternWidthPx || camera_.height_px < kMinPatternHeightPx) {
    throw CameraError(camera_.name + ": the test pattern needs at least 128x96 px");
  }
  pacer_.Restart();
  open_ = true;
}

ReadResult PatternSource::Read(CapturedFrame* frame) {
  if (!open_) return {ReadStatus::kDeviceError, "not open"};
  const int64_t frame_ns = pacer_.WaitNextFrameNs();
  frame->frame_index = pacer_.frame_index();
  frame->capture_utime = MonotonicToUtime(frame_ns, *clock_);
  frame->device_timestamp = true;
  RenderTestPattern(frame->frame_index, camera_.name, camera_.width_px, camera_.height_px, &image_);
  frame->format = PixelFormat::kBgr8;
  frame->width_px = image_.width;
  frame->height_px = image_.height;
  frame->data.assign(image_.data.begin(), image_.data.end());
  return {};
}

}  // namespace msact::camera
