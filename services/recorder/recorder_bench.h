#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "services/common/clock.h"
#include "services/common/episode_io.h"

namespace msact::recorder {

/// One sustained-recording benchmark run.
struct RecorderBenchConfig {
  std::string out_dir;
  int num_cameras = 4;
  int width = 640;   ///< [px]
  int height = 480;  ///< [px]
  ImageStorage storage = ImageStorage::kRaw;
  bool jpeg_input = false;                      ///< cameras send JPEG (MJPEG) instead of raw RGB8
  JpegColour jpeg_colour = JpegColour::kAloha;  ///< kStandard stores camera JPEG as sent
  int64_t ticks = 1500;                         ///< episode length [ticks] (30 s at 50 Hz)
  /// A tick arriving while the recorder is more than this many ticks behind is lost, as when
  /// the LCM queue (RecorderService::kInputQueueCapacity frames) overflows.
  int64_t queue_ticks = 25;
  bool keep_file = false;
};

/// Figures of a run.
struct RecorderBenchResult {
  int64_t ticks_offered = 0;
  int64_t ticks_written = 0;
  int64_t ticks_dropped = 0;  ///< lost because the recorder fell behind by > queue_ticks
  double tick_mean_ms = 0, tick_p99_ms = 0, tick_max_ms = 0;  ///< [ms] processing per tick
  double close_ms = 0;         ///< [ms] Close(): final flush, fsync, rename
  std::vector<double> rss_mb;  ///< [MiB] resident memory at 25, 50, 75, 100 % of the episode
  double peak_rss_mb = 0;      ///< [MiB] VmHWM at the end
  double file_mb = 0;          ///< [MiB]
  double write_mb_per_s = 0;   ///< [MiB/s] file size / recording wall time
  double cpu_percent = 0;      ///< [% of one core] user + system time / wall time
  double wall_s = 0;
};

/// Feeds a Recorder synthetic ALOHA traffic (num_cameras frames, a state and a command per tick)
/// paced at 50 Hz on `clock`, writes one long episode, and measures it. The recorder is the
/// real one; only the LCM transport is left out. Single-threaded; `clock` is borrowed.
RecorderBenchResult RunRecorderBench(const RecorderBenchConfig& config, Clock* clock);

/// One line per figure.
std::string FormatBenchResult(const RecorderBenchConfig& config, const RecorderBenchResult& result);

}  // namespace msact::recorder
