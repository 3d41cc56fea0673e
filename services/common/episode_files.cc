#include "services/common/episode_files.h"

#include <hdf5.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <filesystem>
#include <regex>

#include "services/common/episode_hdf5.h"
#include "services/common/episode_io.h"
#include "services/common/episode_write_lock.h"
#include "services/common/hdf5_handle.h"

namespace msact {

namespace fs = std::filesystem;

std::string EpisodePath(const std::string& dir, int64_t index) {
  return (fs::path(dir) / ("episode_" + std::to_string(index) + ".hdf5")).string();
}

std::vector<EpisodeFileEntry> ListEpisodeFiles(const std::string& dir) {
  // Any number of digits: a file named beyond the recorder's range must still be seen (by
  // verify, info, and the check that never overwrites).
  static const std::regex kPattern(R"(episode_(\d{1,18})\.hdf5(\.partial)?)");
  std::vector<EpisodeFileEntry> entries;
  std::error_code error;
  if (!fs::is_directory(dir, error)) return entries;
  for (const auto& item : fs::directory_iterator(dir, error)) {
    std::smatch match;
    const std::string name = item.path().filename().string();
    if (!std::regex_match(name, match, kPattern)) continue;
    const bool partial = match[2].matched;
    entries.push_back({std::stoll(match[1].str()), item.path().string(), partial,
                       partial && EpisodeWriteLock::IsHeld(item.path().string())});
  }
  std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) {
    return a.index != b.index ? a.index < b.index : !a.partial && b.partial;
  });
  return entries;
}

int64_t NextEpisodeIndex(const std::string& dir) {
  int64_t next = 0;
  for (const auto& entry : ListEpisodeFiles(dir)) next = std::max(next, entry.index + 1);
  return next;
}

std::optional<EpisodeImageSize> DatasetImageSize(const std::string& dir) {
  for (const EpisodeFileEntry& entry : ListEpisodeFiles(dir)) {
    if (entry.partial) continue;
    try {
      const EpisodeReader reader(entry.path);
      return EpisodeImageSize{reader.layout().image_height, reader.layout().image_width};
    } catch (const EpisodeFormatError&) {
      continue;  // verify reports it; the size comes from a file that opens
    }
  }
  return std::nullopt;
}

std::map<std::string, double> ReadNumericRootAttributes(const std::string& path) {
  SilenceHdf5Errors();
  std::map<std::string, double> values;
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file.valid()) return values;
  for (const std::string& name : episode_hdf5::AttributeNames(file.get())) {
    double value = 0;
    if (episode_hdf5::ReadNumberAttribute(file.get(), name, &value)) values[name] = value;
  }
  return values;
}

long long FreeBytes(const std::string& path) {
  struct statvfs stats;
  if (::statvfs(path.c_str(), &stats) != 0) return -1;
  return static_cast<long long>(stats.f_bavail) * stats.f_frsize;
}

}  // namespace msact
