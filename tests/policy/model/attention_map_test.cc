#include "services/policy/model/attention_map.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace msact::policy {
namespace {

using PointsFn = std::function<torch::Tensor(const AttentionMapFactors&, const AttentionMapNorm&)>;

// Random factors of an MSA map (a key's RGB input and 1x1 convolution, and three stride-2
// queries) or an SA map (one query), a
// normalisation, and everything one evaluation of them gives: points, gradients of a random
// weighting of the points, and the running statistics after it.
struct MapCase {
  MapCase(bool with_key, QueryResize resize, bool training, double temperature) {
    torch::manual_seed(11);
    constexpr int64_t kFrames = 5, kChannels = 3, kHeight = 16, kWidth = 24;
    if (with_key) {
      factors.key_input = torch::randn({kFrames, 3, kHeight, kWidth});
      factors.key_weight = torch::randn({kChannels, 3, 1, 1});
      factors.key_bias = torch::randn({kChannels});
      for (int64_t shrink : {2, 4, 8}) {
        factors.queries.push_back(
            torch::randn({kFrames, kChannels, kHeight / shrink, kWidth / shrink}));
      }
      factors.scale = 1.0 / (3 * std::sqrt(kHeight * kWidth));
    } else {
      factors.queries.push_back(torch::randn({kFrames, kChannels, kHeight, kWidth}));
    }
    factors.resize = resize;
    norm.weight = torch::rand({kChannels}) + 0.5;
    norm.bias = torch::randn({kChannels});
    norm.running_mean = torch::randn({kChannels}) * 0.1;
    norm.running_var = torch::rand({kChannels}) + 0.5;
    norm.training = training;
    norm.temperature = temperature;
    point_weights = torch::randn({kFrames, kChannels, 2});
  }

  // Evaluates `points_fn` on copies of the factors and norm in `dtype`; the key's input in
  // `input_format`, and with a gradient unless `input_constant` (as the images the model sees).
  void Run(const PointsFn& points_fn, torch::ScalarType dtype,
           at::MemoryFormat input_format = at::MemoryFormat::Contiguous,
           bool input_constant = false) {
    AttentionMapFactors f = factors;
    auto leaf = [dtype](const torch::Tensor& t) {
      return t.to(dtype).detach().set_requires_grad(true);
    };
    if (f.has_key()) {
      f.key_input = f.key_input.to(dtype)
                        .contiguous(input_format)
                        .detach()
                        .set_requires_grad(!input_constant);
      f.key_weight = leaf(f.key_weight);
      f.key_bias = leaf(f.key_bias);
    }
    for (auto& q : f.queries) q = leaf(q);
    AttentionMapNorm n = norm;
    n.weight = leaf(n.weight);
    n.bias = leaf(n.bias);
    n.running_mean = n.running_mean.to(dtype).clone();
    n.running_var = n.running_var.to(dtype).clone();
    points = points_fn(f, n);
    (points * point_weights.to(dtype)).sum().backward();
    grads.clear();
    if (f.has_key()) {
      for (const torch::Tensor* t : {&f.key_input, &f.key_weight, &f.key_bias}) {
        grads.push_back(t->grad());
      }
    }
    for (auto& q : f.queries) grads.push_back(q.grad());
    grads.push_back(n.weight.grad());
    grads.push_back(n.bias.grad());
    running = {n.running_mean, n.running_var};
  }

  AttentionMapFactors factors;
  AttentionMapNorm norm;
  torch::Tensor point_weights;
  torch::Tensor points;
  std::vector<torch::Tensor> grads, running;
};

// Largest |a - b| relative to the largest |b|.
double RelativeError(const torch::Tensor& a, const torch::Tensor& b) {
  const torch::Tensor b64 = b.to(torch::kFloat64);
  return ((a.to(torch::kFloat64) - b64).abs().max() / b64.abs().max().clamp_min(1e-30))
      .item<double>();
}

// The fused kernel (float32) against the ATen composition in float64: points, the gradients of
// the key's input, weight and bias, every query, the normalisation's weight and bias, and the
// running statistics.
void ExpectFusedMatchesComposed(bool with_key, QueryResize resize, bool training,
                                double temperature) {
  const std::string label = std::string(with_key ? "msa" : "sa") + " " + ToString(resize) +
                            (training ? " training" : " eval") +
                            " T=" + std::to_string(temperature);
  MapCase fused(with_key, resize, training, temperature);
  fused.Run(FusedAttentionPoints, torch::kFloat32);
  MapCase composed(with_key, resize, training, temperature);
  composed.Run(ComposedAttentionPoints, torch::kFloat64);

  EXPECT_EQ(fused.points.scalar_type(), torch::kFloat32) << label;
  EXPECT_LT(RelativeError(fused.points, composed.points), 1e-5) << label;
  ASSERT_EQ(fused.grads.size(), composed.grads.size()) << label;
  const size_t bias = fused.grads.size() - 1;
  for (size_t i = 0; i < bias; ++i) {
    ASSERT_TRUE(fused.grads[i].defined()) << label << " gradient " << i;
    EXPECT_LT(RelativeError(fused.grads[i], composed.grads[i]), 1e-4) << label << " gradient " << i;
  }
  // The softmax ignores a constant added to a map, so the bias gradient is zero: to rounding,
  // next to the weight's.
  ASSERT_TRUE(fused.grads[bias].defined()) << label;
  EXPECT_LT(fused.grads[bias].abs().max().item<double>(),
            1e-3 * composed.grads[bias - 1].abs().max().item<double>())
      << label << " " << fused.grads[bias];
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_LT(RelativeError(fused.running[i], composed.running[i]), 1e-5) << label << " stat " << i;
  }
  if (training) {
    EXPECT_FALSE(torch::allclose(fused.running[0], fused.norm.running_mean)) << label;
  } else {
    EXPECT_TRUE(torch::equal(fused.running[0], fused.norm.running_mean.to(torch::kFloat32)))
        << label;
  }
}

TEST(AttentionMapTest, FusedKernelMatchesTheComposedOpsForMsaMaps) {
  for (QueryResize resize : {QueryResize::kBilinear, QueryResize::kNearest}) {
    for (bool training : {true, false}) ExpectFusedMatchesComposed(true, resize, training, 0.5);
  }
}

TEST(AttentionMapTest, FusedKernelMatchesTheComposedOpsForSaMaps) {
  for (bool training : {true, false}) {
    ExpectFusedMatchesComposed(false, QueryResize::kBilinear, training, 0.5);
  }
}

// At the paper's T = 0.001 the softmax is nearly one-hot: the points must still agree (the
// logits span thousands, and both evaluations subtract the maximum).
TEST(AttentionMapTest, FusedKernelMatchesAtThePapersTemperature) {
  MapCase fused(true, QueryResize::kBilinear, true, 0.001);
  MapCase composed(true, QueryResize::kBilinear, true, 0.001);
  torch::NoGradGuard no_grad;
  const torch::Tensor dut = FusedAttentionPoints(fused.factors, fused.norm);
  AttentionMapFactors f64 = composed.factors;
  for (torch::Tensor* t : {&f64.key_input, &f64.key_weight, &f64.key_bias}) {
    *t = t->to(torch::kFloat64);
  }
  for (auto& q : f64.queries) q = q.to(torch::kFloat64);
  AttentionMapNorm n64 = composed.norm;
  for (torch::Tensor* t : {&n64.weight, &n64.bias, &n64.running_mean, &n64.running_var}) {
    *t = t->to(torch::kFloat64);
  }
  const torch::Tensor reference = ComposedAttentionPoints(f64, n64);
  EXPECT_TRUE(torch::isfinite(dut).all().item<bool>());
  EXPECT_LT(RelativeError(dut, reference), 1e-4) << (dut - reference).abs().max();
  EXPECT_FALSE(dut.requires_grad());
}

// The model hands the key's input over channels-last (for oneDNN) and without a gradient: the
// kernel reads it in place, and the key's weight and bias get the same gradients.
TEST(AttentionMapTest, FusedKernelReadsAChannelsLastKeyInputWithoutAGradient) {
  MapCase channels_first(true, QueryResize::kBilinear, true, 0.5);
  channels_first.Run(FusedAttentionPoints, torch::kFloat32);
  MapCase channels_last(true, QueryResize::kBilinear, true, 0.5);
  channels_last.Run(FusedAttentionPoints, torch::kFloat32, at::MemoryFormat::ChannelsLast, true);
  EXPECT_LT(RelativeError(channels_last.points, channels_first.points), 1e-6);
  ASSERT_EQ(channels_last.grads.size(), channels_first.grads.size());
  EXPECT_FALSE(channels_last.grads[0].defined());  // the input's
  for (size_t i = 1; i < channels_last.grads.size(); ++i) {
    EXPECT_LT(RelativeError(channels_last.grads[i], channels_first.grads[i]), 1e-5) << i;
  }
}

TEST(AttentionMapTest, FusedKernelRejectsFactorsThatDoNotFit) {
  MapCase bad(true, QueryResize::kBilinear, true, 0.5);
  bad.factors.queries[1] = torch::randn({4, 3, 8, 12});  // 4 frames, the key has 5
  EXPECT_THROW(FusedAttentionPoints(bad.factors, bad.norm), c10::Error);
  MapCase bad_key(true, QueryResize::kBilinear, true, 0.5);
  bad_key.factors.key_weight = torch::randn({3, 2, 1, 1});  // 2 input channels, the input has 3
  EXPECT_THROW(FusedAttentionPoints(bad_key.factors, bad_key.norm), c10::Error);
  MapCase two_without_key(false, QueryResize::kBilinear, true, 0.5);
  two_without_key.factors.queries.push_back(two_without_key.factors.queries[0]);
  EXPECT_THROW(FusedAttentionPoints(two_without_key.factors, two_without_key.norm), c10::Error);
}

}  // namespace
}  // namespace msact::policy
