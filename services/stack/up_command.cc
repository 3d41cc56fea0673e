#include "services/stack/app.h"

#include <fcntl.h>
#include <signal.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "msact/service_heartbeat_t.hpp"
#include "services/common/channels.h"
#include "services/common/clock.h"
#include "services/common/logging.h"
#include "services/common/shutdown.h"
#include "services/stack/command_line.h"
#include "services/stack/loaded_stack.h"
#include "services/stack/process_control.h"
#include "services/stack/stack_status.h"
#include "services/stack/supervisor.h"

namespace msact::stack {

namespace {

// The detached supervisor tells the waiting `up` how start-up ended with this line.
constexpr const char* kResultLine = "=RESULT ";

// Start-up lines of a detached supervisor, relayed to the terminal of the `up` that forked it.
int RelayStartup(int fd, const RunDir& dir, const std::string& stack) {
  FILE* in = fdopen(fd, "r");
  char buffer[4096];
  int result = -1;
  while (in != nullptr && std::fgets(buffer, sizeof(buffer), in) != nullptr) {
    const std::string line(buffer);
    if (line.rfind(kResultLine, 0) == 0) {
      result = std::stoi(line.substr(std::string(kResultLine).size()));
      break;
    }
    std::fputs(buffer, stdout);
  }
  if (in != nullptr) std::fclose(in);
  const std::optional<ProcessRecord> supervisor = RunningSupervisor(dir);
  if (result < 0 || !supervisor) {
    std::fprintf(stderr, "the supervisor ended during start-up; see %s\n",
                 dir.SupervisorLog().c_str());
    return 1;
  }
  std::printf("%s is up (supervisor pid %d, run directory %s); msact-stack status|logs|down %s\n",
              stack.c_str(), supervisor->pid, dir.root().c_str(), stack.c_str());
  return result;
}

// Makes this process the detached supervisor: its own session, stdout and stderr to the log.
void BecomeDaemon(const RunDir& dir) {
  // Its own session, so that the shell that ran `up` closing does not take the stack with it.
  // Fails only for a process group leader, which a freshly forked child never is.
  if (setsid() < 0) std::perror("msact-stack: setsid");
  const int null_fd = open("/dev/null", O_RDONLY);
  const int log_fd = open(dir.SupervisorLog().c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
  if (log_fd >= 0) {
    dup2(log_fd, STDOUT_FILENO);
    dup2(log_fd, STDERR_FILENO);
  }
  for (const int fd : {null_fd, log_fd}) {
    if (fd > STDERR_FILENO) close(fd);
  }
}

int Supervise(const StackEnvironment& env, const LoadedStack& loaded, const std::string& url,
              const UpOptions& options, int report_fd) {
  const Supervisor::Report report = [&report_fd](const std::string& line) {
    spdlog::info("{}", line);
    if (report_fd >= 0) {
      const std::string text = line + "\n";
      if (write(report_fd, text.data(), text.size()) < 0) report_fd = -1;  // `up` went away
    }
  };
  LaunchSettings launch{SearchDirs(env), env.cwd, env.environment};
  launch.environment["LCM_DEFAULT_URL"] = url;
  launch.environment["MSACT_STACK"] = loaded.spec.name;
  PosixProcessControl process(launch, &loaded.run_dir, &DefaultClock());
  SupervisorConfig config;
  config.host = env.host;
  config.heartbeat_timeout_ms = options.heartbeat_timeout_s > 0
                                    ? static_cast<int64_t>(options.heartbeat_timeout_s * 1000)
                                    : loaded.spec.heartbeat_timeout_ms;
  config.backoff = loaded.spec.restart_backoff;
  config.log_dir = loaded.run_dir.LogDir().string();

  LcmNode node(url, SupervisorHeartbeatName(loaded.spec.name));
  Supervisor supervisor(config, loaded.spec, loaded.local, &process, &DefaultClock(), report);
  node.Subscribe<service_heartbeat_t>(
      kHeartbeatChannel,
      [&supervisor](const service_heartbeat_t& heartbeat, const ReceiveInfo&) {
        supervisor.OnHeartbeat(heartbeat);
      },
      200);
  if (const int64_t rmem_max = HostRmemMaxBytes(); FitRecvBufferToHost(url, rmem_max) != url) {
    // Said once here, not by every service (each one lowers its own request quietly).
    report("note: this host limits LCM receive buffers to " + std::to_string(rmem_max) +
           " bytes (net.core.rmem_max), less than the stack asks for; raw camera frames may "
           "drop: deploy/setup-network raises it");
  }
  report("up " + loaded.spec.name +
         (loaded.role ? std::string(" as ") + HostRoleName(*loaded.role)
                      : std::string(" (all roles)")) +
         " on " + url + ", run directory " + loaded.run_dir.root().string());
  while (!supervisor.stopped()) {
    if (ShutdownRequested() && !supervisor.stopping()) supervisor.RequestStop();
    node.HandleFor(kPollMs);
    supervisor.Poll();
    for (const SupervisedStatus& s : supervisor.statuses()) {
      node.SetMetric(RestartsMetric(s.name), s.restarts);
      node.SetMetric(FinishedMetric(s.name), s.finished ? 1 : 0);
    }
    const std::string problems = supervisor.Problems();
    if (supervisor.stopping()) {
      node.SetState(service_heartbeat_t::STATE_STOPPING);
    } else {
      node.SetState(problems.empty() ? service_heartbeat_t::STATE_RUNNING
                                     : service_heartbeat_t::STATE_DEGRADED,
                    problems);
    }
    if (report_fd >= 0 && supervisor.startup_done()) {
      const std::string result =
          kResultLine + std::to_string(supervisor.startup_missing().empty() ? 0 : 1) + "\n";
      if (write(report_fd, result.data(), result.size()) < 0) {
        // `up` is gone already; nothing to tell.
      }
      close(report_fd);
      report_fd = -1;
    }
  }
  node.PublishHeartbeat();
  report("stack " + loaded.spec.name + " stopped");
  return 0;
}

}  // namespace

int RunUp(const StackEnvironment& env, const UpOptions& options) {
  const LoadedStack loaded = Load(env, options.target);
  if (loaded.local.empty()) {
    throw StackError("stack " + loaded.spec.name + " has no services for role " +
                     options.target.role);
  }
  // Every command must be complete and name an executable before anything starts.
  CheckRunnable(loaded.local);
  for (const ServiceSpec& service : loaded.local) {
    if (!FindExecutable(service.argv[0], SearchDirs(env), env.cwd)) {
      throw StackError(loaded.spec.source + ":" + std::to_string(service.line) + ": service '" +
                       service.name + "': command: '" + service.argv[0] + "' not found in " +
                       env.bin_dir + " or $PATH (build it first?)");
    }
  }
  const std::string url = StackUrl(loaded, options.target);
  if (options.dry_run) {
    std::printf("stack %s on %s, run directory %s\n", loaded.spec.name.c_str(), url.c_str(),
                loaded.run_dir.root().c_str());
    for (const ServiceSpec& s : loaded.local) {
      std::printf("  %s [%s, heartbeat %s, restart %s]: %s\n", s.name.c_str(), HostRoleName(s.role),
                  s.heartbeat.empty() ? "none" : s.heartbeat.c_str(), RestartPolicyName(s.restart),
                  JoinCommandLine(s.argv).c_str());
    }
    return 0;
  }
  const RunDir& dir = loaded.run_dir;
  dir.CreateDirectories();
  SupervisorLock lock(dir);
  std::vector<std::string> names;
  for (const ServiceSpec& s : loaded.local) names.push_back(s.name);
  dir.RotateLogs(names);
  std::ofstream(dir.LcmUrlFile(), std::ios::trunc) << url << "\n";

  int report_fd = -1;
  if (options.detach) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) throw StackError("pipe failed");
    std::fflush(stdout);
    const pid_t child = fork();
    if (child < 0) throw StackError("fork failed");
    if (child > 0) {
      close(fds[1]);
      return RelayStartup(fds[0], dir, loaded.spec.name);
    }
    close(fds[0]);
    BecomeDaemon(dir);
    report_fd = fds[1];
  } else {
    spdlog::default_logger()->sinks().push_back(
        std::make_shared<spdlog::sinks::basic_file_sink_mt>(dir.SupervisorLog().string()));
    // The same pattern and level on the new sink as on the terminal.
    const spdlog::string_view_t level = spdlog::level::to_string_view(spdlog::get_level());
    SetupLogging("msact-stack", std::string(level.data(), level.size()));
  }
  // Every report reaches the log at once: `status`, `down` and people read it while it runs.
  spdlog::default_logger()->flush_on(spdlog::level::trace);
  lock.WritePid(getpid());
  std::signal(SIGPIPE, SIG_IGN);  // a closed terminal must not kill the supervisor
  InstallShutdownHandlers();
  return Supervise(env, loaded, url, options, report_fd);
}

}  // namespace msact::stack
