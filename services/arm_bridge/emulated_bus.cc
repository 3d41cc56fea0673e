#include "services/arm_bridge/emulated_bus.h"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "services/arm_bridge/serial_port.h"
#include "services/common/clock.h"

namespace msact::dxl {
namespace {

int64_t WireNs(size_t bytes, int baud_rate) {
  return baud_rate > 0 ? static_cast<int64_t>(bytes) * 10 * 1'000'000'000 / baud_rate : 0;
}

}  // namespace

EmulatedBusServer::EmulatedBusServer(EmulatedServoChain* chain, const EmulatedBusOptions& options)
    : chain_(chain), options_(options) {
  master_fd_ = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master_fd_ < 0 || grantpt(master_fd_) != 0 || unlockpt(master_fd_) != 0) {
    const std::string error = std::strerror(errno);
    if (master_fd_ >= 0) close(master_fd_);
    throw SerialError("cannot create a pseudo-terminal for the emulated servos: " + error);
  }
  char name[128] = {};
  ptsname_r(master_fd_, name, sizeof(name));
  pty_path_ = name;
  slave_fd_ = open(pty_path_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave_fd_ >= 0) {
    termios tio{};
    tcgetattr(slave_fd_, &tio);
    cfmakeraw(&tio);
    tcsetattr(slave_fd_, TCSANOW, &tio);
  }
  device_path_ = pty_path_;
  if (!options_.link_path.empty()) {
    struct stat st {};
    if (lstat(options_.link_path.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) {
      unlink(options_.link_path.c_str());
    }
    if (symlink(pty_path_.c_str(), options_.link_path.c_str()) != 0) {
      const std::string error = std::strerror(errno);
      close(slave_fd_);
      close(master_fd_);
      throw SerialError("cannot create " + options_.link_path + ": " + error);
    }
    device_path_ = options_.link_path;
  }
  thread_ = std::thread([this] { Run(); });
}

EmulatedBusServer::~EmulatedBusServer() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (!options_.link_path.empty()) unlink(options_.link_path.c_str());
  if (slave_fd_ >= 0) close(slave_fd_);
  if (master_fd_ >= 0) close(master_fd_);
}

void EmulatedBusServer::UnplugAdapter() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (master_fd_ >= 0) close(master_fd_);
  master_fd_ = -1;
}

void EmulatedBusServer::Reply(const std::vector<EmulatedServoChain::Reply>& replies,
                              int64_t start_ns) {
  const int baud = chain_->baud_rate();
  int64_t t = start_ns;
  for (const EmulatedServoChain::Reply& reply : replies) {
    t += reply.return_delay_us * 1000 + WireNs(reply.bytes.size(), baud);
    if (options_.wire_timing) DefaultClock().SleepUntilNs(t);
    size_t written = 0;
    while (written < reply.bytes.size()) {
      const ssize_t n =
          write(master_fd_, reply.bytes.data() + written, reply.bytes.size() - written);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return;
      written += static_cast<size_t>(n);
    }
  }
}

void EmulatedBusServer::Run() {
  prctl(PR_SET_TIMERSLACK, 1UL);  // precise wire timing: no 50 us default slack
  // Real servos never wait for a CPU; where the process may, give the emulated ones a real-time
  // priority so that a loaded machine does not turn into lost replies. Silently best effort.
  sched_param param{};
  param.sched_priority = 10;
  pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  PacketParser parser;
  uint8_t buffer[1024];
  while (!stop_) {
    pollfd pfd{master_fd_, POLLIN, 0};
    const int ready = poll(&pfd, 1, 2);
    const int64_t now = DefaultClock().MonotonicNs();
    chain_->AdvanceTo(now);
    if (ready <= 0 || !(pfd.revents & POLLIN)) continue;
    const ssize_t n = read(master_fd_, buffer, sizeof(buffer));
    if (n <= 0) continue;
    parser.Feed(buffer, static_cast<size_t>(n));
    while (true) {
      Packet packet;
      const PacketParser::Event event = parser.Next(&packet);
      if (event == PacketParser::Event::kNeedMore) break;
      int host_baud = 0;
      const int servo_baud = chain_->baud_rate();
      if (slave_fd_ >= 0 && GetTtyBaudRate(slave_fd_, &host_baud) &&
          std::abs(host_baud - servo_baud) > servo_baud / 33) {
        ++ignored_wrong_baud_;
        continue;
      }
      if (event == PacketParser::Event::kCrcError) {
        Reply(chain_->HandleCorrupted(packet.id), now);
        continue;
      }
      if (event != PacketParser::Event::kPacket || packet.is_status()) continue;
      const size_t request_bytes = EncodePacket(packet).size();
      Reply(chain_->Handle(packet, now), now + WireNs(request_bytes, servo_baud));
    }
  }
}

}  // namespace msact::dxl
