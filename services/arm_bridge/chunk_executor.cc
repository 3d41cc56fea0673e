#include "services/arm_bridge/chunk_executor.h"

#include <cmath>
#include <cstdlib>

namespace msact::arm_bridge {

bool ChunkExecutor::Add(const action_chunk_t& chunk, std::string* reason) {
  if (chunk.num_joints != aloha::kNumJoints || chunk.num_steps < 1 ||
      chunk.actions.size() != static_cast<size_t>(chunk.num_steps)) {
    *reason = "chunk is not num_steps x " + std::to_string(aloha::kNumJoints);
    return false;
  }
  if (std::llabs(chunk.step_period_us - options_.step_period_us) > options_.step_period_us / 100) {
    *reason = "chunk steps every " + std::to_string(chunk.step_period_us) +
              " us, the bridge every " + std::to_string(options_.step_period_us) + " us";
    return false;
  }
  Chunk stored{chunk.observation_seq, {}};
  for (const auto& row : chunk.actions) {
    if (row.size() != static_cast<size_t>(aloha::kNumJoints)) {
      *reason = "chunk row has the wrong length";
      return false;
    }
    JointVector step{};
    for (int j = 0; j < aloha::kNumJoints; ++j) {
      if (!std::isfinite(row[j])) {
        *reason = "chunk holds NaN or Inf";
        return false;
      }
      step[j] = row[j];
    }
    stored.steps.push_back(step);
  }
  chunks_.push_back(std::move(stored));
  while (chunks_.size() > options_.max_chunks) chunks_.pop_front();
  return true;
}

std::optional<JointVector> ChunkExecutor::TargetFor(int64_t tick_seq) const {
  JointVector sum{};
  double weight_sum = 0;
  double weight = 1.0;
  std::optional<JointVector> newest;
  for (const Chunk& chunk : chunks_) {
    const int64_t i = tick_seq - chunk.first_tick;
    if (i < 0 || i >= static_cast<int64_t>(chunk.steps.size())) continue;
    const JointVector& step = chunk.steps[static_cast<size_t>(i)];
    newest = step;
    for (int j = 0; j < aloha::kNumJoints; ++j) sum[j] += weight * step[j];
    weight_sum += weight;
    weight *= std::exp(-options_.ensemble_k);  // each newer chunk weighs less, as in ACT
  }
  if (!newest) return std::nullopt;
  if (!options_.temporal_ensemble) return newest;
  for (double& v : sum) v /= weight_sum;
  return sum;
}

void ChunkExecutor::Prune(int64_t tick_seq) {
  while (!chunks_.empty() &&
         chunks_.front().first_tick + static_cast<int64_t>(chunks_.front().steps.size()) <=
             tick_seq) {
    chunks_.pop_front();
  }
}

}  // namespace msact::arm_bridge
