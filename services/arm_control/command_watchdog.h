#pragma once

#include <cstdint>

namespace msact::arm_control {

/// No valid command within `limit_us` -> expired. Starts expired: nothing moves the arm until
/// a first valid command. Pure bookkeeping on the caller's clock [us].
class CommandWatchdog {
 public:
  explicit CommandWatchdog(int64_t limit_us) : limit_us_(limit_us) {}
  void Feed(int64_t now_utime) {
    fed_ = true;
    last_utime_ = now_utime;
  }
  /// Back to the start: expired until the next Feed.
  void Reset() { fed_ = false; }
  bool Expired(int64_t now_utime) const { return !fed_ || now_utime - last_utime_ > limit_us_; }
  /// [us] since the last valid command (0 before the first).
  int64_t Age(int64_t now_utime) const { return fed_ ? now_utime - last_utime_ : 0; }
  bool ever_fed() const { return fed_; }
  int64_t limit_us() const { return limit_us_; }

 private:
  int64_t limit_us_;
  bool fed_ = false;
  int64_t last_utime_ = 0;
};

}  // namespace msact::arm_control
