// `run` and `record`: the two subcommands that record live LCM traffic.
#include <spdlog/spdlog.h>

#include <ostream>

#include "services/recorder/app.h"
#include "services/recorder/recorder_service.h"

namespace msact::recorder {
namespace {

constexpr int kPollMs = 10;

// Logs what the recorder finished since the last call.
void LogResults(Recorder* recorder) {
  while (std::optional<EpisodeResult> result = recorder->TakeResult()) {
    if (!result->error.empty()) {
      spdlog::error("{}", result->error);
    } else if (result->kept) {
      spdlog::info("episode {} saved to {}: {}", result->index, result->path,
                   result->report.Format());
    } else {
      spdlog::info("episode {} discarded", result->index);
    }
  }
}

}  // namespace

int RunLive(Recorder* recorder, LcmNode* node, const StopPredicate& should_stop) {
  RecorderService service(node, recorder);
  while (!StopRequested(should_stop)) {
    service.Poll(kPollMs);
    LogResults(recorder);
  }
  recorder->Stop();
  LogResults(recorder);
  service.PublishStatus();
  return 0;
}

int RunRecord(const TerminalSession::Config& session, Recorder* recorder, LcmNode* node,
              Clock* clock, KeySource* keys, std::ostream& out, const StopPredicate& should_stop) {
  RecorderService service(node, recorder);
  TerminalSession terminal(session, recorder, clock, &out);
  while (!StopRequested(should_stop) && terminal.Step(keys ? keys->Poll() : std::nullopt)) {
    service.Poll(kPollMs);
  }
  recorder->Stop();
  terminal.Step(std::nullopt);  // prints what the stop finished
  service.PublishStatus();
  out << terminal.episodes_kept() << " episode(s) kept in " << recorder->config().out_dir
      << std::endl;
  return terminal.failed() ? 1 : 0;
}

}  // namespace msact::recorder
