#pragma once
// Captures what spdlog's default logger writes, for tests that assert a service's log lines.

#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <string>
#include <vector>

namespace msact::testing {

/// While alive, spdlog's default logger writes the bare message text ("%v") of every record at
/// `level` or above into a ring buffer of the last `capacity` lines; the previous logger and
/// level come back on destruction.
class CapturedLog {
 public:
  explicit CapturedLog(spdlog::level::level_enum level = spdlog::level::info, size_t capacity = 64)
      : previous_(spdlog::default_logger()),
        previous_level_(spdlog::get_level()),
        sink_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(capacity)) {
    sink_->set_pattern("%v");
    auto logger = std::make_shared<spdlog::logger>("captured", sink_);
    logger->set_level(level);
    spdlog::set_default_logger(logger);
  }
  ~CapturedLog() {
    spdlog::set_default_logger(previous_);
    spdlog::set_level(previous_level_);
  }
  CapturedLog(const CapturedLog&) = delete;
  CapturedLog& operator=(const CapturedLog&) = delete;

  /// The captured lines, oldest first, without their line ends.
  std::vector<std::string> Lines() const {
    std::vector<std::string> lines = sink_->last_formatted();
    for (std::string& line : lines) {
      while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    }
    return lines;
  }

 private:
  std::shared_ptr<spdlog::logger> previous_;
  spdlog::level::level_enum previous_level_;
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
};

}  // namespace msact::testing
