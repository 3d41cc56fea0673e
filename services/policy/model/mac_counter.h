#pragma once
// Counting the arithmetic LibTorch runs: what the benchmark compares a variant's step with.

#include <cstdint>

namespace msact::policy {

/// While alive, counts the multiply-accumulates of every matrix product (mm, addmm, bmm,
/// baddbmm) and convolution (forward and backward, oneDNN and im2col paths) that LibTorch
/// dispatches in this process, from the ops' input and output shapes, each op counted once
/// however it is nested. Elementwise ops, normalisations and softmax are not counted: they are
/// memory-bound, and their arithmetic is negligible beside these. One counter at a time (it
/// installs a global observer); not itself thread-safe to construct.
class MacCounter {
 public:
  MacCounter();
  ~MacCounter();
  MacCounter(const MacCounter&) = delete;
  MacCounter& operator=(const MacCounter&) = delete;

  /// Multiply-accumulates counted since construction (1 MAC = 2 FLOP).
  int64_t macs() const;

 private:
  uint64_t handle_;
};

}  // namespace msact::policy
