#include "services/camera/camera_config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "services/camera/test_pattern.h"
#include "services/common/message_validation.h"

namespace msact::camera {
namespace {

using nlohmann::json;

constexpr int kMinSidePx = 16;
constexpr double kMaxRateHz = 240;

// Reads `key` of `node` into `*value` when present; throws naming `where` when it has the wrong
// type.
template <typename T>
void Get(const json& node, const char* key, const std::string& where, T* value) {
  const auto it = node.find(key);
  if (it == node.end()) return;
  try {
    *value = it->get<T>();
  } catch (const json::exception&) {
    throw CameraConfigError(where + ": '" + key + "' has the wrong type");
  }
}

// Milliseconds in the file, microseconds in the struct.
void GetMs(const json& node, const char* key, const std::string& where, int64_t* value_us) {
  double ms = static_cast<double>(*value_us) / 1000.0;
  Get(node, key, where, &ms);
  if (!std::isfinite(ms)) throw CameraConfigError(where + ": '" + key + "' is not finite");
  *value_us = static_cast<int64_t>(std::llround(ms * 1000.0));
}

void RejectUnknownKeys(const json& node, const std::set<std::string>& known,
                       const std::string& where) {
  for (const auto& item : node.items()) {
    if (known.count(item.key()) == 0) {
      throw CameraConfigError(where + ": unknown key '" + item.key() + "'");
    }
  }
}

SourceKind ParseSourceKind(const std::string& text, const std::string& where) {
  if (text == "v4l2") return SourceKind::kV4l2;
  if (text == "file") return SourceKind::kVideoFile;
  if (text == "pattern") return SourceKind::kPattern;
  throw CameraConfigError(where + ": source '" + text + "' is not v4l2, file or pattern");
}

std::string KnownCameraNames() {
  std::string names;
  for (const std::string& name : aloha::CameraNames()) {
    names += (names.empty() ? "" : ", ") + name;
  }
  return names;
}

CameraConfig CameraFromJson(const json& node, const std::string& where, double rate_hz) {
  if (!node.is_object()) throw CameraConfigError(where + ": a camera must be an object");
  CameraConfig camera;
  camera.frame_rate_hz = rate_hz;
  Get(node, "name", where, &camera.name);
  const std::string named = camera.name.empty() ? where : where + " (camera " + camera.name + ")";
  RejectUnknownKeys(
      node,
      {"name", "source", "path", "width_px", "height_px", "frame_rate_hz", "request_mjpeg", "loop"},
      named);
  std::string source = "pattern";
  Get(node, "source", named, &source);
  camera.source = ParseSourceKind(source, named);
  Get(node, "path", named, &camera.path);
  Get(node, "width_px", named, &camera.width_px);
  Get(node, "height_px", named, &camera.height_px);
  Get(node, "frame_rate_hz", named, &camera.frame_rate_hz);
  Get(node, "request_mjpeg", named, &camera.request_mjpeg);
  Get(node, "loop", named, &camera.loop);
  return camera;
}

}  // namespace

CameraServiceConfig LoadCameraConfigFile(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw CameraConfigError("cannot read camera configuration '" + path + "'");
  std::stringstream text;
  text << file.rdbuf();
  return CameraConfigFromJson(text.str(), path);
}

CameraServiceConfig CameraConfigFromJson(const std::string& json_text, const std::string& origin) {
  json root;
  try {
    root = json::parse(json_text);
  } catch (const json::parse_error& error) {
    throw CameraConfigError(origin + ": not valid JSON: " + error.what());
  }
  if (!root.is_object()) throw CameraConfigError(origin + ": the top level must be an object");
  RejectUnknownKeys(root,
                    {"rate_hz", "encoding", "jpeg_quality", "stall_timeout_ms",
                     "reopen_min_delay_ms", "reopen_max_delay_ms", "startup_timeout_ms", "cameras"},
                    origin);
  CameraServiceConfig config;
  Get(root, "rate_hz", origin, &config.rate_hz);
  std::string encoding = ToString(config.encoding);
  Get(root, "encoding", origin, &encoding);
  config.encoding = ParseEncoding(encoding);
  Get(root, "jpeg_quality", origin, &config.jpeg_quality);
  GetMs(root, "stall_timeout_ms", origin, &config.stall_timeout_us);
  GetMs(root, "reopen_min_delay_ms", origin, &config.reopen_min_delay_us);
  GetMs(root, "reopen_max_delay_ms", origin, &config.reopen_max_delay_us);
  GetMs(root, "startup_timeout_ms", origin, &config.startup_timeout_us);
  const auto cameras = root.find("cameras");
  if (cameras == root.end() || !cameras->is_array()) {
    throw CameraConfigError(origin + ": 'cameras' must be an array of cameras");
  }
  for (size_t i = 0; i < cameras->size(); ++i) {
    config.cameras.push_back(CameraFromJson(
        (*cameras)[i], origin + ": cameras[" + std::to_string(i) + "]", config.rate_hz));
  }
  return config;
}

CameraConfig ParseCameraSpec(const std::string& spec) {
  const size_t equals = spec.find('=');
  if (equals == std::string::npos || equals == 0 || equals + 1 == spec.size()) {
    throw CameraConfigError("camera '" + spec +
                            "' is not NAME=pattern, NAME=v4l2:PATH, NAME=/dev/... or "
                            "NAME=file:PATH");
  }
  CameraConfig camera;
  camera.name = spec.substr(0, equals);
  const std::string source = spec.substr(equals + 1);
  const std::string where = "camera " + camera.name;
  const auto starts_with = [&source](const std::string& prefix) {
    return source.compare(0, prefix.size(), prefix) == 0;
  };
  if (source == "pattern") {
    camera.source = SourceKind::kPattern;
  } else if (starts_with("v4l2:")) {
    camera.source = SourceKind::kV4l2;
    camera.path = source.substr(5);
  } else if (starts_with("/dev/")) {
    camera.source = SourceKind::kV4l2;
    camera.path = source;
  } else if (starts_with("file:")) {
    camera.source = SourceKind::kVideoFile;
    camera.path = source.substr(5);
  } else {
    throw CameraConfigError(where + ": source '" + source +
                            "' is not pattern, v4l2:PATH, /dev/... or file:PATH");
  }
  return camera;
}

void ValidateConfig(const CameraServiceConfig& config) {
  if (config.cameras.empty()) throw CameraConfigError("no cameras configured");
  if (config.cameras.size() > static_cast<size_t>(MessageLimits::kMaxCameras)) {
    throw CameraConfigError("too many cameras");
  }
  if (!(config.rate_hz > 0 && config.rate_hz <= kMaxRateHz)) {
    throw CameraConfigError("rate_hz must lie in (0, 240]");
  }
  if (config.jpeg_quality < 1 || config.jpeg_quality > 100) {
    throw CameraConfigError("jpeg_quality must lie in 1..100");
  }
  if (config.stall_timeout_us <= 0 || config.reopen_min_delay_us <= 0 ||
      config.reopen_max_delay_us < config.reopen_min_delay_us || config.startup_timeout_us <= 0) {
    throw CameraConfigError(
        "stall_timeout, startup_timeout and reopen delays must be positive, "
        "reopen_max_delay >= reopen_min_delay");
  }
  const auto& known = aloha::CameraNames();
  std::set<std::string> names;
  std::set<std::string> paths;
  for (const CameraConfig& camera : config.cameras) {
    const std::string where = "camera '" + camera.name + "'";
    if (std::find(known.begin(), known.end(), camera.name) == known.end()) {
      throw CameraConfigError(where + " is not a camera of the rig (" + KnownCameraNames() + ")");
    }
    if (!names.insert(camera.name).second) {
      throw CameraConfigError(where + " is configured twice");
    }
    if (camera.source != SourceKind::kPattern) {
      if (camera.path.empty()) throw CameraConfigError(where + ": no path given");
      if (!paths.insert(camera.path).second) {
        throw CameraConfigError(where + ": " + camera.path + " is used by another camera too");
      }
    }
    const int min_width = camera.source == SourceKind::kPattern ? kMinPatternWidthPx : kMinSidePx;
    const int min_height = camera.source == SourceKind::kPattern ? kMinPatternHeightPx : kMinSidePx;
    if (camera.width_px < min_width || camera.height_px < min_height ||
        camera.width_px > MessageLimits::kMaxImageSidePx ||
        camera.height_px > MessageLimits::kMaxImageSidePx) {
      throw CameraConfigError(where + ": " + std::to_string(camera.width_px) + "x" +
                              std::to_string(camera.height_px) + " px is not supported (at least " +
                              std::to_string(min_width) + "x" + std::to_string(min_height) + ")");
    }
    if (!(camera.frame_rate_hz > 0 && camera.frame_rate_hz <= kMaxRateHz)) {
      throw CameraConfigError(where + ": frame_rate_hz must lie in (0, 240]");
    }
  }
}

std::string ToString(OutputEncoding encoding) {
  return encoding == OutputEncoding::kJpeg ? "jpeg" : "rgb8";
}

OutputEncoding ParseEncoding(const std::string& text) {
  if (text == "jpeg") return OutputEncoding::kJpeg;
  if (text == "rgb8") return OutputEncoding::kRgb8;
  throw CameraConfigError("encoding '" + text + "' is not jpeg or rgb8");
}

}  // namespace msact::camera
