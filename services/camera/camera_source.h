#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "services/camera/camera_config.h"
#include "services/common/clock.h"
#include "services/common/image.h"

namespace cv {
class Mat;
}

namespace msact::camera {

/// Thrown when a camera cannot be opened, does not offer the configured mode, or delivers no
/// frame at start-up. The message starts with the camera's name.
class CameraError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One frame as a source delivers it.
struct CapturedFrame {
  int64_t capture_utime = 0;     ///< [us since epoch] when the frame was taken (see the source)
  int64_t frame_index = 0;       ///< [frames] the device's counter; gaps = frames the device lost
  bool device_timestamp = true;  ///< false: capture_utime is a host-side estimate
  PixelFormat format = PixelFormat::kBgr8;  ///< kBgr8 (packed rows) or kJpeg (one JPEG image)
  int width_px = 0;
  int height_px = 0;
  std::vector<uint8_t> data;  ///< kBgr8: height x width x 3 bytes; kJpeg: the JPEG bytes
};

/// How a Read() ended. Errors in the capture loop are values, not exceptions.
enum class ReadStatus {
  kFrame,        ///< `frame` holds a new frame
  kTimeout,      ///< no frame within the source's read timeout; not an error by itself
  kDeviceError,  ///< the device failed (unplugged, I/O error): Close() and re-open later
  kEndOfStream,  ///< a finite source (a video file without loop) has no more frames
};

struct ReadResult {
  ReadStatus status = ReadStatus::kFrame;
  std::string detail;  ///< why, for anything but kFrame
};

/// One camera device: the narrow hardware interface of the camera service. Implementations:
/// V4l2Source (a real camera), VideoFileSource and PatternSource (emulated cameras), and the
/// tests' scripted sources; the capture loop cannot tell them apart.
///
/// Lifecycle: constructed closed; Open() starts streaming; Read() blocks for the next frame;
/// Close() stops. Open() may be called again after Close() (re-open after an unplug). Frame
/// indices continue across a re-open, so the frames a device missed while closed show as gaps.
///
/// Threading: one thread at a time (the camera's capture thread once the service runs).
/// A source owns its device; copying is disabled.
class CameraSource {
 public:
  CameraSource() = default;
  CameraSource(const CameraSource&) = delete;
  CameraSource& operator=(const CameraSource&) = delete;
  virtual ~CameraSource() = default;

  /// What the source reads, e.g. "v4l2:/dev/video0", for messages.
  virtual std::string Describe() const = 0;
  /// Opens and configures the device and starts streaming.
  /// @throws CameraError (naming the camera) when the device is missing, busy, not a camera, or
  /// lacks the configured mode.
  virtual void Open() = 0;
  /// Blocks until the next frame (at most about a second for real devices) and fills `frame`,
  /// reusing its buffer. Never throws.
  virtual ReadResult Read(CapturedFrame* frame) = 0;
  /// Stops streaming and releases the device. Idempotent.
  virtual void Close() = 0;
};

/// The source `camera.source` names, constructed closed. `clock` is borrowed and must outlive
/// the source (the synthetic sources pace themselves on it; V4L2 converts timestamps with it).
std::unique_ptr<CameraSource> MakeCameraSource(const CameraConfig& camera, Clock* clock);

/// Copies an OpenCV BGR image (CV_8UC3, any row stride) into `frame` as packed kBgr8, reusing
/// its buffer; the sources that decode through OpenCV share it. Returns false (and leaves
/// `frame` untouched) for any other Mat type.
bool CopyBgrMat(const cv::Mat& bgr, CapturedFrame* frame);

}  // namespace msact::camera
