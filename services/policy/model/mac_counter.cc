#include "services/policy/model/mac_counter.h"

#include <ATen/record_function.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace msact::policy {
namespace {

std::atomic<int64_t> g_macs{0};
std::atomic<bool> g_installed{false};
// Counted ops open on this thread: a counted op called by another (convolution_backward's
// im2col path calling _slow_conv2d_backward) is the same arithmetic, counted by the outer one.
thread_local int t_open_counted_ops = 0;

enum class Counted { kNo, kConvolution, kConvolutionBackward, kMm, kAddmm, kBmm, kBaddbmm };

Counted Classify(const char* name) {
  static const std::pair<const char*, Counted> kOps[] = {
      {"aten::convolution", Counted::kConvolution},
      {"aten::thnn_conv2d", Counted::kConvolution},
      {"aten::convolution_backward", Counted::kConvolutionBackward},
      {"aten::_slow_conv2d_backward", Counted::kConvolutionBackward},
      {"aten::mm", Counted::kMm},
      {"aten::addmm", Counted::kAddmm},
      {"aten::bmm", Counted::kBmm},
      {"aten::baddbmm", Counted::kBaddbmm}};
  for (const auto& [op, kind] : kOps) {
    if (std::strcmp(name, op) == 0) return kind;
  }
  return Counted::kNo;
}

const at::Tensor* TensorAt(c10::ArrayRef<const c10::IValue> values, size_t i) {
  return i < values.size() && values[i].isTensor() ? &values[i].toTensor() : nullptr;
}

// A convolution computes, for every output element, one product per weight of its output
// channel.
int64_t WeightsPerOutput(const at::Tensor* weight) {
  return weight != nullptr && weight->dim() > 0 && weight->size(0) > 0
             ? weight->numel() / weight->size(0)
             : 0;
}

// Of a product (.., M, K) x (.., K, N): batch * M * K * N.
int64_t ProductMacs(const at::Tensor* a, const at::Tensor* b) {
  if (a == nullptr || b == nullptr || a->dim() < 2 || b->dim() < 2) return 0;
  return a->numel() * b->size(-1);
}

// A counted op between its start and end. The inputs can be read only at the start, a
// convolution's output only at the end.
struct OpenOp : at::ObserverContext {
  bool outermost = false;
  int64_t macs = 0;                  // known at the start
  int64_t macs_per_output_elem = 0;  // a convolution's, times its output's size at the end
};

std::unique_ptr<at::ObserverContext> OnStart(const at::RecordFunction& fn) {
  const Counted kind = Classify(fn.name());
  if (kind == Counted::kNo) return nullptr;
  auto op = std::make_unique<OpenOp>();
  op->outermost = t_open_counted_ops++ == 0;
  if (!op->outermost) return op;
  const auto inputs = fn.inputs();
  switch (kind) {
    case Counted::kConvolution:
      op->macs_per_output_elem = WeightsPerOutput(TensorAt(inputs, 1));
      break;
    case Counted::kConvolutionBackward: {
      // (grad_output, input, weight, ..., output_mask): d input and d weight each cost as much
      // as the forward.
      const at::Tensor* grad_output = TensorAt(inputs, 0);
      int64_t products = 2;
      if (!inputs.empty() && inputs.back().isList()) {  // bool[3], recorded as a generic list
        const auto bits = inputs.back().toListRef();
        products = 0;
        for (size_t i = 0; i < std::min<size_t>(2, bits.size()); ++i) {
          products += bits[i].isBool() && bits[i].toBool();
        }
      }
      if (grad_output != nullptr) {
        op->macs = products * grad_output->numel() * WeightsPerOutput(TensorAt(inputs, 2));
      }
      break;
    }
    case Counted::kMm:
    case Counted::kBmm:
      op->macs = ProductMacs(TensorAt(inputs, 0), TensorAt(inputs, 1));
      break;
    case Counted::kAddmm:
    case Counted::kBaddbmm:
      op->macs = ProductMacs(TensorAt(inputs, 1), TensorAt(inputs, 2));
      break;
    case Counted::kNo:
      break;
  }
  return op;
}

void OnEnd(const at::RecordFunction& fn, at::ObserverContext* context) {
  auto* op = static_cast<OpenOp*>(context);
  if (op == nullptr) return;
  --t_open_counted_ops;
  if (!op->outermost) return;
  int64_t macs = op->macs;
  const auto& outputs = fn.outputs();
  if (op->macs_per_output_elem > 0 && !outputs.empty() && outputs[0].isTensor()) {
    macs += op->macs_per_output_elem * outputs[0].toTensor().numel();
  }
  g_macs += macs;
}

}  // namespace

MacCounter::MacCounter() {
  if (g_installed.exchange(true)) throw std::logic_error("MacCounter: one at a time");
  g_macs = 0;
  handle_ = at::addGlobalCallback(
      at::RecordFunctionCallback(OnStart, OnEnd)
          .needsInputs(true)
          .needsOutputs(true)
          .scopes({at::RecordScope::FUNCTION, at::RecordScope::BACKWARD_FUNCTION}));
}

MacCounter::~MacCounter() {
  at::removeCallback(handle_);
  g_installed = false;
}

int64_t MacCounter::macs() const { return g_macs.load(); }

}  // namespace msact::policy
