#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace msact {

/// One episode file in a dataset directory: `episode_<index>.hdf5`, or the `.partial` file of
/// an episode whose writer never finished.
struct EpisodeFileEntry {
  int64_t index = 0;  ///< as named; files beyond kMaxEpisodeIndex are listed too
  std::string path;
  bool partial = false;
  /// A partial that an EpisodeWriter has open now (EpisodeWriteLock): a recording in
  /// progress, not one a crash left behind.
  bool being_written = false;
};

/// The highest episode index the recorder writes: 9 digits. Higher ones (a corrupted
/// RECORDER_CONTROL asked for episode 2147483511) are refused.
constexpr int64_t kMaxEpisodeIndex = 999'999'999;

/// "episode_<index>.hdf5" inside `dir`.
std::string EpisodePath(const std::string& dir, int64_t index);

/// Every episode file and partial file in `dir`, by index (a finished file before the partial
/// of the same index). An absent directory lists nothing. Other files are ignored.
std::vector<EpisodeFileEntry> ListEpisodeFiles(const std::string& dir);

/// One above the highest index of any episode file or partial in `dir` (0 for none), so an
/// interrupted session resumes after its last episode and never overwrites an unrepaired one.
int64_t NextEpisodeIndex(const std::string& dir);

/// An episode's frame size [px].
struct EpisodeImageSize {
  int height_px = 0;
  int width_px = 0;
};

/// The frame size of the lowest-numbered finished episode in `dir` that opens, so that a session
/// continuing a dataset records the size it already holds; nullopt when there is none.
std::optional<EpisodeImageSize> DatasetImageSize(const std::string& dir);

/// The numeric root attributes of an HDF5 file (quality report, num_ticks, ...), read directly
/// because EpisodeReader exposes only ACT's own attributes. Bool enums read as 0/1.
/// Returns an empty map for a file that cannot be opened.
std::map<std::string, double> ReadNumericRootAttributes(const std::string& path);

/// Free space [bytes] on the file system holding `path`, or -1 when unknown.
long long FreeBytes(const std::string& path);

}  // namespace msact
