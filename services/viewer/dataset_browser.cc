#include "services/viewer/dataset_browser.h"

#include <algorithm>
#include <filesystem>

#include <hdf5.h>
#include <nlohmann/json.hpp>

#include "services/common/episode_files.h"
#include "services/common/episode_io.h"
#include "services/common/image_codec.h"
#include "services/common/robot_spec.h"

namespace msact::viewer {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr int kBrowseJpegQuality = 85;

// HDF5's error stack is per thread and prints by default; requests arrive on the HTTP server's
// threads, and a damaged file is answered with its error, not printed.
void SilenceHdf5OnThisThread() {
  thread_local const bool silenced = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)silenced;
}

json Rows(const std::vector<float>& flat, int64_t ticks, int columns) {
  json rows = json::array();
  for (int64_t t = 0; t < ticks; ++t) {
    rows.push_back(
        std::vector<float>(flat.begin() + t * columns, flat.begin() + (t + 1) * columns));
  }
  return rows;
}

}  // namespace

DatasetBrowser::DatasetBrowser(std::string dir)
    : dir_(std::move(dir)), codec_(std::make_unique<ImageCodec>()) {}

DatasetBrowser::~DatasetBrowser() = default;

json DatasetBrowser::ListEpisodes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  SilenceHdf5OnThisThread();
  json episodes = json::array();
  for (const EpisodeFileEntry& entry : ListEpisodeFiles(dir_)) {
    json e = {{"name", fs::path(entry.path).filename().string()},
              {"index", entry.index},
              {"partial", entry.partial},
              {"error", ""}};
    if (entry.partial) {
      e["error"] = entry.being_written ? "being recorded now"
                                       : "unfinished: msact-recorder repair " + entry.path;
      episodes.push_back(std::move(e));
      continue;
    }
    try {
      const EpisodeReader reader(entry.path);
      const EpisodeLayout& layout = reader.layout();
      json quality = json::object();
      for (const auto& [name, value] : reader.metadata().numbers) {
        if (name.rfind("quality_", 0) == 0) quality[name.substr(8)] = value;
      }
      e.update({{"ticks", reader.num_ticks()},
                {"complete", reader.complete()},
                {"cameras", layout.camera_names},
                {"image",
                 std::to_string(layout.image_height) + "x" + std::to_string(layout.image_width)},
                {"storage", layout.storage == ImageStorage::kJpeg ? "jpeg" : "raw"},
                {"task", reader.metadata().task},
                {"sim", reader.metadata().sim},
                {"quality", std::move(quality)}});
    } catch (const std::exception& error) {
      e["error"] = error.what();
    }
    episodes.push_back(std::move(e));
  }
  return {{"dir", dir_}, {"episodes", std::move(episodes)}};
}

EpisodeReader& DatasetBrowser::Open(const std::string& name) const {
  if (open_ && open_name_ == name) return *open_;
  const std::vector<EpisodeFileEntry> entries = ListEpisodeFiles(dir_);
  const auto it = std::find_if(entries.begin(), entries.end(), [&](const EpisodeFileEntry& e) {
    return !e.partial && fs::path(e.path).filename().string() == name;
  });
  if (it == entries.end()) throw BrowseError(404, "no episode '" + name + "' in " + dir_);
  open_.reset();
  try {
    open_ = std::make_unique<EpisodeReader>(it->path);
  } catch (const std::exception& error) {
    throw BrowseError(422, error.what());
  }
  open_name_ = name;
  return *open_;
}

json DatasetBrowser::Episode(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  SilenceHdf5OnThisThread();
  EpisodeReader& reader = Open(name);
  const EpisodeLayout& layout = reader.layout();
  const int64_t ticks = reader.num_ticks();
  try {
    json dropped = json::object();
    for (const std::string& camera : layout.camera_names) {
      std::vector<int64_t> ticks_dropped;
      const std::vector<uint8_t> flags = reader.ReadFrameDropped(camera);
      for (size_t t = 0; t < flags.size(); ++t) {
        if (flags[t] != 0) ticks_dropped.push_back(static_cast<int64_t>(t));
      }
      dropped[camera] = ticks_dropped;
    }
    std::vector<double> t_s;
    const std::vector<int64_t> utime = reader.ReadTickUtime();
    for (int64_t t = 0; t < ticks; ++t) {
      // ACT's own files have no clock: 50 Hz by definition.
      t_s.push_back(utime.empty() ? static_cast<double>(t) * aloha::kControlPeriodUs / 1e6
                                  : static_cast<double>(utime[t] - utime[0]) / 1e6);
    }
    std::vector<std::string> joint_names(aloha::JointNames().begin(), aloha::JointNames().end());
    if (static_cast<int>(joint_names.size()) != layout.num_joints) {
      joint_names.clear();
      for (int j = 0; j < layout.num_joints; ++j)
        joint_names.push_back("joint_" + std::to_string(j));
    }
    return {{"name", name},
            {"ticks", ticks},
            {"cameras", layout.camera_names},
            {"image_width", layout.image_width},
            {"image_height", layout.image_height},
            {"joint_names", joint_names},
            {"t_s", t_s},
            {"qpos", Rows(reader.ReadJointArray("qpos"), ticks, layout.num_joints)},
            {"action", Rows(reader.ReadJointArray("action"), ticks, layout.num_joints)},
            {"dropped", std::move(dropped)}};
  } catch (const std::exception& error) {
    throw BrowseError(422, name + ": " + error.what());
  }
}

std::vector<uint8_t> DatasetBrowser::FrameJpeg(const std::string& name, const std::string& camera,
                                               int64_t tick) const {
  std::lock_guard<std::mutex> lock(mutex_);
  SilenceHdf5OnThisThread();
  EpisodeReader& reader = Open(name);
  const EpisodeLayout& layout = reader.layout();
  if (std::find(layout.camera_names.begin(), layout.camera_names.end(), camera) ==
      layout.camera_names.end()) {
    throw BrowseError(404, name + " has no camera '" + camera + "'");
  }
  if (tick < 0 || tick >= reader.num_ticks()) {
    throw BrowseError(404, name + " has no tick " + std::to_string(tick));
  }
  try {
    // ALOHA's colours would show red and blue swapped in the browser: those are re-encoded.
    return reader.ReadFrameAsStandardJpeg(camera, tick, kBrowseJpegQuality, codec_.get());
  } catch (const std::exception& error) {
    throw BrowseError(422,
                      name + " " + camera + " tick " + std::to_string(tick) + ": " + error.what());
  }
}

}  // namespace msact::viewer
