#include "services/stack/app.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "msact/service_heartbeat_t.hpp"
#include "services/common/channels.h"
#include "services/common/clock.h"
#include "services/common/shutdown.h"
#include "services/stack/loaded_stack.h"
#include "services/stack/process_control.h"
#include "services/stack/stack_status.h"
#include "services/stack/supervisor.h"

namespace msact::stack {

int RunStatus(const StackEnvironment& env, const StatusOptions& options) {
  const LoadedStack loaded = Load(env, options.target);
  const RunDir& dir = loaded.run_dir;
  const std::optional<ProcessRecord> supervisor = RunningSupervisor(dir);
  std::string url = options.target.lcm_url;
  if (url.empty() && supervisor) std::getline(std::ifstream(dir.LcmUrlFile()), url);
  if (url.empty()) url = StackUrl(loaded, options.target);

  LcmNode node(url, "msact-stack-status");
  HeartbeatTable heartbeats;
  Clock& clock = DefaultClock();
  node.Subscribe<service_heartbeat_t>(
      kHeartbeatChannel,
      [&](const service_heartbeat_t& heartbeat, const ReceiveInfo&) {
        heartbeats.Observe(heartbeat, clock.MonotonicNs());
      },
      200);
  InstallShutdownHandlers();
  const bool terminal = isatty(STDOUT_FILENO) != 0;
  const int64_t start_ns = clock.MonotonicNs();
  int64_t next_print_ns = options.once ? start_ns + static_cast<int64_t>(options.wait_s * 1e9)
                                       : start_ns + 1'200'000'000;  // one heartbeat period
  for (;;) {
    node.HandleFor(kPollMs);
    const int64_t now_ns = clock.MonotonicNs();
    std::map<std::string, int> local_pids;
    for (const ServiceSpec& s : loaded.spec.services) {
      const std::optional<ProcessRecord> record = ReadProcessRecord(dir.ServicePidFile(s.name));
      if (record && IsAlive(*record)) local_pids[s.name] = record->pid;
    }
    const std::vector<StatusRow> rows =
        BuildStatusRows(loaded.local, loaded.spec.name, heartbeats, local_pids, env.host, now_ns,
                        options.stale_after_s);
    const bool all_healthy =
        std::all_of(rows.begin(), rows.end(), [](const StatusRow& r) { return r.healthy; });
    const std::optional<ProcessRecord> running = RunningSupervisor(dir);
    // --once may stop listening early, but not before this host's supervisor (restart counts).
    const bool complete =
        all_healthy && (!running || heartbeats.Find(SupervisorHeartbeatName(loaded.spec.name),
                                                    env.host, running->pid) != nullptr);
    if (now_ns < next_print_ns && !(options.once && complete) && !ShutdownRequested()) continue;
    std::string header = "stack " + loaded.spec.name + " on " + url + "; supervisor on " +
                         env.host + ": " +
                         (running ? "pid " + std::to_string(running->pid) : "not running") + "\n";
    if (terminal && !options.once) std::printf("\033[H\033[2J");
    std::printf("%s%s", header.c_str(), FormatStatusTable(rows).c_str());
    std::fflush(stdout);
    if (options.once) return all_healthy ? 0 : 1;
    if (ShutdownRequested()) return 0;
    next_print_ns = now_ns + 1'000'000'000;
  }
}

}  // namespace msact::stack
