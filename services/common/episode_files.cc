#include "services/common/episode_files.h"

#include <hdf5.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <filesystem>
#include <regex>

#include "services/common/episode_io.h"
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
    entries.push_back({std::stoll(match[1].str()), item.path().string(), match[2].matched});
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
  H5O_info_t info;
  if (H5Oget_info(file.get(), &info) < 0) return values;
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    H5Handle attribute(
        H5Aopen_by_idx(file.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, H5P_DEFAULT, H5P_DEFAULT));
    if (!attribute.valid()) continue;
    H5Handle space(H5Aget_space(attribute.get()));
    if (H5Sget_simple_extent_npoints(space.get()) != 1) continue;
    H5Handle type(H5Aget_type(attribute.get()));
    const H5T_class_t type_class = H5Tget_class(type.get());
    double value = 0;
    if (type_class == H5T_ENUM) {
      int8_t small = 0;
      if (H5Tget_size(type.get()) != 1 || H5Aread(attribute.get(), type.get(), &small) < 0) {
        continue;
      }
      value = small;
    } else if (type_class == H5T_INTEGER || type_class == H5T_FLOAT) {
      if (H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, &value) < 0) continue;
    } else {
      continue;
    }
    const ssize_t length = H5Aget_name(attribute.get(), 0, nullptr);
    std::string name(std::max<ssize_t>(length, 0), '\0');
    H5Aget_name(attribute.get(), name.size() + 1, name.data());
    values[name] = value;
  }
  return values;
}

long long FreeBytes(const std::string& path) {
  struct statvfs stats;
  if (::statvfs(path.c_str(), &stats) != 0) return -1;
  return static_cast<long long>(stats.f_bavail) * stats.f_frsize;
}

}  // namespace msact
