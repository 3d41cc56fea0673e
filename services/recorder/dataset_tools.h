#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "services/common/episode_io.h"
#include "services/recorder/quality_report.h"

namespace msact::recorder {

/// What `msact-dataset info` shows of one episode file.
struct EpisodeSummary {
  int64_t index = 0;
  std::string path;
  bool partial = false;        ///< a `.partial` file: the writer never finished
  bool being_written = false;  ///< a partial a recorder has open now
  std::string open_error;      ///< non-empty when the file does not open as an episode
  int64_t num_ticks = 0;
  EpisodeLayout layout;
  bool sim = false;
  std::string task;
  bool complete = false;
  bool repaired = false;
  QualityReport quality;  ///< recomputed from the stored timestamps and drop flags
};

/// Summaries of every episode file in `dir`, by index. Reads metadata and per-tick timestamps
/// and flags only, not the frames.
std::vector<EpisodeSummary> SummarizeDataset(const std::string& dir);
/// The `info` table: one line per episode, then totals.
std::string FormatDatasetInfo(const std::vector<EpisodeSummary>& episodes);

/// One problem `verify` found. `fatal` problems make the dataset unusable for training as is;
/// the others are warnings (e.g. a rate below 42 Hz, a repaired episode).
struct VerifyIssue {
  std::string path;
  std::string problem;
  bool fatal = true;
};

/// Reads every file in `dir` completely (every dataset, every frame decoded) and names what is
/// wrong: unreadable or truncated files, unfinished partials, episodes not marked complete,
/// datasets disagreeing in length, non-finite joint values, timestamps that go backwards,
/// undecodable frames, cameras or image sizes that differ between episodes, gaps in the episode
/// numbering (ACT loads episode_0 .. episode_{N-1}), an empty directory.
std::vector<VerifyIssue> VerifyDataset(const std::string& dir);

/// Warnings (never fatal) about what ACT's own loaders would not take from these episodes, for
/// `verify --act`: episodes of different lengths (act/utils.py stacks every episode to compute
/// its normalisation), JPEG storage (act/utils.py reads raw images only; act-plus-plus decodes
/// `compress` files with cv2), JPEG in standard colours (cv2 loaders get red and blue swapped),
/// camera names ACT's task configurations do not use. Partial and unreadable files are skipped:
/// VerifyDataset reports them.
std::vector<VerifyIssue> ActLoaderWarnings(const std::string& dir,
                                           const std::vector<EpisodeSummary>& episodes);

/// Per-joint statistics of a dataset, as ACT's get_norm_stats computes them for training:
/// mean and standard deviation over all ticks of all episodes (std with Bessel's correction,
/// clipped below at kMinStd like ACT), plus min and max.
struct JointStatistics {
  std::vector<double> mean, std, min, max;
};
struct DatasetStatistics {
  static constexpr double kMinStd = 1e-2;
  int episodes = 0;
  int64_t ticks = 0;
  int64_t min_episode_ticks = 0, max_episode_ticks = 0;
  JointStatistics qpos, action;
};
/// @throws EpisodeFormatError naming the file when one cannot be read; partial files are
/// skipped (they are not training data until repaired).
DatasetStatistics ComputeDatasetStatistics(const std::string& dir);
std::string FormatDatasetStatistics(const DatasetStatistics& stats);
/// The statistics as JSON: {"episodes", "ticks", "qpos_mean", "qpos_std", ...}.
std::string DatasetStatisticsJson(const DatasetStatistics& stats);

}  // namespace msact::recorder
