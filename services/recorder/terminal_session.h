#pragma once

#include <termios.h>

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "services/common/clock.h"
#include "services/recorder/recorder.h"

namespace msact::recorder {

/// Single key presses from the operator.
class KeySource {
 public:
  virtual ~KeySource() = default;
  /// The next key pressed, without waiting; nullopt when none.
  virtual std::optional<char> Poll() = 0;
};

/// Keys from stdin when it is a terminal: switches it to non-canonical, no-echo mode and
/// restores the previous mode on destruction. Not thread-safe.
class TtyKeySource final : public KeySource {
 public:
  /// True when stdin is a terminal (otherwise there are no keys, only the countdown).
  static bool StdinIsTerminal();
  TtyKeySource();
  ~TtyKeySource() override;
  TtyKeySource(const TtyKeySource&) = delete;
  TtyKeySource& operator=(const TtyKeySource&) = delete;
  std::optional<char> Poll() override;

 private:
  termios saved_{};
  bool restored_ = false;
};

/// The `msact-recorder record` session: N episodes of a fixed length, a countdown before each,
/// and keys to steer it. Keys: during the countdown Enter/space starts at once, `d` deletes the
/// previous episode and records it again, `q` quits; while recording `s`/Enter stops early and
/// keeps the episode, `r` discards it and records it again, `q` discards it and quits.
///
/// Drives a borrowed Recorder (which must outlive it) through Start/Stop/Discard; the messages
/// reach the recorder elsewhere (RecorderService). Prints progress to `out` (borrowed).
/// Not thread-safe: call Step() from the loop thread.
class TerminalSession {
 public:
  struct Config {
    int num_episodes = 1;
    int64_t episode_ticks = 1000;  ///< [ticks] per episode (20 s at 50 Hz)
    double countdown_s = 3;        ///< [s] before each episode
    std::string task;
  };

  TerminalSession(const Config& config, Recorder* recorder, Clock* clock, std::ostream* out);

  /// Advances the session with the key pressed since the last call, if any. Returns false once
  /// the session is over (all episodes kept, quit, or a recording error).
  bool Step(std::optional<char> key);

  int episodes_kept() const { return kept_; }
  /// True when the session ended because of a recording error.
  bool failed() const { return failed_; }

 private:
  enum class Phase { kCountdown, kRecording, kDone };

  void BeginCountdown();
  void StartEpisode();
  void HandleResult(const EpisodeResult& result);
  void PrintProgress();

  Config config_;
  Recorder* recorder_;
  Clock* clock_;
  std::ostream* out_;
  Phase phase_ = Phase::kCountdown;
  int64_t countdown_end_ns_ = 0;
  int64_t last_printed_s_ = -1;
  int64_t last_progress_ticks_ = -1;
  int kept_ = 0;
  int last_kept_index_ = -1;
  int redo_index_ = -1;
  bool quit_after_ = false;
  bool failed_ = false;
};

}  // namespace msact::recorder
