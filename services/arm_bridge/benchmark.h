#pragma once

#include <string>

#include "services/common/service_options.h"

namespace msact::arm_bridge {

struct BenchConfig {
  CommonOptions common;
  std::string arm_config;    ///< empty: ArmBridgeConfig::Aloha()
  int bus_cycles = 2000;     ///< sync read + sync write cycles timed per case
  double loop_seconds = 10;  ///< [s] of the 50 Hz follower loop with a lockstep "policy"
  bool wire_timing = true;   ///< the emulator paces bytes at the servos' 1 Mbps
};

/// `msact-arm-bridge bench`: prints the bus cycle time (one arm, and both arms in parallel) on
/// the emulated chain at 1 Mbps wire timing, the 50 Hz loop's period error (p50/p99), and the
/// command-to-goal-write latency with a policy stand-in answering every ALOHA_STATE over udpm.
/// Returns the exit code.
int RunBenchmark(const BenchConfig& config);

}  // namespace msact::arm_bridge
