#include "services/experiment/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace msact::experiment {

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const std::string& log_path,
                           int stop_timeout_ms)
    : stop_timeout_ms_(stop_timeout_ms) {
  if (argv.empty()) throw std::runtime_error("no command to run");
  if (access(argv[0].c_str(), X_OK) != 0) {
    throw std::runtime_error("cannot run " + argv[0] + ": " + std::strerror(errno));
  }
  const int log = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log < 0) throw std::runtime_error("cannot open " + log_path + ": " + std::strerror(errno));
  std::vector<char*> args;
  for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ < 0) {
    close(log);
    throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  }
  if (pid_ == 0) {
    // Only async-signal-safe calls from here to exec. The runner's shutdown handler would
    // swallow the death signal until exec.
    struct sigaction default_action {};
    default_action.sa_handler = SIG_DFL;
    sigaction(SIGINT, &default_action, nullptr);
    sigaction(SIGTERM, &default_action, nullptr);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);  // the runner died before the line above
    // A process group of its own: the terminal's Ctrl-C, hang-up or Ctrl-Z reaches the runner
    // only, and the child's SIGTERM comes from the runner (Stop's, or the one it dies with).
    setpgid(0, 0);
    const int null_in = open("/dev/null", O_RDONLY);
    if (null_in >= 0) dup2(null_in, STDIN_FILENO);
    dup2(log, STDOUT_FILENO);
    dup2(log, STDERR_FILENO);
    execv(args[0], args.data());
    _exit(127);
  }
  close(log);
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && exit_code_ < 0) Stop();
}

bool ChildProcess::Running() {
  if (exit_code_ >= 0) return false;
  int status = 0;
  const pid_t done = waitpid(pid_, &status, WNOHANG);
  if (done == 0) return true;
  if (done < 0) {
    exit_code_ = 255;  // not our child any more: nothing to wait for
    return false;
  }
  exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return false;
}

int ChildProcess::Wait() {
  while (Running()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return exit_code_;
}

int ChildProcess::Stop() {
  if (!Running()) return exit_code_;
  kill(pid_, SIGTERM);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(stop_timeout_ms_);
  while (Running() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (Running()) kill(pid_, SIGKILL);
  return Wait();
}

std::string BinaryBuild(const std::string& binary) {
  std::string quoted = "'";
  for (char c : binary) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  quoted += "'";
  std::FILE* pipe = ::popen((quoted + " --version 2>/dev/null").c_str(), "r");
  if (pipe == nullptr) return "unknown";
  std::string out;
  char buffer[256];
  while (std::fgets(buffer, sizeof(buffer), pipe) != nullptr) out += buffer;
  const int status = ::pclose(pipe);
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return status == 0 && !out.empty() && out.find('\n') == std::string::npos ? out : "unknown";
}

}  // namespace msact::experiment
