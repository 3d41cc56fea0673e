#include <ostream>

#include "services/recorder/app.h"

namespace msact::recorder {

int RunImport(const LogImportConfig& config, std::ostream& out) {
  const LogImportSummary summary = ImportLog(config);
  bool failed = false;
  for (const EpisodeResult& result : summary.episodes) {
    if (!result.error.empty()) failed = true;
    out << (result.kept ? "episode " + std::to_string(result.index) + " -> " + result.path + ": " +
                              result.report.Format()
            : result.error.empty() ? "episode discarded"
                                   : result.error)
        << "\n";
  }
  out << summary.events << " events, " << summary.invalid << " invalid; cameras";
  for (const std::string& camera : summary.cameras) out << " " << camera;
  out << "; episodes " << (summary.followed_control ? "from RECORDER_CONTROL" : "by duration")
      << "\n";
  return failed ? 1 : 0;
}

}  // namespace msact::recorder
