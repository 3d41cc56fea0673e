#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "services/common/checkpoint_dir.h"
#include "services/experiment/protocol.h"

namespace msact::experiment {

/// What a stage does.
enum class StageKind {
  kDemonstrations,  ///< msact-sim record-scripted
  kTraining,        ///< msact-policy train (resumed from its newest checkpoint)
  kEvaluation,      ///< msact-policy serve + msact-sim eval over LCM, resumed per episode
};
const char* StageKindName(StageKind kind);

/// One unit of an experiment, with the directory its outputs go to. A stage is complete when
/// its directory holds stage.json with complete = true and its identity's hash; it is then never
/// run again.
struct Stage {
  StageKind kind = StageKind::kDemonstrations;
  std::string id;  ///< e.g. "train transfer_cube/msact", "eval transfer_cube/act/distractor"
  std::string task;
  std::string variant;  ///< empty for demonstrations
  /// Evaluation: "clean", a disturbance, or "analysis" (clean episodes traced for the attention
  /// analyses into <dir>/traces/).
  std::string condition;
  int64_t checkpoint_step = -1;  ///< evaluation of checkpoints/step_N; -1: the final model
  int episodes = 0;              ///< demonstrations or evaluation episodes
  int64_t steps = 0;             ///< training steps
  std::string dir;               ///< absolute output directory
  std::string identity_hash;     ///< Sha256Hex of the stage's identity (protocol.h)
  /// The directories this stage reads: the demonstrations it trains on, the run it evaluates.
  std::string input_dir;
};

/// Every stage of the protocol, in the order they run: per task the demonstrations, then per
/// variant its training followed by its clean evaluation (so each variant's headline result
/// comes as early as possible) and its traced analysis episodes, then the disturbance
/// evaluations, then the checkpoint series.
/// Layout under output_dir:
///   demos/<task>/                       episode_*.hdf5
///   train/<task>/<variant>/             the training run (checkpoints/, final/, metrics.csv)
///   eval/<task>/<variant>/<condition>/  episodes/episode_<seed>.json, summary.json
///   eval/<task>/<variant>/step_<N>/     the same for checkpoints/step_N
///   eval/<task>/<variant>/analysis/     the same, plus traces/episode_<seed>/
std::vector<Stage> PlanStages(const Protocol& protocol);

/// Executables and shared settings the commands need.
struct CommandContext {
  std::string bin_dir;  ///< holds msact-sim and msact-policy
  std::string lcm_url;
};

/// argv of the stage's main command: record-scripted, train, or the evaluating msact-sim eval.
/// `resume_checkpoint` (training only, may be empty) is passed as --resume.
std::vector<std::string> StageCommand(const Protocol& protocol, const Stage& stage,
                                      const CommandContext& context,
                                      const std::string& resume_checkpoint = "");
/// argv of the policy an evaluation serves (msact-policy serve of the stage's checkpoint).
std::vector<std::string> ServeCommand(const Protocol& protocol, const Stage& stage,
                                      const CommandContext& context);

/// The checkpoint an evaluation stage serves.
std::string EvaluatedCheckpoint(const Stage& stage);

}  // namespace msact::experiment
