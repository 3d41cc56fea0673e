#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "msact/action_chunk_t.hpp"
#include "services/arm_control/motion_limiter.h"

namespace msact::arm_bridge {

struct ChunkExecutorOptions {
  /// ACT's temporal ensembling: average every chunk that covers a tick with weights
  /// exp(-k * i), i = 0 for the oldest chunk. Off: the newest covering chunk wins.
  bool temporal_ensemble = true;
  double ensemble_k = 0.01;
  int64_t step_period_us = aloha::kControlPeriodUs;  ///< the chunks must step at this period
  size_t max_chunks = 128;                           ///< chunks kept at most (oldest dropped first)
};

/// Executes POLICY_CHUNK action chunks against the bridge's own ticks: step i of a chunk
/// predicted from the observation with seq s is the target for the tick whose ALOHA_STATE had
/// seq s + i. Does not check where the chunk came from (see the bridge) nor limit motion (see
/// MotionLimiter). Not thread-safe.
class ChunkExecutor {
 public:
  explicit ChunkExecutor(const ChunkExecutorOptions& options) : options_(options) {}

  /// Adds a chunk; returns false with `reason` set when it has the wrong shape, step period or
  /// non-finite values.
  bool Add(const action_chunk_t& chunk, std::string* reason);
  /// The target for tick `tick_seq`, or nullopt when no chunk covers it.
  std::optional<JointVector> TargetFor(int64_t tick_seq) const;
  /// Forgets chunks that end before `tick_seq`.
  void Prune(int64_t tick_seq);
  size_t size() const { return chunks_.size(); }

 private:
  struct Chunk {
    int64_t first_tick;
    std::vector<JointVector> steps;
  };
  ChunkExecutorOptions options_;
  std::deque<Chunk> chunks_;  // oldest first
};

}  // namespace msact::arm_bridge
