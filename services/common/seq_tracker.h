#pragma once

#include <cstdint>

namespace msact {

/// Counts messages lost between a publisher and us from the `seq` field (monotonic per
/// publisher). A seq at or below the last one means the publisher restarted (or a second
/// publisher shares the channel): counted as a reset and tracking restarts from it. So does a
/// jump of more than kMaxGap: no real outage loses that many, but one message with a huge seq
/// from anyone would otherwise add it all to `dropped` (1.8e15 has been seen).
/// Not thread-safe.
class SeqTracker {
 public:
  /// More messages than a day of a 1 kHz stream.
  static constexpr int64_t kMaxGap = 100'000'000;

  /// Records one received seq; returns how many messages were skipped before it.
  int64_t Observe(int64_t seq) {
    int64_t gap = 0;
    if (has_last_) {
      // The difference in unsigned arithmetic: exact for seq > last_seq_, whatever they are.
      const uint64_t step = static_cast<uint64_t>(seq) - static_cast<uint64_t>(last_seq_);
      if (seq > last_seq_ && step <= static_cast<uint64_t>(kMaxGap) + 1) {
        gap = static_cast<int64_t>(step) - 1;
      } else {
        ++resets_;
      }
    }
    has_last_ = true;
    last_seq_ = seq;
    dropped_ += gap;
    return gap;
  }
  int64_t dropped() const { return dropped_; }
  int64_t resets() const { return resets_; }

 private:
  bool has_last_ = false;
  int64_t last_seq_ = 0;
  int64_t dropped_ = 0;
  int64_t resets_ = 0;
};

}  // namespace msact
