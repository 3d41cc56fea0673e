#pragma once

#include <cstdint>

namespace msact {

/// Time source for loops and timestamps, so that logic can be tested with a fake clock instead
/// of sleeps. Implementations must be safe to call from any thread.
class Clock {
 public:
  virtual ~Clock() = default;
  /// [us since the Unix epoch] wall-clock time, the `utime` of every message.
  virtual int64_t NowUtime() const = 0;
  /// [ns] monotonic time with an arbitrary origin, for measuring intervals.
  virtual int64_t MonotonicNs() const = 0;
  /// Blocks until MonotonicNs() >= deadline_ns (returns at once if it already is).
  virtual void SleepUntilNs(int64_t deadline_ns) = 0;
};

/// The system clock: CLOCK_REALTIME for utime, CLOCK_MONOTONIC for intervals and sleeps.
class SystemClock final : public Clock {
 public:
  int64_t NowUtime() const override;
  int64_t MonotonicNs() const override;
  void SleepUntilNs(int64_t deadline_ns) override;
};

/// The process-wide SystemClock instance (stateless, so sharing it is safe).
Clock& DefaultClock();

/// [ns] CPU time the calling thread has used so far (CLOCK_THREAD_CPUTIME_ID): what a worker
/// thread costs, for benchmarks and heartbeat metrics.
int64_t ThreadCpuNs();
/// [ns] CPU time the whole process has used so far, user + system, all threads
/// (CLOCK_PROCESS_CPUTIME_ID).
int64_t ProcessCpuNs();

/// A manually advanced clock for tests: sleeping advances time to the deadline at once, and
/// Advance() simulates work that takes time. Not thread-safe.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(int64_t start_utime = 1'700'000'000'000'000) : utime_(start_utime) {}
  int64_t NowUtime() const override { return utime_ + monotonic_ns_ / 1000; }
  int64_t MonotonicNs() const override { return monotonic_ns_; }
  void SleepUntilNs(int64_t deadline_ns) override {
    if (deadline_ns > monotonic_ns_) monotonic_ns_ = deadline_ns;
  }
  void AdvanceNs(int64_t duration_ns) { monotonic_ns_ += duration_ns; }

 private:
  int64_t utime_;
  int64_t monotonic_ns_ = 0;
};

}  // namespace msact
