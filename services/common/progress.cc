#include "services/common/progress.h"

#include <unistd.h>

#include <algorithm>

namespace msact {

ProgressBar::ProgressBar(std::string label, int64_t total, std::FILE* out, Clock* clock,
                         double min_interval_s)
    : label_(std::move(label)),
      total_(std::max<int64_t>(total, 1)),
      out_(out),
      clock_(clock),
      min_interval_s_(min_interval_s),
      tty_(isatty(fileno(out)) != 0),
      start_ns_(clock->MonotonicNs()) {}

std::string ProgressBar::FormatDuration(double seconds) {
  const int64_t s = static_cast<int64_t>(seconds + 0.5);
  char text[32];
  if (s >= 3600) {
    std::snprintf(text, sizeof(text), "%ldh%02ldm", static_cast<long>(s / 3600),
                  static_cast<long>(s % 3600 / 60));
  } else if (s >= 60) {
    std::snprintf(text, sizeof(text), "%ldm%02lds", static_cast<long>(s / 60),
                  static_cast<long>(s % 60));
  } else {
    std::snprintf(text, sizeof(text), "%lds", static_cast<long>(s));
  }
  return text;
}

std::string ProgressBar::Line(int64_t done, const std::string& suffix) const {
  const double elapsed_s = (clock_->MonotonicNs() - start_ns_) / 1e9;
  const double fraction = static_cast<double>(done) / total_;
  const int width = 24;
  const int filled = static_cast<int>(fraction * width);
  std::string bar = std::string(filled, '#') + std::string(width - filled, '.');
  const double rate = elapsed_s > 0 ? done / elapsed_s : 0;
  const std::string eta = rate > 0 ? FormatDuration((total_ - done) / rate) : "?";
  char head[256];
  std::snprintf(head, sizeof(head), "%s [%s] %ld/%ld %3.0f%% %s elapsed, ETA %s", label_.c_str(),
                bar.c_str(), static_cast<long>(done), static_cast<long>(total_), 100 * fraction,
                FormatDuration(elapsed_s).c_str(), eta.c_str());
  return suffix.empty() ? head : std::string(head) + "  " + suffix;
}

void ProgressBar::Update(int64_t done, const std::string& suffix) {
  done_ = done;
  const int64_t now = clock_->MonotonicNs();
  const double since_s = (now - last_print_ns_) / 1e9;
  if (tty_) {
    if (since_s < 0.1) return;
    std::fprintf(out_, "\r\033[K%s", Line(done, suffix).c_str());
  } else {
    if (printed_ && since_s < min_interval_s_) return;
    std::fprintf(out_, "%s\n", Line(done, suffix).c_str());
  }
  std::fflush(out_);
  printed_ = true;
  last_print_ns_ = now;
}

void ProgressBar::Finish(const std::string& suffix) {
  std::fprintf(out_, "%s%s\n", tty_ ? "\r\033[K" : "", Line(done_, suffix).c_str());
  std::fflush(out_);
}

}  // namespace msact
