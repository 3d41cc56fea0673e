#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "services/common/clock.h"

namespace msact {

/// A progress line for long jobs (scripted recording, training, evaluation): count, percent,
/// rate, ETA and a caller-supplied suffix (e.g. the current loss). On a terminal it redraws one
/// line; otherwise (CI logs, files) it prints a new line at most every `min_interval_s`, so
/// logs stay short. Not thread-safe. The clock is borrowed.
class ProgressBar {
 public:
  ProgressBar(std::string label, int64_t total, std::FILE* out = stderr,
              Clock* clock = &DefaultClock(), double min_interval_s = 5.0);
  /// Reports `done` of `total` units.
  void Update(int64_t done, const std::string& suffix = "");
  /// Prints the final line (always) and a newline.
  void Finish(const std::string& suffix = "");

  /// "1h02m", "3m05s", "12s".
  static std::string FormatDuration(double seconds);

 private:
  std::string Line(int64_t done, const std::string& suffix) const;

  std::string label_;
  int64_t total_;
  std::FILE* out_;
  Clock* clock_;
  double min_interval_s_;
  bool tty_;
  int64_t start_ns_;
  bool printed_ = false;  // a monotonic clock may start at 0: no time marks "never"
  int64_t last_print_ns_ = 0;
  int64_t done_ = 0;
};

}  // namespace msact
