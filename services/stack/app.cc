#include "services/stack/app.h"

#include <fcntl.h>
#include <pwd.h>
#include <signal.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <thread>

#include "msact/image_t.hpp"
#include "msact/service_heartbeat_t.hpp"
#include "services/common/channels.h"
#include "services/common/clock.h"
#include "services/common/lcm_node.h"
#include "services/common/logging.h"
#include "services/common/shutdown.h"
#include "services/stack/command_line.h"
#include "services/stack/log_tail.h"
#include "services/stack/net_check.h"
#include "services/stack/process_control.h"
#include "services/stack/run_dir.h"
#include "services/stack/stack_file.h"
#include "services/stack/stack_status.h"
#include "services/stack/supervisor.h"
#include "services/stack/systemd_units.h"

namespace msact::stack {

namespace fs = std::filesystem;

namespace {

constexpr int kPollMs = 100;
// The detached supervisor tells the waiting `up` how start-up ended with this line.
constexpr const char* kResultLine = "=RESULT ";
// `down` waits this much longer than the stack's stop timeouts add up to.
constexpr double kDownMarginS = 10;

// A stack file read for one command, with what follows from it on this host.
struct LoadedStack {
  StackSpec spec;
  std::vector<ServiceSpec> local;  ///< the services this host's role runs
  std::optional<HostRole> role;
  RunDir run_dir;
};

std::optional<std::string> EnvValue(const StackEnvironment& env, const std::string& name) {
  const auto it = env.environment.find(name);
  if (it == env.environment.end()) return std::nullopt;
  return it->second;
}

std::vector<std::string> ShippedStacks(const StackEnvironment& env) {
  std::vector<std::string> names;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(env.stacks_dir, error)) {
    if (entry.path().extension() == ".toml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string ResolveStackPath(const StackEnvironment& env, const std::string& stack) {
  const bool is_path =
      stack.find('/') != std::string::npos || fs::path(stack).extension() == ".toml";
  const fs::path path = is_path ? fs::path(stack) : fs::path(env.stacks_dir) / (stack + ".toml");
  if (fs::exists(path)) return fs::absolute(path).lexically_normal().string();
  std::string known;
  for (const std::string& name : ShippedStacks(env)) known += " " + name;
  throw StackError("no stack '" + stack + "' (no file " + path.string() + "); stacks in " +
                   env.stacks_dir + ":" + (known.empty() ? " none" : known));
}

// ${...} in stack files: MSACT_ROOT, MSACT_BIN and MSACT_STACK, then the environment; every
// name found in the environment is added to `used` when it is given.
VariableLookup StackVariables(const StackEnvironment& env, const std::string& stack_name,
                              std::map<std::string, std::string>* used = nullptr) {
  return [&env, stack_name, used](const std::string& name) -> std::optional<std::string> {
    if (name == "MSACT_ROOT") return env.root;
    if (name == "MSACT_BIN") return env.bin_dir;
    if (name == "MSACT_STACK") return stack_name;
    std::optional<std::string> value = EnvValue(env, name);
    if (value && used != nullptr) (*used)[name] = *value;
    return value;
  };
}

LoadedStack Load(const StackEnvironment& env, const StackTarget& target,
                 std::map<std::string, std::string>* used_variables = nullptr) {
  const std::string path = ResolveStackPath(env, target.stack);
  const std::string name = fs::path(path).stem().string();
  StackSpec spec = LoadStackFile(path, StackVariables(env, name, used_variables));
  std::optional<HostRole> role;
  if (!target.role.empty()) role = ParseHostRole(target.role);
  std::vector<ServiceSpec> local = ServicesForRole(spec, role);
  const fs::path run_dir = !target.run_dir.empty()
                               ? fs::absolute(target.run_dir)
                               : DefaultRunDir(name, EnvValue(env, "XDG_STATE_HOME").value_or(""),
                                               EnvValue(env, "HOME").value_or(""));
  return LoadedStack{std::move(spec), std::move(local), role, RunDir(run_dir)};
}

std::vector<std::string> SearchDirs(const StackEnvironment& env) {
  std::vector<std::string> dirs = {env.bin_dir};
  dirs.insert(dirs.end(), env.path_dirs.begin(), env.path_dirs.end());
  return dirs;
}

std::string StackUrl(const LoadedStack& loaded, const StackTarget& target) {
  return ResolveLcmUrl(!target.lcm_url.empty() ? target.lcm_url : loaded.spec.lcm_url);
}

int64_t TotalStopTimeoutMs(const std::vector<ServiceSpec>& services) {
  int64_t total = 0;
  for (const ServiceSpec& s : services) total += s.stop_timeout_ms;
  return total;
}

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

int RunSystemd(const StackEnvironment& env, const SystemdOptions& options) {
  std::map<std::string, std::string> used;
  const LoadedStack loaded = Load(env, options.target, &used);
  if (loaded.local.empty()) {
    throw StackError("stack " + loaded.spec.name + " has no services for role " +
                     options.target.role);
  }
  CheckRunnable(loaded.local);
  SystemdUnitSettings settings;
  settings.msact_stack = (fs::path(env.bin_dir) / "msact-stack").string();
  settings.stack_file = loaded.spec.source;
  settings.role = options.target.role;
  settings.run_dir = loaded.run_dir.root().string();
  if (!options.user.empty() && options.target.run_dir.empty()) {
    // The unit's user keeps the run directory in its own home, where its commands look.
    const passwd* user = getpwnam(options.user.c_str());
    if (user == nullptr) throw StackError("no user '" + options.user + "' on this host");
    settings.run_dir = DefaultRunDir(loaded.spec.name, "", user->pw_dir).string();
  }
  settings.working_dir = env.cwd;
  settings.lcm_url = options.target.lcm_url;
  settings.user = options.user;
  const fs::path setup_network = fs::path(env.root) / "deploy" / "setup-network";
  if (fs::exists(setup_network)) settings.setup_network = setup_network.string();
  settings.environment = used;
  settings.environment["MSACT_ROOT"] = env.root;
  const std::vector<UnitFile> units = MakeSystemdUnits(loaded.spec, loaded.local, settings);
  if (options.output_dir.empty()) {
    for (const UnitFile& unit : units) {
      std::printf("# ---- %s ----\n%s\n", unit.name.c_str(), unit.text.c_str());
    }
    return 0;
  }
  fs::create_directories(options.output_dir);
  std::string names;
  for (const UnitFile& unit : units) {
    const fs::path path = fs::path(options.output_dir) / unit.name;
    std::ofstream out(path, std::ios::trunc);
    out << unit.text;
    if (!out) throw StackError("cannot write " + path.string());
    std::printf("wrote %s\n", path.c_str());
    names += " " + unit.name;
  }
  std::printf(
      "install: sudo cp%s /etc/systemd/system/ && sudo systemctl daemon-reload && "
      "sudo systemctl enable --now %s\n",
      [&] {
        std::string paths;
        for (const UnitFile& unit : units) {
          paths += " " + (fs::path(options.output_dir) / unit.name).string();
        }
        return paths;
      }()
          .c_str(),
      units.front().name.c_str());
  return 0;
}

int RunNetCheck(const StackEnvironment& env, const NetCheckOptions& options) {
  const std::string url = !options.lcm_url.empty()
                              ? options.lcm_url
                              : EnvValue(env, "LCM_DEFAULT_URL").value_or(kTwoHostLcmUrl);
  LcmNode node(url, "msact-stack-net-check");
  Clock& clock = DefaultClock();
  InstallShutdownHandlers();
  const int64_t start_ns = clock.MonotonicNs();
  const int64_t timeout_ns = static_cast<int64_t>(options.timeout_s * 1e9);
  if (options.listen) {
    std::set<std::string> senders;
    node.Subscribe<image_t>(kNetCheckProbeChannel, [&](const image_t& probe, const ReceiveInfo&) {
      const std::optional<image_t> echo = MakeEcho(probe, env.host);
      if (!echo) return;
      node.PublishAsIs(kNetCheckEchoChannel, *echo);
      if (senders.insert(probe.camera_name).second) {
        std::printf("answering %s\n", probe.camera_name.c_str());
        std::fflush(stdout);
      }
    });
    std::printf("listening for net-check probes on %s%s\n", url.c_str(),
                options.timeout_s > 0 ? "" : " (Ctrl-C to stop)");
    std::fflush(stdout);
    while (!ShutdownRequested() &&
           (options.timeout_s <= 0 || clock.MonotonicNs() - start_ns < timeout_ns)) {
      node.HandleFor(kPollMs);
    }
    return 0;
  }

  const std::string sender = env.host + "/" + std::to_string(getpid());
  NetCheckProber discovery(sender + "/discovery", {DefaultProbeSizes().front()});
  NetCheckProber prober(sender, DefaultProbeSizes());
  node.Subscribe<image_t>(
      kNetCheckEchoChannel,
      [&](const image_t& echo, const ReceiveInfo&) {
        const int64_t now_ns = clock.MonotonicNs();
        if (!discovery.OnEcho(echo, now_ns)) prober.OnEcho(echo, now_ns);
      },
      100);
  std::printf("net-check: waiting up to %.0f s for an answer on %s\n", options.timeout_s,
              url.c_str());
  std::fflush(stdout);
  // Until someone answers, a small probe every 200 ms: the listener may start after us.
  while (!discovery.answered_any() && !ShutdownRequested() &&
         clock.MonotonicNs() - start_ns < timeout_ns) {
    image_t probe = discovery.MakeProbe(0, clock.NowUtime(), clock.MonotonicNs());
    node.PublishAsIs(kNetCheckProbeChannel, probe);
    node.HandleFor(200);
  }
  NetCheckResult result = discovery.Result();
  if (discovery.answered_any()) {
    // The measured round: each size in turn, spaced so the receiver is never flooded.
    const std::vector<ProbeSize> sizes = DefaultProbeSizes();
    for (size_t size = 0; size < sizes.size(); ++size) {
      for (int i = 0; i < options.probes && !ShutdownRequested(); ++i) {
        image_t probe = prober.MakeProbe(size, clock.NowUtime(), clock.MonotonicNs());
        node.PublishAsIs(kNetCheckProbeChannel, probe);
        node.HandleFor(size == 0 ? 20 : 100);
      }
    }
    const int64_t drain_until_ns = clock.MonotonicNs() + 1'000'000'000;
    while (clock.MonotonicNs() < drain_until_ns) node.HandleFor(50);
    result = prober.Result();
  }
  int64_t rmem_max = 0;
  std::ifstream("/proc/sys/net/core/rmem_max") >> rmem_max;
  std::printf("%s", FormatNetCheckReport(result, url, env.host, rmem_max).c_str());
  return result.passed() ? 0 : 1;
}

int RunList(const StackEnvironment& env) {
  for (const std::string& name : ShippedStacks(env)) {
    try {
      const LoadedStack loaded = Load(env, StackTarget{name, "", "", ""});
      std::printf("%s: %s\n", name.c_str(), loaded.spec.description.c_str());
      for (const ServiceSpec& s : loaded.spec.services) {
        std::printf("  %-10s %-10s %s\n", s.name.c_str(), HostRoleName(s.role),
                    s.unresolved.empty() ? JoinCommandLine(s.argv).c_str()
                                         : ("(cannot run here: " + s.unresolved + ")").c_str());
      }
    } catch (const std::exception& error) {
      std::printf("%s: cannot be used: %s\n", name.c_str(), error.what());
    }
  }
  return 0;
}

}  // namespace msact::stack
