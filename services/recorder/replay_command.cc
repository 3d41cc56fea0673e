#include <ostream>

#include "services/recorder/app.h"

namespace msact::recorder {

int RunReplay(const ReplayConfig& config, LcmNode* node, Clock* clock, std::ostream& out,
              const StopPredicate& should_stop) {
  node->SetState(service_heartbeat_t::STATE_RUNNING, "replay " + config.episode_path);
  EpisodeReplayer replayer(config, node, clock);
  const int64_t published = replayer.Run(should_stop);
  out << "published " << published << " of " << replayer.num_ticks() << " ticks\n";
  return 0;
}

}  // namespace msact::recorder
