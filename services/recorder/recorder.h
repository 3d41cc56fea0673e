#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "msact/recorder_control_t.hpp"
#include "msact/recorder_status_t.hpp"
#include "services/common/episode_io.h"
#include "services/common/logging.h"
#include "services/recorder/quality_report.h"
#include "services/recorder/tick_assembler.h"

namespace msact::recorder {

/// What the recorder writes and how it aligns ticks. Filled by main from flags.
struct RecorderConfig {
  std::string out_dir;  ///< episodes go to <out_dir>/episode_<N>.hdf5; created if absent
  /// decode_jpeg is set from `storage` and `jpeg_colour`: camera JPEGs are decoded on arrival
  /// unless they are stored as they came (JPEG storage in standard colours).
  TickAlignmentConfig alignment;
  ImageStorage storage = ImageStorage::kRaw;
  int jpeg_quality = 90;  ///< 1..100, when storage is kJpeg and frames arrive raw
  JpegColour jpeg_colour = JpegColour::kAloha;  ///< when storage is kJpeg
  int flush_interval_ticks = 50;                ///< [ticks] a crash loses at most this many
  bool sim = false;                             ///< ACT's `sim` attribute
  std::string default_task;                     ///< task attribute when a request names none
  std::string robot_config_json;                ///< stored as `robot_config`
  std::string source;  ///< stored as `msact_recorded_from`, e.g. "live", "import"
};

/// One episode to record.
struct EpisodeRequest {
  int index = -1;         ///< -1: NextEpisodeIndex(out_dir)
  std::string task;       ///< empty: RecorderConfig::default_task
  int64_t num_ticks = 0;  ///< [ticks] stop after this many; 0: until Stop()
};

/// How an episode ended.
struct EpisodeResult {
  int index = 0;
  std::string path;   ///< final file, or the partial file left after a write error
  bool kept = false;  ///< false: discarded, or failed (see error)
  QualityReport report;
  std::string error;  ///< empty unless writing failed
};

/// The episode state machine of msact-recorder: takes messages (from LCM or from a log) through
/// a TickAssembler, writes the episode's ticks to disk as they finish with EpisodeWriter
/// (streaming, `.partial` until closed), and keeps a QualityReport per episode.
///
/// It does not talk to LCM (see RecorderService) or to the terminal (see TerminalSession), so
/// live recording and log import share every rule. States: idle -> start pending (until every
/// camera has sent a frame and the next state arrives, which becomes tick 0) -> recording ->
/// idle; a write failure goes to error, leaving the partial file (every tick flushed before
/// the failure) for `msact-recorder repair`, and never a finished file that is corrupt.
///
/// Message inputs never throw for bad content: a rejected message is counted (see
/// rejected_messages()). Not thread-safe: one loop thread.
class Recorder {
 public:
  enum class State { kIdle, kStartPending, kRecording, kError };

  explicit Recorder(const RecorderConfig& config);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Message inputs. `recv_utime` [us since epoch]; `seq_gap` = states missed before this one.
  void OnState(const arm_state_t& state, int64_t recv_utime, int64_t seq_gap = 0);
  void OnCommand(const arm_command_t& command, int64_t recv_utime);
  void OnLeaderState(const arm_state_t& state);
  void OnFrame(int camera_index, const image_t& image, int64_t recv_utime);

  /// Requests an episode. Returns false with *error when one is already running, the index is
  /// taken, or the output directory cannot be created.
  bool Start(const EpisodeRequest& request, std::string* error);
  /// Finishes the episode (the pending tick included) and keeps it. No-op when idle.
  void Stop();
  /// Ends the episode and deletes its file.
  void Discard();

  State state() const { return state_; }
  /// The RECORDER_STATUS content (utime/seq left for the publisher).
  recorder_status_t Status() const;
  /// Episodes that ended since the last call, oldest first.
  std::optional<EpisodeResult> TakeResult();
  /// Index of the episode being recorded, or of the last one.
  int episode_index() const { return index_; }
  int64_t episode_ticks() const;
  int64_t rejected_messages() const { return rejected_; }
  const std::string& last_error() const { return error_; }
  const TickAssembler& assembler() const { return assembler_; }
  /// Human-readable reason while start is pending (cameras missing), else empty.
  std::string PendingReason() const;
  int64_t tick_period_us() const { return config_.alignment.tick_period_us; }
  const RecorderConfig& config() const { return config_; }

 private:
  EpisodeMetadata BaseMetadata() const;
  void OpenEpisode(int64_t first_utime);
  void AppendTick(const AssembledTick& tick);
  void CloseEpisode();
  void FailEpisode(const std::string& what);
  void Reject(const std::string& channel, const std::string& reason, int64_t now_utime);

  RecorderConfig config_;
  TickAssembler assembler_;
  State state_ = State::kIdle;
  EpisodeRequest request_;
  int index_ = -1;
  std::string path_;
  std::string error_;
  std::unique_ptr<EpisodeWriter> writer_;
  std::unique_ptr<QualityMeter> meter_;
  std::vector<int64_t> late_at_start_;
  int64_t first_utime_ = 0;
  int64_t last_utime_ = 0;
  int64_t dropped_ticks_ = 0;
  int64_t rejected_ = 0;
  RateLimitedLog reject_log_;
  std::deque<EpisodeResult> results_;
};

/// Applies a RECORDER_CONTROL message (start / stop / discard); duration_s becomes a tick count
/// of the recorder's tick period. Returns false with *error when the recorder refuses.
bool ApplyControl(const recorder_control_t& control, Recorder* recorder, std::string* error);

/// The longest episode DurationTicks gives [ticks]: 600 million years at 50 Hz.
inline constexpr double kMaxTicks = 1e18;
/// [ticks] in `duration_s` at `tick_period_us` (rounded, at least 1, at most kMaxTicks); 0 for
/// duration_s <= 0.
int64_t DurationTicks(double duration_s, int64_t tick_period_us);

}  // namespace msact::recorder
