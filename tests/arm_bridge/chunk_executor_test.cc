#include "services/arm_bridge/chunk_executor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace msact::arm_bridge {
namespace {

action_chunk_t Chunk(int64_t observation_seq, int steps, double value) {
  action_chunk_t chunk;
  chunk.observation_seq = observation_seq;
  chunk.step_period_us = aloha::kControlPeriodUs;
  chunk.num_steps = steps;
  chunk.num_joints = aloha::kNumJoints;
  for (int i = 0; i < steps; ++i) {
    chunk.actions.push_back(std::vector<double>(aloha::kNumJoints, value + i));
  }
  return chunk;
}

TEST(ChunkExecutorTest, StepIIsTheTargetOfObservationTickPlusI) {
  ChunkExecutorOptions options;
  options.temporal_ensemble = false;
  ChunkExecutor dut(options);
  std::string reason;
  ASSERT_TRUE(dut.Add(Chunk(100, 5, 0.0), &reason)) << reason;
  EXPECT_FALSE(dut.TargetFor(99).has_value());
  EXPECT_DOUBLE_EQ((*dut.TargetFor(100))[0], 0.0);
  EXPECT_DOUBLE_EQ((*dut.TargetFor(103))[0], 3.0);
  EXPECT_FALSE(dut.TargetFor(105).has_value());  // chunk exhausted
  // The newest covering chunk wins without ensembling.
  ASSERT_TRUE(dut.Add(Chunk(102, 5, 10.0), &reason));
  EXPECT_DOUBLE_EQ((*dut.TargetFor(103))[0], 11.0);
}

TEST(ChunkExecutorTest, TemporalEnsembleWeighsOlderChunksMoreAsActDoes) {
  ChunkExecutor dut(ChunkExecutorOptions{});
  std::string reason;
  ASSERT_TRUE(dut.Add(Chunk(0, 10, 0.0), &reason));   // at tick 4: 4.0
  ASSERT_TRUE(dut.Add(Chunk(2, 10, 10.0), &reason));  // at tick 4: 12.0
  const double w0 = 1.0;
  const double w1 = std::exp(-0.01);
  const double expected = (w0 * 4.0 + w1 * 12.0) / (w0 + w1);
  EXPECT_NEAR((*dut.TargetFor(4))[7], expected, 1e-12);
  EXPECT_LT((*dut.TargetFor(4))[7], 8.0);  // the older chunk pulls harder
}

TEST(ChunkExecutorTest, RejectsMalformedChunksAndPrunesFinishedOnes) {
  ChunkExecutor dut(ChunkExecutorOptions{});
  std::string reason;
  action_chunk_t wrong_period = Chunk(0, 3, 0.0);
  wrong_period.step_period_us = 33'333;
  EXPECT_FALSE(dut.Add(wrong_period, &reason));
  EXPECT_NE(reason.find("steps every"), std::string::npos);
  action_chunk_t nan = Chunk(0, 3, 0.0);
  nan.actions[1][2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(dut.Add(nan, &reason));
  action_chunk_t narrow = Chunk(0, 3, 0.0);
  narrow.num_joints = 7;
  EXPECT_FALSE(dut.Add(narrow, &reason));
  EXPECT_EQ(dut.size(), 0u);
  ASSERT_TRUE(dut.Add(Chunk(0, 3, 0.0), &reason));
  ASSERT_TRUE(dut.Add(Chunk(2, 3, 0.0), &reason));
  dut.Prune(3);
  EXPECT_EQ(dut.size(), 1u);
}

}  // namespace
}  // namespace msact::arm_bridge
