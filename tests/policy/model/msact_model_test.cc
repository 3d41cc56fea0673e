#include "services/policy/model/msact_model.h"

#include <functional>

#include <gtest/gtest.h>

#include "services/policy/model/host_memory.h"
#include "services/policy/model/train_step.h"
#include "tests/policy/model/tiny_model.h"

namespace msact::policy {
namespace {

constexpr int kBatch = 2;

ModelInput RandomInput(const ModelConfig& c) {
  ModelInput input;
  input.qpos = torch::randn({kBatch, c.num_joints});
  for (size_t i = 0; i < c.camera_names.size(); ++i) {
    input.images.push_back(
        torch::randint(0, 256, {kBatch, 3, c.image_height_px, c.image_width_px}, torch::kUInt8));
  }
  return input;
}

// Chunks whose last `num_pad` steps run past the episode end.
TrainingTargets RandomTargets(const ModelConfig& c, int num_pad) {
  TrainingTargets t;
  t.actions = torch::randn({kBatch, c.chunk_size, c.num_joints});
  t.is_pad = (torch::arange(c.chunk_size) >= c.chunk_size - num_pad)
                 .unsqueeze(0)
                 .expand({kBatch, c.chunk_size})
                 .contiguous();
  for (int a = 0; a < c.num_attention_cameras(); ++a) {
    t.future_frames.push_back(torch::rand(
        {kBatch, c.chunk_size, 3, c.attention_image_height_px, c.attention_image_width_px}));
  }
  return t;
}

class MsactModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    torch::manual_seed(3);
  }
};

// The attention module runs a few frames through im2col + BLAS and a large batch through
// oneDNN in channels-last (ForwardSmallConv): both must give the same points. In eval mode the
// batch norms use their running statistics, so the points do not depend on the batch.
TEST_F(MsactModelTest, AttentionPointsAgreeBetweenSmallAndLargeBatches) {
  for (Variant variant : {Variant::kSa, Variant::kMsact}) {
    MsactModel dut(TinyConfig(variant, 1));
    dut->eval();
    torch::NoGradGuard no_grad;
    const ModelConfig& c = dut->config();
    const torch::Tensor frames = torch::randint(
        0, 256, {70, 3, c.attention_image_height_px, c.attention_image_width_px}, torch::kUInt8);
    const torch::Tensor large = dut->ExtractPoints(0, frames);
    const torch::Tensor small = torch::cat({dut->ExtractPoints(0, frames.slice(0, 0, 35)),
                                            dut->ExtractPoints(0, frames.slice(0, 35))});
    EXPECT_LT((large - small).abs().max().item<double>(), 1e-4) << ToString(variant);
  }
}

TEST_F(MsactModelTest, HeadsHaveTheirShapesForOneAndFourCameras) {
  for (Variant variant : {Variant::kAct, Variant::kSa, Variant::kMsact}) {
    for (int cameras : {1, 4}) {
      SCOPED_TRACE(ToString(variant) + " with " + std::to_string(cameras) + " cameras");
      const ModelConfig c = TinyConfig(variant, cameras);
      MsactModel dut(c);
      const int expected_attention = variant == Variant::kAct ? 0 : (cameras == 1 ? 1 : 2);
      ASSERT_EQ(c.num_attention_cameras(), expected_attention);
      for (bool training : {true, false}) {
        dut->train(training);
        const TrainingTargets targets = RandomTargets(c, 2);
        const ModelOutput out = dut->Forward(RandomInput(c), training ? &targets : nullptr);
        EXPECT_EQ(out.actions.sizes(), torch::IntArrayRef({kBatch, c.chunk_size, c.num_joints}));
        ASSERT_EQ(static_cast<int>(out.current_points.size()), expected_attention);
        ASSERT_EQ(static_cast<int>(out.future_points.size()), expected_attention);
        for (int a = 0; a < expected_attention; ++a) {
          EXPECT_EQ(out.current_points[a].sizes(), torch::IntArrayRef({kBatch, c.num_points, 2}));
          EXPECT_EQ(out.future_points[a].sizes(),
                    torch::IntArrayRef({kBatch, c.chunk_size, c.num_points, 2}));
          EXPECT_GE(out.current_points[a].min().item<float>(), 0.0f);
          EXPECT_LE(out.current_points[a].max().item<float>(), 1.0f);
        }
        EXPECT_EQ(out.mu.defined(), training);
        if (training) {
          EXPECT_EQ(out.mu.sizes(), torch::IntArrayRef({kBatch, c.latent_dim}));
        }
      }
    }
  }
}

TEST_F(MsactModelTest, RejectsInputsThatDisagreeWithTheConfig) {
  const ModelConfig c = TinyConfig(Variant::kMsact, 1);
  MsactModel dut(c);
  ModelInput input = RandomInput(c);
  input.images[0] = torch::zeros({kBatch, 3, 32, 32}, torch::kUInt8);
  EXPECT_THROW(dut->Forward(input), std::invalid_argument);
  input = RandomInput(c);
  input.images.push_back(input.images[0]);
  EXPECT_THROW(dut->Forward(input), std::invalid_argument);
}

TEST_F(MsactModelTest, MaskingExcludesPaddedStepsFromBothLosses) {
  const ModelConfig c = TinyConfig(Variant::kMsact, 1);
  MsactModel dut(c);
  dut->eval();  // fixed BN statistics: the attention targets do not depend on the batch
  const TrainingTargets targets = RandomTargets(c, 2);
  ModelOutput out;
  out.actions = torch::randn({kBatch, c.chunk_size, c.num_joints}).set_requires_grad(true);
  out.future_points = {
      torch::rand({kBatch, c.chunk_size, c.num_points, 2}).set_requires_grad(true)};
  const LossTerms base = dut->ComputeLoss(out, targets);
  (base.reconstruction + base.attention).backward();
  const torch::Tensor pad = targets.is_pad[0];
  for (int64_t k = 0; k < c.chunk_size; ++k) {
    const bool padded = pad[k].item<bool>();
    EXPECT_EQ(
        out.actions.grad().index({torch::indexing::Slice(), k}).abs().sum().item<float>() == 0,
        padded)
        << "step " << k;
    EXPECT_EQ(out.future_points[0]
                      .grad()
                      .index({torch::indexing::Slice(), k})
                      .abs()
                      .sum()
                      .item<float>() == 0,
              padded)
        << "step " << k;
  }
  // Changing padded predictions changes neither loss; changing a valid one changes both.
  ModelOutput changed;
  changed.actions = out.actions.detach().clone();
  changed.future_points = {out.future_points[0].detach().clone()};
  changed.actions.index_put_({torch::indexing::Slice(), c.chunk_size - 1}, 100.0);
  changed.future_points[0].index_put_({torch::indexing::Slice(), c.chunk_size - 1}, 100.0);
  LossTerms after = dut->ComputeLoss(changed, targets);
  EXPECT_FLOAT_EQ(after.reconstruction.item<float>(), base.reconstruction.item<float>());
  EXPECT_FLOAT_EQ(after.attention.item<float>(), base.attention.item<float>());
  changed.actions.index_put_({torch::indexing::Slice(), 0}, 100.0);
  changed.future_points[0].index_put_({torch::indexing::Slice(), 0}, 100.0);
  after = dut->ComputeLoss(changed, targets);
  EXPECT_GT(after.reconstruction.item<float>(), base.reconstruction.item<float>() + 1);
  EXPECT_GT(after.attention.item<float>(), base.attention.item<float>() + 1);
}

// Sum of |grad| over the parameters of attention module 0.
double AttentionGradNorm(MsactModel& model) {
  double sum = 0;
  for (const auto& item : model->named_parameters()) {
    if (item.key().rfind("attention.0.", 0) == 0 && item.value().grad().defined()) {
      sum += item.value().grad().abs().sum().item<double>();
    }
  }
  return sum;
}

TEST_F(MsactModelTest, GradientsReachTheAttentionModuleThroughBothLosses) {
  for (Variant variant : {Variant::kSa, Variant::kMsact}) {
    SCOPED_TRACE(ToString(variant));
    const ModelConfig c = TinyConfig(variant, 1);
    MsactModel dut(c);
    dut->train();
    const ModelInput input = RandomInput(c);
    const TrainingTargets targets = RandomTargets(c, 1);
    LossTerms loss = dut->ComputeLoss(dut->Forward(input, &targets), targets);
    loss.attention.backward();
    EXPECT_GT(AttentionGradNorm(dut), 0.0) << "through L_att";
    dut->zero_grad();
    loss = dut->ComputeLoss(dut->Forward(input, &targets), targets);
    loss.reconstruction.backward();
    EXPECT_GT(AttentionGradNorm(dut), 0.0) << "through L_rec";
    // The key projection (MSA only) is reached too.
    if (variant == Variant::kMsact) {
      EXPECT_GT(
          dut->named_parameters()["attention.0.key_proj.weight"].grad().abs().sum().item<double>(),
          0.0);
    }
  }
}

TEST_F(MsactModelTest, ActVariantHasNoAttentionLoss) {
  const ModelConfig c = TinyConfig(Variant::kAct, 1);
  MsactModel dut(c);
  const TrainingTargets targets = RandomTargets(c, 0);
  const LossTerms loss = dut->ComputeLoss(dut->Forward(RandomInput(c), &targets), targets);
  EXPECT_EQ(loss.attention.item<float>(), 0.0f);
  EXPECT_NEAR(loss.total.item<float>(),
              loss.reconstruction.item<float>() + c.kl_weight * loss.kl.item<float>(), 1e-5);
  for (const auto& item : dut->named_parameters()) {
    EXPECT_NE(item.key().rfind("attention.", 0), 0u) << item.key();
  }
}

TEST_F(MsactModelTest, ModalityIntensityDividesTheDecodersAttentionAmongItsInputs) {
  for (Variant variant : {Variant::kAct, Variant::kMsact}) {
    for (int cameras : {1, 2}) {
      SCOPED_TRACE(ToString(variant) + " with " + std::to_string(cameras) + " cameras");
      const ModelConfig c = TinyConfig(variant, cameras);
      MsactModel dut(c);
      dut->train();
      const TrainingTargets targets = RandomTargets(c, 0);
      EXPECT_FALSE(dut->Forward(RandomInput(c), &targets).modality_intensity.defined());
      dut->eval();
      torch::NoGradGuard no_grad;
      const ModelOutput out = dut->Forward(RandomInput(c));
      const std::vector<std::string> names = ModalityNames(c);
      ASSERT_EQ(out.modality_intensity.sizes(),
                torch::IntArrayRef({kBatch, static_cast<int64_t>(names.size())}));
      ASSERT_EQ(out.modality_token_counts.size(), names.size());
      EXPECT_EQ(names.front(), "latent");
      EXPECT_EQ(names.back(), "camera");
      EXPECT_EQ(out.modality_token_counts[0], 1);
      EXPECT_EQ(out.modality_token_counts[1], 1);
      if (variant == Variant::kMsact) {
        EXPECT_EQ(out.modality_token_counts[2], c.num_attention_cameras() * c.num_points);
      }
      // Each query's weights sum to 1 over all tokens: sum_m I_m |T_m| = 1 per sample.
      for (int64_t i = 0; i < kBatch; ++i) {
        double total = 0;
        for (size_t m = 0; m < names.size(); ++m) {
          const double intensity =
              out.modality_intensity[i][static_cast<int64_t>(m)].item<double>();
          EXPECT_GE(intensity, 0);
          total += intensity * static_cast<double>(out.modality_token_counts[m]);
        }
        EXPECT_NEAR(total, 1.0, 1e-4);
      }
    }
  }
}

TEST_F(MsactModelTest, WithoutAttentionLossTheFutureFramesAreNotUsed) {
  ModelConfig c = TinyConfig(Variant::kMsact, 1);
  c.attention_loss_weight = 0;
  MsactModel dut(c);
  dut->train();
  TrainingTargets targets = RandomTargets(c, 0);
  targets.future_frames.clear();  // would be rejected if they were read
  const ModelOutput out = dut->Forward(RandomInput(c), &targets);
  const LossTerms loss = dut->ComputeLoss(out, targets);
  EXPECT_EQ(loss.attention.item<float>(), 0.0f);
  EXPECT_GT(loss.total.item<float>(), 0.0f);
}

// With attention_target_stride s, L_att is the masked L1 at future steps 0, s, 2s, ...: the
// points re-extracted from those frames only, against the predictions for those steps.
TEST_F(MsactModelTest, AttentionTargetStrideComparesEverySthFutureStep) {
  ModelConfig c = TinyConfig(Variant::kMsact, 1);
  c.attention_target_stride = 4;  // K = 6: steps 0 and 4
  MsactModel dut(c);
  dut->train();
  const TrainingTargets targets = RandomTargets(c, 1);  // step 5 padded
  const ModelOutput out = dut->Forward(RandomInput(c), &targets);
  const LossTerms loss = dut->ComputeLoss(out, targets);

  using torch::indexing::Slice;
  const torch::Tensor frames = targets.future_frames[0].index({Slice(), Slice(0, 6, 4)});
  ASSERT_EQ(frames.size(1), 2);
  const torch::Tensor target =
      dut->ExtractPoints(0, frames.flatten(0, 1)).view({kBatch, 2, c.num_points, 2});
  const torch::Tensor predicted = out.future_points[0].index({Slice(), Slice(0, 6, 4)});
  const torch::Tensor expected = (predicted - target).abs().mean();  // no padded step among them
  EXPECT_NEAR(loss.attention.item<double>(), expected.item<double>(), 1e-6);

  c.attention_target_stride = 1;
  MsactModel all_steps(c);
  torch::NoGradGuard no_grad;
  for (auto& p : all_steps->named_parameters()) p.value().copy_(dut->named_parameters()[p.key()]);
  all_steps->train();
  EXPECT_GT(std::abs(all_steps->ComputeLoss(out, targets).attention.item<double>() -
                     loss.attention.item<double>()),
            1e-4);
}

// One training step's forward, loss and backward; the CVAE's z drawn from `seed`.
LossValues StepGradients(MsactModel& model, const ModelInput& input, const TrainingTargets& targets,
                         uint64_t seed) {
  model->train();
  model->zero_grad();
  torch::manual_seed(seed);
  const ModelOutput out = model->Forward(input, &targets);
  EXPECT_EQ(out.attention_targets.empty(), !model->config().recompute_attention_targets);
  const LossTerms loss = model->ComputeLoss(out, targets);
  model->Backward(loss, out, targets);
  return ToValues(loss);
}

// Recomputing the L_att targets in the backward is exact: the same losses, the same gradient
// of every parameter and the same batch-norm statistics as holding their graph.
TEST_F(MsactModelTest, RecomputedAttentionTargetsGiveTheSameLossGradientsAndStatistics) {
  for (Variant variant : {Variant::kMsact, Variant::kSa}) {
    ModelConfig c = TinyConfig(variant, 1);
    MsactModel held(c);
    c.recompute_attention_targets = true;
    MsactModel recomputed(c);
    {
      torch::NoGradGuard no_grad;
      for (auto& p : recomputed->named_parameters())
        p.value().copy_(held->named_parameters()[p.key()]);
    }
    const ModelInput input = RandomInput(c);
    const TrainingTargets targets = RandomTargets(c, 1);
    const LossValues held_loss = StepGradients(held, input, targets, 7);
    const LossValues recomputed_loss = StepGradients(recomputed, input, targets, 7);
    EXPECT_NEAR(recomputed_loss.total, held_loss.total, 1e-6) << ToString(variant);
    EXPECT_GT(recomputed_loss.attention, 0) << ToString(variant);

    const auto held_parameters = held->named_parameters();
    for (const auto& p : recomputed->named_parameters()) {
      if (!p.value().requires_grad()) continue;  // the backbone's frozen stem
      const torch::Tensor& expected = held_parameters[p.key()].grad();
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_TRUE(torch::allclose(p.value().grad(), expected, 1e-4, 1e-7))
          << ToString(variant) << " " << p.key() << ": max difference "
          << (p.value().grad() - expected).abs().max().item<double>();
    }
    const auto held_buffers = held->named_buffers();
    for (const auto& buffer : recomputed->named_buffers()) {
      EXPECT_TRUE(torch::allclose(buffer.value(), held_buffers[buffer.key()]))
          << ToString(variant) << " " << buffer.key();
    }
  }
}

// What recomputing is for: the targets' activations are no longer held while the backbone's
// and the transformer's are. So a recomputed step peaks at the larger of its two phases: the
// rest of the step (as with stop-gradient targets, which keep nothing) and the targets' pass
// with its graph alone; held, it peaks higher than both.
TEST_F(MsactModelTest, RecomputedAttentionTargetsLowerTheStepsPeakTensorMemory) {
  TensorMemoryMeter::Install();
  ModelConfig c = TinyConfig(Variant::kMsact, 1);
  c.image_height_px = 128;  // the backbone's activations comparable with the targets'
  c.image_width_px = 192;
  const ModelInput input = RandomInput(c);
  const TrainingTargets targets = RandomTargets(c, 0);
  // [MiB] the most tensor memory `work` has alive at once, beyond what was alive before.
  const auto peak_mb = [](const std::function<void()>& work) {
    TensorMemoryMeter::ResetPeak();
    const double before_mb = TensorMemoryMeter::CurrentMb();
    work();
    return TensorMemoryMeter::PeakMb() - before_mb;
  };
  const auto step_peak_mb = [&](bool recompute, bool detach) {
    ModelConfig config = c;
    config.recompute_attention_targets = recompute;
    config.detach_attention_targets = detach;
    MsactModel model(config);
    StepGradients(model, input, targets, 7);  // allocates every gradient once
    return peak_mb([&] { StepGradients(model, input, targets, 7); });
  };
  const double held_mb = step_peak_mb(false, false);
  const double recomputed_mb = step_peak_mb(true, false);
  const double rest_mb = step_peak_mb(false, true);
  MsactModel model(c);
  model->train();
  const torch::Tensor frames = targets.future_frames[0].flatten(0, 1);
  model->ExtractPoints(0, frames).sum().backward();  // allocates every gradient once
  const double pass_mb = peak_mb([&] { model->ExtractPoints(0, frames).sum().backward(); });

  const std::string figures = "step peak " + std::to_string(held_mb) + " MiB held, " +
                              std::to_string(recomputed_mb) + " recomputed, " +
                              std::to_string(rest_mb) + " without the targets' graph; their " +
                              "pass alone " + std::to_string(pass_mb);
  EXPECT_LT(recomputed_mb, 1.02 * std::max(rest_mb, pass_mb) + 0.02) << figures;
  EXPECT_GT(held_mb, 1.02 * recomputed_mb + 0.02) << figures;
}

TEST_F(MsactModelTest, InferenceIsDeterministicAndIgnoresTheCvae) {
  const ModelConfig c = TinyConfig(Variant::kMsact, 1);
  MsactModel dut(c);
  dut->eval();
  torch::NoGradGuard no_grad;
  const ModelInput input = RandomInput(c);
  const TrainingTargets targets = RandomTargets(c, 0);
  const ModelOutput a = dut->Forward(input);
  const ModelOutput b = dut->Forward(input, &targets);  // eval mode: z = 0 regardless
  EXPECT_TRUE(torch::equal(a.actions, b.actions));
  EXPECT_FALSE(b.mu.defined());
}

}  // namespace
}  // namespace msact::policy
