#pragma once
// One optimisation step of the policy and the optimizer it uses.

#include <memory>

#include <torch/torch.h>

#include "services/policy/model/msact_model.h"

namespace msact::policy {

/// Learning rates of MakeOptimizer's parameter groups. The paper trains everything at 1e-5.
struct LearningRates {
  double main = 1e-5;      ///< transformer, CVAE encoder, projections and heads
  double backbone = 1e-5;  ///< ResNet18 layer2..4
  /// The attention-point modules. Their soft-argmax at T = 0.001 passes gradient through a few
  /// near-tied pixels only; Adam scales those small, noisy gradients up to full-size steps, so at
  /// a high learning rate the points random-walk off what they found. On the synthetic scene at
  /// main = 1e-3 the points held on the object with attention = 1e-4 and were lost with 1e-3.
  double attention = 1e-5;
};

/// AdamW over the trainable parameters in three groups, in this order: the rest (main), the
/// backbone's, and the attention modules' (that group only when the variant has any).
std::unique_ptr<torch::optim::AdamW> MakeOptimizer(MsactModel& model, const LearningRates& lr,
                                                   double weight_decay);

/// Plain values of one step's losses (for logs and CSV).
struct LossValues {
  double total = 0, reconstruction = 0, kl = 0, attention = 0;

  /// Field-wise sum and quotient: means over steps or batches.
  LossValues& operator+=(const LossValues& other) {
    total += other.total;
    reconstruction += other.reconstruction;
    kl += other.kl;
    attention += other.attention;
    return *this;
  }
  LossValues operator/(double n) const {
    return {total / n, reconstruction / n, kl / n, attention / n};
  }
};
LossValues ToValues(const LossTerms& terms);

/// Wall time of TrainStep's phases [ms]: forward (with the loss), backward, optimizer step
/// (with zero grad). On CUDA each phase ends with a device synchronisation.
struct StepTimings {
  double forward_ms = 0, backward_ms = 0, optimizer_ms = 0;
};

/// One optimisation step: zero grad, forward with targets, loss, backward, step. The model must
/// be in train mode. With `timings`, records the time of each phase there.
LossValues TrainStep(MsactModel& model, torch::optim::Optimizer& optimizer, const ModelInput& input,
                     const TrainingTargets& targets, StepTimings* timings = nullptr);

}  // namespace msact::policy
