#pragma once
// What lets the runtime's tests decide when a fake backend's Infer() returns, so that "slow
// inference" is counted in releases, not in wall-clock time.

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <vector>

namespace msact::policy {

/// Infer() calls Pass(seq) on the inference thread; the test calls the rest. While closed,
/// each Pass waits for one Release(); once opened, every Pass returns at once. Thread-safe.
class InferenceGate {
 public:
  explicit InferenceGate(bool closed) : closed_(closed) {}

  /// Records `seq` as started, then waits for the gate.
  void Pass(int64_t seq) {
    std::unique_lock<std::mutex> lock(mutex_);
    started_.push_back(seq);
    changed_.notify_all();
    changed_.wait(lock, [&] { return !closed_ || releases_ > 0; });
    if (closed_) --releases_;
  }
  /// Lets one Pass through.
  void Release() {
    std::lock_guard<std::mutex> lock(mutex_);
    ++releases_;
    changed_.notify_all();
  }
  void Close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  /// Lets every Pass through from now on (before the service joins its worker).
  void Open() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = false;
    changed_.notify_all();
  }
  /// Waits until Pass() has been called `n` times.
  void WaitForStarts(size_t n) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return started_.size() >= n; });
  }
  /// The seqs Pass() was called with, in order.
  std::vector<int64_t> started() {
    std::lock_guard<std::mutex> lock(mutex_);
    return started_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  bool closed_;
  int releases_ = 0;
  std::vector<int64_t> started_;
};

}  // namespace msact::policy
