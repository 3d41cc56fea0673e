#pragma once

#include <string>
#include <vector>

namespace msact::experiment {

/// [ms] how long Stop waits after SIGTERM before SIGKILL, unless a child is given another.
constexpr int kDefaultStopTimeoutMs = 10'000;

/// A program the experiment runs, with stdout and stderr appended to a log file, in a process
/// group of its own (signals from the terminal reach the runner only). The child gets SIGTERM
/// when this process dies (PR_SET_PDEATHSIG), so a runner killed with SIGKILL leaves nothing
/// running for long: a training ends its step and checkpoints it, holding the runner's inherited
/// `.lock` until it exits. Terminates the child (SIGTERM, then SIGKILL after `stop_timeout_ms`)
/// when destroyed while it runs. Not thread-safe.
class ChildProcess {
 public:
  /// Starts argv[0] (a path) with the given arguments. @throws std::runtime_error when it cannot
  /// be started (missing executable, unwritable log).
  ChildProcess(const std::vector<std::string>& argv, const std::string& log_path,
               int stop_timeout_ms = kDefaultStopTimeoutMs);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// True while it runs; reaps it when it has exited.
  bool Running();
  /// Blocks until it exits (polling `Running`) and returns its exit code; a signal gives
  /// 128 + the signal number, as a shell reports it.
  int Wait();
  /// SIGTERM, then SIGKILL after the stop timeout; returns the exit code.
  int Stop();
  int pid() const { return pid_; }

 private:
  int pid_ = -1;
  int exit_code_ = -1;
  int stop_timeout_ms_;
};

/// The commit `binary --version` prints (msact-sim and msact-policy print theirs), so a stage's
/// record names the code of the programs that made its results and not only the runner's;
/// "unknown" when it prints nothing or fails.
std::string BinaryBuild(const std::string& binary);

}  // namespace msact::experiment
