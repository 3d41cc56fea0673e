#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "services/common/channels.h"
#include "services/common/robot_spec.h"

namespace msact::camera {

/// Thrown for a camera configuration that cannot work (unknown or duplicate camera name, a value
/// out of range, an unparsable file). The message names the camera, or the file and field, at
/// fault. Raised before any device is opened.
class CameraConfigError : public ConfigError {
 public:
  using ConfigError::ConfigError;
};

/// Where a camera's frames come from. `main` picks the CameraSource implementation from this.
enum class SourceKind {
  kV4l2,       ///< a V4L2 device through OpenCV (/dev/videoN or /dev/v4l/by-id/...)
  kVideoFile,  ///< a video file, replayed at the camera's frame rate
  kPattern,    ///< synthetic test pattern: moving shapes, the frame counter burned in
};

/// What goes on the wire.
enum class OutputEncoding {
  kJpeg,  ///< MJPEG device frames as they came; other frames TurboJPEG-encoded at jpeg_quality
  kRgb8,  ///< raw packed RGB8 (≈ 0.9 MB per 480x640 frame: for a single host with big buffers)
};

/// One camera of the rig. Plain data; ValidateConfig() says whether it can work.
struct CameraConfig {
  std::string name;  ///< one of aloha::CameraNames(); publishes on CameraChannel(name)
  SourceKind source = SourceKind::kPattern;
  std::string path;  ///< kV4l2: device path; kVideoFile: file path; kPattern: unused
  int width_px = 640;
  int height_px = 480;
  double frame_rate_hz = aloha::kControlRateHz;  ///< rate asked of the device / of the replay
  bool request_mjpeg = true;  ///< kV4l2: ask for MJPG; the device's own format if it lacks it
  bool loop = true;           ///< kVideoFile: start over at the end (false: the camera ends)
};

/// The whole service: the camera set, the publish rate and encoding, and the health timings.
struct CameraServiceConfig {
  std::vector<CameraConfig> cameras;
  double rate_hz = aloha::kControlRateHz;  ///< publish loop rate
  OutputEncoding encoding = OutputEncoding::kJpeg;
  int jpeg_quality = 90;                    ///< 1..100, for frames the service encodes
  int64_t stall_timeout_us = 500'000;       ///< no frame for this long: the camera is stalled
  int64_t reopen_min_delay_us = 250'000;    ///< first re-open attempt after a failure
  int64_t reopen_max_delay_us = 4'000'000;  ///< the re-open delay doubles up to this
  int64_t startup_timeout_us = 3'000'000;   ///< every camera must deliver a frame within this
};

/// Reads a JSON camera file (see config/camera/*.json). Top-level keys: rate_hz, encoding
/// ("jpeg" | "rgb8"), jpeg_quality, stall_timeout_ms, reopen_min_delay_ms, reopen_max_delay_ms,
/// startup_timeout_ms, and `cameras`: an array of {name, source ("v4l2" | "file" | "pattern"),
/// path, width_px, height_px, frame_rate_hz, request_mjpeg, loop}. A camera's frame_rate_hz
/// defaults to the file's rate_hz. Unknown keys are errors (a typo never passes silently).
/// Does not validate semantics: call ValidateConfig().
/// @throws CameraConfigError naming the file and the field or camera at fault.
CameraServiceConfig LoadCameraConfigFile(const std::string& path);
/// As LoadCameraConfigFile; `origin` names the text in error messages.
CameraServiceConfig CameraConfigFromJson(const std::string& json_text, const std::string& origin);

/// Parses a command-line camera: "NAME=pattern", "NAME=v4l2:PATH", "NAME=/dev/...", or
/// "NAME=file:PATH". Mode fields keep their defaults. @throws CameraConfigError.
CameraConfig ParseCameraSpec(const std::string& spec);

/// Checks everything that can be checked without touching a device: at least one camera, names
/// known and unique, paths present and not shared, modes and rates in range, timings positive.
/// @throws CameraConfigError naming the camera (or the field) at fault.
void ValidateConfig(const CameraServiceConfig& config);

std::string ToString(OutputEncoding encoding);
/// "jpeg" | "rgb8". @throws CameraConfigError.
OutputEncoding ParseEncoding(const std::string& text);

}  // namespace msact::camera
