#include "services/stack/app.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "services/common/shutdown.h"
#include "services/stack/loaded_stack.h"
#include "services/stack/log_tail.h"

namespace msact::stack {

int RunLogs(const StackEnvironment& env, const LogsOptions& options) {
  const LoadedStack loaded = Load(env, options.target);
  const RunDir& dir = loaded.run_dir;
  std::vector<std::pair<std::string, std::string>> files;  // (label, path)
  if (options.service.empty() || options.service == "supervisor") {
    files.emplace_back("supervisor", dir.SupervisorLog().string());
  }
  for (const ServiceSpec& s : loaded.local) {
    if (options.service.empty() || options.service == s.name) {
      files.emplace_back(s.name, dir.ServiceLog(s.name).string());
    }
  }
  if (files.empty()) {
    std::string known = "supervisor";
    for (const ServiceSpec& s : loaded.local) known += ", " + s.name;
    throw StackError("stack " + loaded.spec.name + " has no service '" + options.service + "' (" +
                     known + ")");
  }
  const bool several = files.size() > 1;
  LogFollower follower;
  for (const auto& [label, path] : files) {
    if (several) std::printf("==> %s (%s) <==\n", label.c_str(), path.c_str());
    std::fputs(ReadLastLines(path, options.lines).c_str(), stdout);
    follower.Add(label, path, /*from_end=*/true);
  }
  if (!options.follow) return 0;
  InstallShutdownHandlers();
  while (!ShutdownRequested()) {
    for (const auto& [label, line] : follower.Poll()) {
      if (several) {
        std::printf("%s | %s\n", label.c_str(), line.c_str());
      } else {
        std::printf("%s\n", line.c_str());
      }
    }
    std::fflush(stdout);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return 0;
}

}  // namespace msact::stack
