#include "services/stack/process_control.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <spdlog/spdlog.h>

#include "services/stack/command_line.h"

namespace msact::stack {

namespace fs = std::filesystem;

namespace {

bool IsExecutableFile(const fs::path& path) {
  std::error_code error;
  return fs::is_regular_file(path, error) && access(path.c_str(), X_OK) == 0;
}

std::string LocalTime(int64_t utime) {
  const time_t seconds = static_cast<time_t>(utime / 1'000'000);
  struct tm local {};
  localtime_r(&seconds, &local);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%d %H:%M:%S", &local);
  return text;
}

// posix_spawn's file actions and attributes, released however Start() leaves.
struct SpawnSetup {
  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attributes;
  SpawnSetup() {
    posix_spawn_file_actions_init(&actions);
    posix_spawnattr_init(&attributes);
  }
  ~SpawnSetup() {
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
  }
};

}  // namespace

std::optional<std::string> FindExecutable(const std::string& name,
                                          const std::vector<std::string>& search_dirs,
                                          const std::string& working_dir) {
  if (name.find('/') != std::string::npos) {
    const fs::path path =
        fs::path(name).is_absolute() ? fs::path(name) : working_dir / fs::path(name);
    if (IsExecutableFile(path)) return path.lexically_normal().string();
    return std::nullopt;
  }
  for (const std::string& dir : search_dirs) {
    if (dir.empty()) continue;
    const fs::path path = fs::path(dir) / name;
    if (IsExecutableFile(path)) return path.string();
  }
  return std::nullopt;
}

PosixProcessControl::PosixProcessControl(LaunchSettings settings, const RunDir* run_dir,
                                         Clock* clock)
    : settings_(std::move(settings)), run_dir_(run_dir), clock_(clock) {}

int PosixProcessControl::Start(const ServiceSpec& service) {
  const std::optional<std::string> executable =
      FindExecutable(service.argv[0], settings_.search_dirs, settings_.working_dir);
  if (!executable) throw std::runtime_error("'" + service.argv[0] + "' not found");
  const std::string log = run_dir_->ServiceLog(service.name).string();
  {
    std::ofstream header(log, std::ios::app);
    header << "---- " << LocalTime(clock_->NowUtime()) << " msact-stack starts " << service.name
           << ": " << JoinCommandLine(service.argv) << "\n";
  }

  std::map<std::string, std::string> environment = settings_.environment;
  for (const auto& [key, value] : service.env) environment[key] = value;
  std::vector<std::string> env_strings;
  for (const auto& [key, value] : environment) env_strings.push_back(key + "=" + value);
  std::vector<char*> envp;
  for (std::string& entry : env_strings) envp.push_back(entry.data());
  envp.push_back(nullptr);
  std::vector<std::string> args = service.argv;
  std::vector<char*> argv;
  for (std::string& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);

  SpawnSetup setup;
  posix_spawn_file_actions_addopen(&setup.actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&setup.actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&setup.actions, STDOUT_FILENO, STDERR_FILENO);
  // LCM's sockets and the supervisor's files stay with the supervisor.
  posix_spawn_file_actions_addclosefrom_np(&setup.actions, STDERR_FILENO + 1);
  if (!settings_.working_dir.empty()) {
    posix_spawn_file_actions_addchdir_np(&setup.actions, settings_.working_dir.c_str());
  }
  sigset_t no_signals, default_signals;
  sigemptyset(&no_signals);
  sigemptyset(&default_signals);
  for (const int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGCHLD}) sigaddset(&default_signals, s);
  posix_spawnattr_setflags(&setup.attributes,
                           POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  posix_spawnattr_setpgroup(&setup.attributes, 0);
  posix_spawnattr_setsigmask(&setup.attributes, &no_signals);
  posix_spawnattr_setsigdefault(&setup.attributes, &default_signals);

  pid_t pid = -1;
  const int error = posix_spawn(&pid, executable->c_str(), &setup.actions, &setup.attributes,
                                argv.data(), envp.data());
  if (error != 0) {
    throw std::runtime_error("cannot start " + *executable + ": " + std::strerror(error));
  }
  names_[pid] = service.name;
  if (const std::optional<ProcessRecord> record = DescribeProcess(pid)) {
    try {
      WriteProcessRecord(run_dir_->ServicePidFile(service.name), *record);
    } catch (const RunDirError& error) {
      // It runs and is supervised all the same; only `down` without a supervisor misses it.
      spdlog::warn("{}: {}", service.name, error.what());
    }
  }
  return pid;
}

void PosixProcessControl::SignalGroup(int pgid, int signal) {
  if (pgid > 0) kill(-pgid, signal);
}

bool PosixProcessControl::GroupAlive(int pgid) { return ProcessGroupAlive(pgid); }

std::vector<std::pair<int, ExitStatus>> PosixProcessControl::ReapExited() {
  std::vector<std::pair<int, ExitStatus>> exited;
  for (;;) {
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid <= 0) break;
    ExitStatus exit;
    if (WIFSIGNALED(status)) exit.signal = WTERMSIG(status);
    if (WIFEXITED(status)) exit.exit_code = WEXITSTATUS(status);
    exited.emplace_back(pid, exit);
    const auto it = names_.find(pid);
    if (it != names_.end()) {
      const fs::path pid_file = run_dir_->ServicePidFile(it->second);
      const std::optional<ProcessRecord> recorded = ReadProcessRecord(pid_file);
      std::error_code ignored;
      if (recorded && recorded->pid == pid) fs::remove(pid_file, ignored);
      names_.erase(it);
    }
  }
  return exited;
}

}  // namespace msact::stack
