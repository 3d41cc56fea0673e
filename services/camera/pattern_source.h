#pragma once

#include <string>

#include "services/camera/camera_source.h"
#include "services/camera/frame_timing.h"

namespace msact::camera {

/// An emulated camera that renders the test pattern (RenderTestPattern) at the configured frame
/// rate and size, as BGR8. For tests, demos and benchmarks on a machine without cameras.
///
/// Frames are paced by FramePacer (half a period after each grid slot of the monotonic
/// clock), and capture_utime is the slot's time (converted with MonotonicToUtime), so capture
/// times are exactly one frame period apart. frame_index counts grid slots since
/// the first Open(), so a re-open after a pause shows the missed slots as a gap. The burned-in
/// counter equals frame_index (low 32 bits).
///
/// The clock is borrowed and must outlive the source. Thread: see CameraSource.
class PatternSource final : public CameraSource {
 public:
  PatternSource(const CameraConfig& camera, Clock* clock);

  std::string Describe() const override { return "pattern"; }
  void Open() override;
  ReadResult Read(CapturedFrame* frame) override;
  void Close() override { open_ = false; }

 private:
  CameraConfig camera_;
  Clock* clock_;
  FramePacer pacer_;
  Image image_;
  bool open_ = false;
};

}  // namespace msact::camera
