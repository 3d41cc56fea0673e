#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace msact::stack {

/// Thrown when the run directory cannot be used (not writable, a stack already up in it).
class RunDirError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A process as recorded in a pid file: the pid plus the kernel's start time of that process,
/// so that a pid reused by an unrelated process after a crash is never signalled.
struct ProcessRecord {
  int pid = -1;
  uint64_t start_ticks = 0;  ///< /proc/<pid>/stat field 22 [clock ticks since boot]
};

/// The record of the running process `pid`, std::nullopt when there is none.
std::optional<ProcessRecord> DescribeProcess(int pid);
/// True when the recorded process still exists (same pid and same start time).
bool IsAlive(const ProcessRecord& record);
/// True while a process of group `pgid` runs. Zombies do not count: where the init process is
/// slow to reap orphans, an ended service must not look alive (kill(-pgid, 0) says it is).
bool ProcessGroupAlive(int pgid);

/// The files through which `msact-stack` commands on one host find a stack that `up` started:
///   supervisor.pid      the supervisor's ProcessRecord, flock()ed while it runs
///   supervisor.log      everything the supervisor reported (the previous run's in .log.1)
///   lcm_url             the LCM URL `up` used (status listens there)
///   pids/<service>.pid  each running service's ProcessRecord (its process group leader)
///   logs/<service>.log  each service's stdout and stderr (the previous run's in .log.1)
/// Holds only paths; nothing is created until CreateDirectories().
class RunDir {
 public:
  explicit RunDir(std::filesystem::path root) : root_(std::move(root)) {}

  const std::filesystem::path& root() const { return root_; }
  std::filesystem::path SupervisorPidFile() const { return root_ / "supervisor.pid"; }
  std::filesystem::path SupervisorLog() const { return root_ / "supervisor.log"; }
  std::filesystem::path LcmUrlFile() const { return root_ / "lcm_url"; }
  std::filesystem::path LogDir() const { return root_ / "logs"; }
  std::filesystem::path ServicePidFile(const std::string& service) const {
    return root_ / "pids" / (service + ".pid");
  }
  std::filesystem::path ServiceLog(const std::string& service) const {
    return LogDir() / (service + ".log");
  }

  /// @throws RunDirError.
  void CreateDirectories() const;
  /// Moves the supervisor's and each service's log to *.log.1 (replacing an older one), so a
  /// new `up` starts with empty logs and the previous run's are still there to read.
  void RotateLogs(const std::vector<std::string>& services) const;

 private:
  std::filesystem::path root_;
};

/// The default run directory of a stack: $XDG_STATE_HOME/msact/<stack>, else
/// $HOME/.local/state/msact/<stack> (the values are passed in: library code reads no
/// environment). @throws RunDirError when both are empty.
std::filesystem::path DefaultRunDir(const std::string& stack_name,
                                    const std::string& xdg_state_home, const std::string& home);

/// Writes `record` to `path` atomically (write + rename). @throws RunDirError.
void WriteProcessRecord(const std::filesystem::path& path, const ProcessRecord& record);
/// The record in `path`; std::nullopt when the file is missing or malformed.
std::optional<ProcessRecord> ReadProcessRecord(const std::filesystem::path& path);

/// The lock that marks a stack as up in a run directory: an exclusive flock on supervisor.pid,
/// which the kernel releases when the holder ends however it ends, so a crashed supervisor never
/// looks alive. Survives fork() (the daemon of `up --detach` inherits it). Move-only.
class SupervisorLock {
 public:
  /// @throws RunDirError naming the running supervisor when another process holds the lock.
  explicit SupervisorLock(const RunDir& dir);
  ~SupervisorLock();
  SupervisorLock(SupervisorLock&& other) noexcept;
  SupervisorLock& operator=(SupervisorLock&&) = delete;
  SupervisorLock(const SupervisorLock&) = delete;
  SupervisorLock& operator=(const SupervisorLock&) = delete;

  /// Records `pid` (the supervisor, after a fork) in the locked file.
  void WritePid(int pid);

 private:
  int fd_ = -1;
};

/// The supervisor holding `dir`'s lock, std::nullopt when none does (no stack up there).
std::optional<ProcessRecord> RunningSupervisor(const RunDir& dir);

}  // namespace msact::stack
