#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "services/arm_bridge/emulated_servo_chain.h"

namespace msact::dxl {

struct EmulatedBusOptions {
  /// Pace replies as a real bus would: the instruction's and each status packet's bytes take
  /// 10 bits each at the servos' baud rate, plus their Return Delay Time. (USB latency of a real
  /// U2D2 is not added.) Off: replies are written at once.
  bool wire_timing = true;
  /// Optional symlink to the pseudo-terminal (e.g. /tmp/ttyDXL_puppet_left), replaced if it is
  /// a symlink already and removed again on destruction.
  std::string link_path;
};

/// An EmulatedServoChain behind a pseudo-terminal: the bridge opens device_path() with the same
/// SerialPort it uses for a U2D2, and this server answers what it writes. If the host's line
/// rate differs from the servos' Baud Rate register, instructions are ignored, as servos ignore
/// garbage at the wrong rate.
///
/// Starts one thread in the constructor that owns the pty master; the destructor stops and
/// joins it. The chain is borrowed and must outlive the server.
class EmulatedBusServer {
 public:
  /// @throws SerialError when no pseudo-terminal can be created.
  EmulatedBusServer(EmulatedServoChain* chain, const EmulatedBusOptions& options);
  ~EmulatedBusServer();
  EmulatedBusServer(const EmulatedBusServer&) = delete;
  EmulatedBusServer& operator=(const EmulatedBusServer&) = delete;

  /// The path to open: the symlink if one was asked for, else /dev/pts/N.
  const std::string& device_path() const { return device_path_; }
  const std::string& pty_path() const { return pty_path_; }
  int64_t ignored_wrong_baud() const { return ignored_wrong_baud_.load(); }

  /// The adapter leaves the USB bus: the pty's master closes, so the port's writes and reads
  /// fail as a hung-up tty's do (EIO). Nothing answers again until a new server is made, as a
  /// replugged adapter is a new device.
  void UnplugAdapter();

 private:
  void Run();
  void Reply(const std::vector<EmulatedServoChain::Reply>& replies, int64_t start_ns);

  EmulatedServoChain* chain_;
  EmulatedBusOptions options_;
  int master_fd_ = -1;
  int slave_fd_ = -1;  // kept open so the pty survives the bridge closing and reopening it
  std::string pty_path_;
  std::string device_path_;
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> ignored_wrong_baud_{0};
  std::thread thread_;
};

}  // namespace msact::dxl
