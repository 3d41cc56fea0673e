#pragma once

#include <string>

#include <torch/torch.h>

namespace msact::policy {

/// Arithmetic of a model's matrix products and convolutions during a forward pass (training or
/// inference). LibTorch's autocast casts the inputs of its lower-precision operations (linear,
/// matmul, conv2d, bmm, ...); their outputs carry the lower precision into the operations after
/// them, up to the places where the model returns to float32: the attention modules' map, its
/// normalisation and soft-argmax (spatial_attention.cc), and on CPU the CVAE encoder. Weights,
/// optimizer state and losses stay float32.
/// - kFloat32: no autocast (the default, bit-identical to a model without this setting).
/// - kBfloat16: autocast to bfloat16 (CPUs with AVX-512 BF16 / AMX, and CUDA GPUs).
/// - kFloat16: autocast to float16 (CUDA only).
enum class Precision { kFloat32, kBfloat16, kFloat16 };

/// "fp32", "bf16" or "fp16".
std::string ToString(Precision precision);
/// Inverse of ToString. @throws PolicyConfigError for any other name.
Precision ParsePrecision(const std::string& name);

/// Why `precision` runs far slower than fp32 on `device`, or "" where nothing says so: bf16 on
/// an x86-64 CPU without AVX-512 BF16, where LibTorch converts every bfloat16 operand in
/// software (the experiment protocol's MSACT training step took about 25 s there against about
/// 0.6 s on a CPU with it). For a warning at start-up: the run still does what it was asked.
std::string PrecisionSlowdownWarning(Precision precision, const torch::Device& device);

/// Turns autocast on for `device`'s type at `precision` for the scope's lifetime and restores
/// the previous state after (so scopes nest). kFloat32 does nothing. Autocast state is per thread:
/// create the scope on the thread that runs the model.
/// @throws PolicyConfigError for kFloat16 on a CPU.
class AutocastScope {
 public:
  AutocastScope(Precision precision, const torch::Device& device);
  ~AutocastScope();
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;

 private:
  bool active_ = false;
  bool cuda_ = false;
  bool was_enabled_ = false;
  at::ScalarType previous_dtype_ = at::kFloat;
};

}  // namespace msact::policy
