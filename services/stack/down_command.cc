#include "services/stack/app.h"

#include <signal.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "services/common/clock.h"
#include "services/stack/loaded_stack.h"
#include "services/stack/log_tail.h"
#include "services/stack/process_control.h"

namespace msact::stack {

namespace fs = std::filesystem;

namespace {

// `down` waits this much longer than the stack's stop timeouts add up to.
constexpr double kDownMarginS = 10;

int64_t TotalStopTimeoutMs(const std::vector<ServiceSpec>& services) {
  int64_t total = 0;
  for (const ServiceSpec& s : services) total += s.stop_timeout_ms;
  return total;
}

}  // namespace

int RunDown(const StackEnvironment& env, const DownOptions& options) {
  const LoadedStack loaded = Load(env, options.target);
  const RunDir& dir = loaded.run_dir;
  bool found = false;
  if (const std::optional<ProcessRecord> supervisor = RunningSupervisor(dir)) {
    found = true;
    const double timeout_s =
        options.timeout_s > 0
            ? options.timeout_s
            : static_cast<double>(TotalStopTimeoutMs(loaded.spec.services)) / 1000 + kDownMarginS;
    std::printf("stopping %s (supervisor pid %d)\n", loaded.spec.name.c_str(), supervisor->pid);
    LogFollower follower;
    follower.Add("supervisor", dir.SupervisorLog().string(), /*from_end=*/true);
    if (IsAlive(*supervisor)) kill(supervisor->pid, SIGTERM);
    const int64_t deadline_ns =
        DefaultClock().MonotonicNs() + static_cast<int64_t>(timeout_s * 1e9);
    while (RunningSupervisor(dir) && DefaultClock().MonotonicNs() < deadline_ns) {
      std::this_thread::sleep_for(std::chrono::milliseconds(kPollMs));
      for (const auto& [label, line] : follower.Poll()) std::printf("  %s\n", line.c_str());
    }
    for (const auto& [label, line] : follower.Poll()) std::printf("  %s\n", line.c_str());
    if (RunningSupervisor(dir)) {
      std::printf("the supervisor did not finish within %.0f s: SIGKILL\n", timeout_s);
      if (IsAlive(*supervisor)) kill(supervisor->pid, SIGKILL);
    }
  }
  // Services whose supervisor is gone (killed, crashed, or just given up on): same order, same
  // grace.
  for (auto it = loaded.spec.services.rbegin(); it != loaded.spec.services.rend(); ++it) {
    const fs::path pid_file = dir.ServicePidFile(it->name);
    const std::optional<ProcessRecord> record = ReadProcessRecord(pid_file);
    if (record && IsAlive(*record)) {
      found = true;
      std::printf("%s: running without its supervisor (pid %d): SIGTERM\n", it->name.c_str(),
                  record->pid);
      kill(-record->pid, SIGTERM);
      const int64_t deadline_ns = DefaultClock().MonotonicNs() + it->stop_timeout_ms * 1'000'000;
      while (ProcessGroupAlive(record->pid) && DefaultClock().MonotonicNs() < deadline_ns) {
        std::this_thread::sleep_for(std::chrono::milliseconds(kPollMs));
      }
      if (ProcessGroupAlive(record->pid)) {
        std::printf("%s: still running after %.1f s: SIGKILL\n", it->name.c_str(),
                    static_cast<double>(it->stop_timeout_ms) / 1000);
        kill(-record->pid, SIGKILL);
      }
    }
    std::error_code ignored;
    fs::remove(pid_file, ignored);
  }
  std::printf(found ? "%s is down\n" : "%s is not up on this host (nothing running in %s)\n",
              loaded.spec.name.c_str(), dir.root().c_str());
  return 0;
}

}  // namespace msact::stack
