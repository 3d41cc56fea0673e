#pragma once

#include <string>

#include <opencv2/videoio.hpp>

#include "services/camera/camera_source.h"
#include "services/camera/frame_timing.h"

namespace msact::camera {

/// An emulated camera that replays a video file (anything OpenCV's FFmpeg backend decodes, e.g.
/// MJPG in .avi) at the camera's configured frame rate — not the file's own rate — as BGR8.
/// With `loop` it starts over at the end; without, Read() returns kEndOfStream there.
///
/// Timing is the PatternSource's: frames are paced by FramePacer, capture_utime is the grid
/// slot's time (when the emulated camera "took" the frame), frame_index counts slots since the
/// first Open(), so during the first pass frame_index equals the frame's position in the file.
///
/// Open() throws CameraError when the file is missing, cannot be decoded, or its frames are not
/// the configured width x height (no silent rescaling). The clock is borrowed and must outlive
/// the source. Thread: see CameraSource.
class VideoFileSource final : public CameraSource {
 public:
  VideoFileSource(const CameraConfig& camera, Clock* clock);

  std::string Describe() const override { return "file:" + camera_.path; }
  void Open() override;
  ReadResult Read(CapturedFrame* frame) override;
  void Close() override { capture_.release(); }

 private:
  // Opens the file and checks its frame size. @throws CameraError.
  void OpenFile();

  CameraConfig camera_;
  Clock* clock_;
  FramePacer pacer_;
  cv::VideoCapture capture_;
  cv::Mat decoded_;
};

}  // namespace msact::camera
