#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "services/common/statistics.h"
#include "services/sim/task_rules.h"

namespace msact::sim {

/// The result of one evaluation episode.
struct EpisodeOutcome {
  uint64_t seed = 0;
  int max_stage = 0;
  int64_t ticks = 0;
  int64_t answered_ticks = 0;   ///< ticks a command answered in time
  double mean_response_ms = 0;  ///< over answered ticks
};

/// One column of the success table.
struct ColumnResult {
  std::string name;
  int min_stage = 0;
  int64_t successes = 0;
  double rate = 0;
  Interval interval_99;
};

/// Per-stage success rates of an evaluation, as the paper's tables report them.
struct EvalReport {
  TaskId task = TaskId::kTransferCube;
  std::vector<EpisodeOutcome> episodes;
  std::vector<ColumnResult> columns;
  double mean_response_ms = 0;
  double answered_fraction = 0;
};

EvalReport Summarize(TaskId task, const std::vector<EpisodeOutcome>& episodes);
/// A fixed-width text table, one row per paper column.
std::string FormatTable(const EvalReport& report);
/// The report as JSON (columns, episodes, response time).
std::string ToJson(const EvalReport& report);

/// One episode's outcome as the JSON object ToJson lists under "per_episode", and back.
/// EpisodeFromJson @throws std::runtime_error naming the missing or mistyped field.
std::string EpisodeToJson(const EpisodeOutcome& episode);
EpisodeOutcome EpisodeFromJson(const std::string& text);

}  // namespace msact::sim
