#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace msact::recorder {

/// Thrown when a partial episode cannot be repaired (unreadable, no complete tick, or the
/// output cannot be written). The partial file is left untouched.
class RepairError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A RepairError for a partial file that holds no complete tick (the recorder stopped within its
/// first flush interval, or the file is unreadable): nothing can be kept, and the file may be
/// discarded (DiscardEmptyPartial).
class NothingToRepairError : public RepairError {
 public:
  using RepairError::RepairError;
};

/// Outcome of RepairEpisode.
struct RepairResult {
  std::string output_path;
  int64_t flushed_ticks = 0;  ///< ticks the partial file claims (its last flush)
  int64_t kept_ticks = 0;     ///< ticks that read back completely and were kept
};

/// Turns the `.partial` file of an episode whose recorder died (SIGKILL, power loss, full disk)
/// into a valid finished episode truncated to its last complete tick: a tick is kept when its
/// data chunks lie inside the file on disk and read back (frames decoded); the ticks are rewritten
/// through EpisodeWriter into `output_path` (default: the partial's name without `.partial`),
/// marked with the root attributes `msact_repaired` = 1 and `msact_repair_note`, with a recomputed
/// quality report. The partial file is deleted only after the repaired file is closed and renamed.
///
/// Leaves nothing of its own behind when it fails (its staging file is removed, also one left
/// by an earlier repair that was killed).
///
/// @throws NothingToRepairError, RepairError; the partial file stays as it was.
RepairResult RepairEpisode(const std::string& partial_path, const std::string& output_path = "");

/// The number of ticks a `.partial` file's last flush recorded; 0 when it cannot be read.
int64_t FlushedTicks(const std::string& partial_path);

}  // namespace msact::recorder
