#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "services/experiment/protocol.h"
#include "services/experiment/stage_plan.h"

namespace msact::experiment {

/// Where one stage stands, read from its directory.
struct StageStatus {
  enum class State { kPending, kStarted, kComplete };
  Stage stage;
  State state = State::kPending;
  int64_t done = 0;   ///< units finished: episodes (demonstrations, evaluation) or steps
  int64_t total = 0;  ///< units the stage has
  double wall_s = 0;  ///< this stage's run time so far, over every run
  /// Commit of the runner that completed it, then its children's where they differ.
  std::string build;
};
const char* StageStateName(StageStatus::State state);

/// The stages' status without running anything. @throws ProtocolError when a stage directory
/// holds results of a different protocol.
std::vector<StageStatus> ReadStatus(const Protocol& protocol);

/// The newest complete training checkpoint (checkpoints/step_N) of a run directory, or "".
std::string NewestCheckpoint(const std::string& run_dir);

/// Declares that a stage's directory was made by the stage's own command outside the runner
/// (e.g. demonstrations recorded by hand with the protocol's settings): writes its stage.json
/// with `adopted` set, complete or not. The next run then continues or skips it.
/// @throws ProtocolError for an unknown stage id or a directory of another protocol.
void AdoptStage(const Protocol& protocol, const std::string& stage_id, bool complete);

/// Runs a protocol's stages in order, skipping complete ones and resuming started ones:
/// training from its newest checkpoint, evaluations from their finished episodes. Each stage
/// records its identity hash in <dir>/stage.json when it starts and marks itself complete only
/// when its outputs are; a stage directory with another identity stops the run (results of two
/// protocols are never mixed). Only one runner works on an output directory at a time (a lock
/// file). Children's output goes to <output_dir>/logs/. Progress lines (stage, its ETA, the
/// experiment's ETA from the rates earlier stages of each kind measured, "+" while some kind is
/// not timed yet) go to `progress`.
class ExperimentRunner {
 public:
  ExperimentRunner(Protocol protocol, CommandContext context, std::FILE* progress = stderr);

  /// Runs until every stage is complete (returns true) or `stop_requested` returns true (stops
  /// the running children, keeps what is complete, returns false).
  /// @throws ProtocolError for a mixed-up output directory, std::runtime_error when a stage's
  /// command fails (the message names its log file and quotes its last lines).
  bool Run(const std::function<bool()>& stop_requested);

 private:
  bool RunStage(const Stage& stage, const std::function<bool()>& stop_requested);
  void PrintProgress(const Stage& stage, int64_t done_at_start, double started_s, bool force);

  Protocol protocol_;
  CommandContext context_;
  std::FILE* progress_;
  std::vector<Stage> stages_;
  /// The commit each child program reports (msact-sim, msact-policy), asked once per run and
  /// written into every stage record it completes as "child_builds".
  std::vector<std::pair<std::string, std::string>> child_builds_;
  size_t stage_index_ = 0;
  double last_print_s_ = 0;
};

}  // namespace msact::experiment
