#include "services/policy/model/train_step.h"

#include <gtest/gtest.h>

#include "tests/policy/model/tiny_model.h"

namespace msact::policy {
namespace {

TEST(TrainStepTest, LossValuesSumAndDivideFieldByField) {
  LossValues sum{1, 2, 3, 4};
  sum += LossValues{10, 20, 30, 40};
  const LossValues mean = sum / 2;
  EXPECT_DOUBLE_EQ(mean.total, 5.5);
  EXPECT_DOUBLE_EQ(mean.reconstruction, 11);
  EXPECT_DOUBLE_EQ(mean.kl, 16.5);
  EXPECT_DOUBLE_EQ(mean.attention, 22);
}

TEST(TrainStepTest, OptimizerGivesBackboneAndAttentionTheirOwnLearningRates) {
  MsactModel dut(TinyConfig(Variant::kMsact, 1));
  const auto optimizer = MakeOptimizer(dut, LearningRates{1e-3, 2e-3, 3e-3}, 1e-4);
  const auto& groups = optimizer->param_groups();
  ASSERT_EQ(groups.size(), 3u);
  size_t backbone = 0, attention = 0, trainable = 0;
  for (const auto& item : dut->named_parameters()) {
    if (!item.value().requires_grad()) continue;
    ++trainable;
    backbone += item.key().rfind("backbone.", 0) == 0 ? 1 : 0;
    attention += item.key().rfind("attention.", 0) == 0 ? 1 : 0;
  }
  EXPECT_GT(backbone, 0u);
  EXPECT_GT(attention, 0u);
  EXPECT_EQ(groups[1].params().size(), backbone);
  EXPECT_EQ(groups[2].params().size(), attention);
  EXPECT_EQ(groups[0].params().size() + backbone + attention, trainable);
  const double rates[3] = {1e-3, 2e-3, 3e-3};
  for (size_t g = 0; g < 3; ++g) {
    EXPECT_DOUBLE_EQ(static_cast<const torch::optim::AdamWOptions&>(groups[g].options()).lr(),
                     rates[g]);
  }
  MsactModel act(TinyConfig(Variant::kAct, 1));
  EXPECT_EQ(MakeOptimizer(act, LearningRates{}, 1e-4)->param_groups().size(), 2u);
}

TEST(TrainStepTest, AStepLowersTheLossOnTheSameBatchAndTimesItsPhases) {
  torch::manual_seed(4);
  torch::set_num_threads(1);
  const ModelConfig c = TinyConfig(Variant::kAct, 1);
  MsactModel model(c);
  model->train();
  const auto optimizer = MakeOptimizer(model, LearningRates{1e-3, 1e-3, 1e-3}, 0.0);
  ModelInput input;
  input.qpos = torch::randn({2, c.num_joints});
  input.images = {torch::rand({2, 3, c.image_height_px, c.image_width_px})};
  TrainingTargets targets;
  targets.actions = torch::randn({2, c.chunk_size, c.num_joints});
  targets.is_pad = torch::zeros({2, c.chunk_size}, torch::kBool);
  StepTimings timings;
  const LossValues first = TrainStep(model, *optimizer, input, targets, &timings);
  EXPECT_GT(timings.forward_ms, 0);
  EXPECT_GT(timings.backward_ms, 0);
  LossValues last = first;
  for (int i = 0; i < 20; ++i) last = TrainStep(model, *optimizer, input, targets);
  EXPECT_LT(last.reconstruction, first.reconstruction);
  EXPECT_DOUBLE_EQ(last.attention, 0.0) << "ACT has no attention loss";
}

}  // namespace
}  // namespace msact::policy
