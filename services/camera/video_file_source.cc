#include "services/camera/video_file_source.h"

#include <filesystem>

namespace msact::camera {

VideoFileSource::VideoFileSource(const CameraConfig& camera, Clock* clock)
    : camera_(camera), clock_(clock), pacer_(camera.frame_rate_hz, clock) {}

void VideoFileSource::OpenFile() {
  std::error_code error;
  if (!std::filesystem::is_regular_file(camera_.path, error)) {
    throw CameraError(camera_.name + ": video file " + camera_.path + " does not exist");
  }
  if (!capture_.open(camera_.path, cv::CAP_ANY) || !capture_.isOpened()) {
    throw CameraError(camera_.name + ": cannot decode video file " + camera_.path);
  }
  const int width = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH));
  const int height = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (width != camera_.width_px || height != camera_.height_px) {
    capture_.release();
    throw CameraError(camera_.name + ": video file " + camera_.path + " is " +
                      std::to_string(width) + "x" + std::to_string(height) + " px, configured " +
                      std::to_string(camera_.width_px) + "x" + std::to_string(camera_.height_px));
  }
}

void VideoFileSource::Open() {
  OpenFile();
  pacer_.Restart();
}

ReadResult VideoFileSource::Read(CapturedFrame* frame) {
  if (!capture_.isOpened()) return {ReadStatus::kDeviceError, "not open"};
  const int64_t frame_ns = pacer_.WaitNextFrameNs();
  if (!capture_.read(decoded_)) {
    if (!camera_.loop) return {ReadStatus::kEndOfStream, "end of video file " + camera_.path};
    try {
      OpenFile();  // from the start again; seeking is unreliable across containers
    } catch (const CameraError& error) {
      return {ReadStatus::kDeviceError, error.what()};
    }
    if (!capture_.read(decoded_)) {
      return {ReadStatus::kDeviceError, "video file " + camera_.path + " has no frames"};
    }
  }
  if (decoded_.type() != CV_8UC3 || decoded_.cols != camera_.width_px ||
      decoded_.rows != camera_.height_px) {
    return {ReadStatus::kDeviceError, "video file " + camera_.path + " changed frame format"};
  }
  frame->frame_index = pacer_.frame_index();
  frame->capture_utime = MonotonicToUtime(frame_ns, *clock_);
  frame->device_timestamp = true;
  CopyBgrMat(decoded_, frame);
  return {};
}

}  // namespace msact::camera
