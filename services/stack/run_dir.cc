#include "services/stack/run_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace msact::stack {

namespace fs = std::filesystem;

namespace {

// Fields 3.. of /proc/<pid>/stat (fields[0] is field 3, the state); empty when there is none.
std::vector<std::string> StatFields(const std::string& pid) {
  std::ifstream stat("/proc/" + pid + "/stat");
  std::string text;
  if (!std::getline(stat, text)) return {};
  // Field 2 (comm) may hold spaces and parentheses: the fields after it start after the last ')'.
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return {};
  std::istringstream rest(text.substr(close + 1));
  std::vector<std::string> fields;
  for (std::string field; fields.size() < 20 && rest >> field;) fields.push_back(field);
  return fields;
}

// A zombie (Z) or dead (X) process has ended already.
bool Ended(const std::vector<std::string>& fields) {
  return fields.empty() || fields[0] == "Z" || fields[0] == "X";
}

constexpr size_t kPgrpField = 2;        // field 5
constexpr size_t kStartTimeField = 19;  // field 22

}  // namespace

std::optional<ProcessRecord> DescribeProcess(int pid) {
  if (pid <= 0) return std::nullopt;
  const std::vector<std::string> fields = StatFields(std::to_string(pid));
  if (Ended(fields) || fields.size() <= kStartTimeField) return std::nullopt;
  return ProcessRecord{pid, std::stoull(fields[kStartTimeField])};
}

bool ProcessGroupAlive(int pgid) {
  if (pgid <= 0) return false;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator("/proc", error)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || !std::isdigit(static_cast<unsigned char>(name[0]))) continue;
    const std::vector<std::string> fields = StatFields(name);
    if (!Ended(fields) && fields.size() > kPgrpField &&
        fields[kPgrpField] == std::to_string(pgid)) {
      return true;
    }
  }
  return false;
}

bool IsAlive(const ProcessRecord& record) {
  const std::optional<ProcessRecord> now = DescribeProcess(record.pid);
  return now && now->start_ticks == record.start_ticks;
}

void RunDir::CreateDirectories() const {
  std::error_code error;
  fs::create_directories(LogDir(), error);
  if (!error) fs::create_directories(root_ / "pids", error);
  if (error) throw RunDirError("cannot create " + root_.string() + ": " + error.message());
}

void RunDir::RotateLogs(const std::vector<std::string>& services) const {
  std::vector<fs::path> logs = {SupervisorLog()};
  for (const std::string& service : services) logs.push_back(ServiceLog(service));
  for (const fs::path& log : logs) {
    std::error_code ignored;  // no log yet is fine
    fs::rename(log, log.string() + ".1", ignored);
  }
}

fs::path DefaultRunDir(const std::string& stack_name, const std::string& xdg_state_home,
                       const std::string& home) {
  if (!xdg_state_home.empty()) return fs::path(xdg_state_home) / "msact" / stack_name;
  if (!home.empty()) return fs::path(home) / ".local" / "state" / "msact" / stack_name;
  throw RunDirError("neither XDG_STATE_HOME nor HOME is set: pass --run-dir");
}

void WriteProcessRecord(const fs::path& path, const ProcessRecord& record) {
  const fs::path temporary = path.string() + ".tmp";
  {
    std::ofstream out(temporary, std::ios::trunc);
    out << record.pid << " " << record.start_ticks << "\n";
    if (!out) throw RunDirError("cannot write " + temporary.string());
  }
  std::error_code error;
  fs::rename(temporary, path, error);
  if (error) throw RunDirError("cannot write " + path.string() + ": " + error.message());
}

std::optional<ProcessRecord> ReadProcessRecord(const fs::path& path) {
  std::ifstream in(path);
  ProcessRecord record;
  if (!(in >> record.pid >> record.start_ticks) || record.pid <= 0) return std::nullopt;
  return record;
}

SupervisorLock::SupervisorLock(const RunDir& dir) {
  const std::string path = dir.SupervisorPidFile().string();
  // O_CLOEXEC: the services must not inherit the lock, or it would outlive the supervisor.
  fd_ = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw RunDirError("cannot open " + path + ": " + std::strerror(errno));
  if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    close(fd_);
    fd_ = -1;
    const std::optional<ProcessRecord> holder = ReadProcessRecord(path);
    throw RunDirError("the stack is already up in " + dir.root().string() + " (supervisor pid " +
                      (holder ? std::to_string(holder->pid) : std::string("unknown")) +
                      "): msact-stack down first");
  }
}

SupervisorLock::~SupervisorLock() {
  if (fd_ >= 0) close(fd_);
}

SupervisorLock::SupervisorLock(SupervisorLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }

void SupervisorLock::WritePid(int pid) {
  const std::optional<ProcessRecord> record = DescribeProcess(pid);
  const std::string text =
      std::to_string(pid) + " " + std::to_string(record ? record->start_ticks : 0) + "\n";
  // In place: renaming another file over it would leave the lock on an unlinked inode.
  if (ftruncate(fd_, 0) != 0 ||
      pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    throw RunDirError(std::string("cannot write the supervisor pid: ") + std::strerror(errno));
  }
}

std::optional<ProcessRecord> RunningSupervisor(const RunDir& dir) {
  const std::string path = dir.SupervisorPidFile().string();
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  const bool held = flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  close(fd);  // also drops the shared lock if we got it
  if (!held) return std::nullopt;
  return ReadProcessRecord(path);
}

}  // namespace msact::stack
