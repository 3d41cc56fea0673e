#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace msact {
class EpisodeReader;
class ImageCodec;
}  // namespace msact

namespace msact::viewer {

/// A request the browser cannot answer, with the HTTP status that says why (400 malformed,
/// 404 no such episode or frame, 422 the file is damaged).
class BrowseError : public std::runtime_error {
 public:
  BrowseError(int http_status, const std::string& what)
      : std::runtime_error(what), http_status_(http_status) {}
  int http_status() const { return http_status_; }

 private:
  int http_status_;
};

/// Read-only access to one dataset directory of `episode_<N>.hdf5` files for the page's
/// dataset browser: the episode list with each file's quality report, one episode's joints and
/// dropped frames, and any frame as JPEG (stored JPEG in standard colours passed through, raw
/// frames and ALOHA-colour JPEG encoded).
/// Only files the directory listing names are opened, so a request cannot reach outside it.
///
/// Thread-safe: HDF5 is serial here, so calls take turns on one mutex. One episode stays open
/// between calls, since scrubbing asks for many frames of the same file.
class DatasetBrowser {
 public:
  explicit DatasetBrowser(std::string dir);
  ~DatasetBrowser();

  const std::string& dir() const { return dir_; }
  /// {"dir", "episodes": [{"name", "index", "partial", "ticks", "complete", "cameras",
  /// "image", "storage", "task", "sim", "quality": {...}, "error"}]}; a damaged file is listed
  /// with its error.
  nlohmann::json ListEpisodes() const;
  /// {"name", "ticks", "cameras", "joint_names", "t_s", "qpos", "action", "dropped": {camera:
  /// [tick, ...]}}. @throws BrowseError.
  nlohmann::json Episode(const std::string& name) const;
  /// Frame `tick` of `camera` as JPEG. @throws BrowseError.
  std::vector<uint8_t> FrameJpeg(const std::string& name, const std::string& camera,
                                 int64_t tick) const;

 private:
  EpisodeReader& Open(const std::string& name) const;

  std::string dir_;
  mutable std::mutex mutex_;
  mutable std::unique_ptr<EpisodeReader> open_;
  mutable std::string open_name_;
  mutable std::unique_ptr<ImageCodec> codec_;
};

}  // namespace msact::viewer
