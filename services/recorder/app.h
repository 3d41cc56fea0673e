#pragma once
// The subcommands of msact-recorder, one function each, so that main.cc only parses flags and
// every command can be tested without a terminal, a network or a signal. Each returns the
// process's exit code (exit_codes.h) and prints what an operator reads on `out`.

#include <iosfwd>
#include <string>
#include <vector>

#include "services/common/clock.h"
#include "services/common/lcm_node.h"
#include "services/common/stop_predicate.h"
#include "services/recorder/log_import.h"
#include "services/recorder/recorder.h"
#include "services/recorder/recorder_bench.h"
#include "services/recorder/replay.h"
#include "services/recorder/terminal_session.h"

namespace msact::recorder {

/// The recording flags that `run`, `record` and `import` share, as typed on the command line.
struct RecorderFlags {
  std::string out_dir;
  std::vector<std::string> cameras;
  std::string image;            ///< HxW; empty: the size of the episodes in out_dir, else ALOHA's
  std::string storage = "raw";  ///< raw | jpeg
  int jpeg_quality = 90;        ///< [1, 100]
  std::string jpeg_colour = "aloha";  ///< aloha | standard
  bool sim = false;
  std::string task;
  int flush_ticks = 50;
  int64_t max_frame_age_us = 40'000;
  int64_t frame_lead_us = 10'000;
};

/// The Recorder's configuration from the flags: 50 Hz ticks of ALOHA's 14 joints, the frame
/// size from --image or else from the episodes already in out_dir. @throws
/// std::invalid_argument for a malformed --image.
RecorderConfig MakeRecorderConfig(const RecorderFlags& flags, const std::string& robot_config_json,
                                  const std::string& source);

/// `msact-recorder run`: records the episodes RECORDER_CONTROL asks for until `should_stop`,
/// then finishes the one in progress. Returns 0.
int RunLive(Recorder* recorder, LcmNode* node, const StopPredicate& should_stop);

/// `msact-recorder record`: the terminal session (keys from `keys`, may be nullptr: countdown
/// only) until its episodes are kept or `should_stop`. Returns 0, or 1 when an episode failed.
int RunRecord(const TerminalSession::Config& session, Recorder* recorder, LcmNode* node,
              Clock* clock, KeySource* keys, std::ostream& out, const StopPredicate& should_stop);

/// `msact-recorder import`: one line per episode built from the log. Returns 1 when one failed.
int RunImport(const LogImportConfig& config, std::ostream& out);

/// `msact-recorder replay`. Returns 0.
int RunReplay(const ReplayConfig& config, LcmNode* node, Clock* clock, std::ostream& out,
              const StopPredicate& should_stop);

struct RepairOptions {
  std::vector<std::string> partials;  ///< episode_<N>.hdf5.partial files
  std::string out;                    ///< output path (one partial only); empty: strip .partial
  bool discard_empty = false;  ///< delete a partial that holds no complete tick, not an error
};
/// `msact-recorder repair`: every partial, one line each. Returns 1 when any could not be
/// repaired. @throws std::invalid_argument for --out with several partials.
int RunRepair(const RepairOptions& options, std::ostream& out);

/// `msact-recorder bench`: `bench_case` is raw, jpeg, mjpeg, mjpeg-as-sent or all. Returns 0.
int RunBench(RecorderBenchConfig config, const std::string& bench_case, Clock* clock,
             std::ostream& out);

}  // namespace msact::recorder
