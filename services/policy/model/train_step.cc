#include "services/policy/model/train_step.h"

#include <chrono>

#include <torch/cuda.h>

namespace msact::policy {

std::unique_ptr<torch::optim::AdamW> MakeOptimizer(MsactModel& model, const LearningRates& lr,
                                                   double weight_decay) {
  std::vector<torch::Tensor> rest, backbone, attention;
  for (auto& item : model->named_parameters()) {
    if (!item.value().requires_grad()) continue;
    const std::string& name = item.key();
    if (name.rfind("backbone.", 0) == 0) {
      backbone.push_back(item.value());
    } else if (name.rfind("attention.", 0) == 0) {
      attention.push_back(item.value());
    } else {
      rest.push_back(item.value());
    }
  }
  using torch::optim::AdamWOptions;
  const auto options = [&](double rate) {
    return std::make_unique<AdamWOptions>(AdamWOptions(rate).weight_decay(weight_decay));
  };
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(rest, options(lr.main));
  groups.emplace_back(backbone, options(lr.backbone));
  if (!attention.empty()) groups.emplace_back(attention, options(lr.attention));
  return std::make_unique<torch::optim::AdamW>(std::move(groups),
                                               AdamWOptions(lr.main).weight_decay(weight_decay));
}

LossValues ToValues(const LossTerms& terms) {
  return {terms.total.item<double>(), terms.reconstruction.item<double>(), terms.kl.item<double>(),
          terms.attention.item<double>()};
}

LossValues TrainStep(MsactModel& model, torch::optim::Optimizer& optimizer, const ModelInput& input,
                     const TrainingTargets& targets, StepTimings* timings) {
  const bool cuda = input.qpos.is_cuda();
  auto start = std::chrono::steady_clock::now();
  auto lap_ms = [&] {
    if (cuda) torch::cuda::synchronize();
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - start).count();
    start = now;
    return ms;
  };
  optimizer.zero_grad();
  const double zero_ms = timings ? lap_ms() : 0;
  const ModelOutput output = model->Forward(input, &targets);
  const LossTerms loss = model->ComputeLoss(output, targets);
  if (timings) timings->forward_ms = lap_ms();
  model->Backward(loss, output, targets);
  if (timings) timings->backward_ms = lap_ms();
  optimizer.step();
  if (timings) timings->optimizer_ms = zero_ms + lap_ms();
  return ToValues(loss);
}

}  // namespace msact::policy
