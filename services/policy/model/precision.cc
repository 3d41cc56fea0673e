#include "services/policy/model/precision.h"

#include <ATen/autocast_mode.h>
#include <torch/version.h>

#include "services/policy/model/model_config.h"

// LibTorch 2.4 replaced the per-device autocast functions with ones taking the device type and
// marked the old ones deprecated; this project builds against Debian's 1.13 and a GPU host's 2.x.
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
#define MSACT_AUTOCAST_BY_DEVICE_TYPE 1
#endif

namespace msact::policy {
namespace {

bool IsEnabled(bool cuda) {
#ifdef MSACT_AUTOCAST_BY_DEVICE_TYPE
  return at::autocast::is_autocast_enabled(cuda ? at::kCUDA : at::kCPU);
#else
  return cuda ? at::autocast::is_enabled() : at::autocast::is_cpu_enabled();
#endif
}

at::ScalarType Dtype(bool cuda) {
#ifdef MSACT_AUTOCAST_BY_DEVICE_TYPE
  return at::autocast::get_autocast_dtype(cuda ? at::kCUDA : at::kCPU);
#else
  return cuda ? at::autocast::get_autocast_gpu_dtype() : at::autocast::get_autocast_cpu_dtype();
#endif
}

void Set(bool cuda, bool enabled, at::ScalarType dtype) {
#ifdef MSACT_AUTOCAST_BY_DEVICE_TYPE
  at::autocast::set_autocast_enabled(cuda ? at::kCUDA : at::kCPU, enabled);
  at::autocast::set_autocast_dtype(cuda ? at::kCUDA : at::kCPU, dtype);
#else
  if (cuda) {
    at::autocast::set_enabled(enabled);
    at::autocast::set_autocast_gpu_dtype(dtype);
  } else {
    at::autocast::set_cpu_enabled(enabled);
    at::autocast::set_autocast_cpu_dtype(dtype);
  }
#endif
}

}  // namespace

std::string ToString(Precision precision) {
  switch (precision) {
    case Precision::kFloat32:
      return "fp32";
    case Precision::kBfloat16:
      return "bf16";
    case Precision::kFloat16:
      return "fp16";
  }
  return "fp32";
}

Precision ParsePrecision(const std::string& name) {
  for (Precision p : {Precision::kFloat32, Precision::kBfloat16, Precision::kFloat16}) {
    if (ToString(p) == name) return p;
  }
  throw PolicyConfigError("unknown precision '" + name + "' (fp32 | bf16 | fp16)");
}

std::string PrecisionSlowdownWarning(Precision precision, const torch::Device& device) {
  if (precision != Precision::kBfloat16 || !device.is_cpu()) return "";
#if defined(__x86_64__) && defined(__GNUC__)
  if (!__builtin_cpu_supports("avx512bf16")) {
    return "precision bf16 on a CPU without AVX-512 BF16 (no avx512_bf16 in lscpu's flags): "
           "bfloat16 runs emulated, many times slower than fp32; use --precision fp32 here";
  }
#endif
  return "";
}

AutocastScope::AutocastScope(Precision precision, const torch::Device& device)
    : cuda_(device.is_cuda()) {
  if (precision == Precision::kFloat32) return;
  if (precision == Precision::kFloat16 && !cuda_) {
    throw PolicyConfigError("precision fp16 needs a CUDA device; use bf16 on a CPU");
  }
  was_enabled_ = IsEnabled(cuda_);
  previous_dtype_ = Dtype(cuda_);
  Set(cuda_, true, precision == Precision::kBfloat16 ? at::kBFloat16 : at::kHalf);
  at::autocast::increment_nesting();
  active_ = true;
}

AutocastScope::~AutocastScope() {
  if (!active_) return;
  // The cast weights are cached for the outermost scope's duration only.
  if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
  Set(cuda_, was_enabled_, previous_dtype_);
}

}  // namespace msact::policy
