// msact-arm-bridge: the one process that moves the real ALOHA arms (see services/arm_bridge/).
// main only maps flags onto config structs; the subcommands live in app.cc and benchmark.cc.
#include <CLI/CLI.hpp>

#include "services/arm_bridge/app.h"
#include "services/arm_bridge/benchmark.h"
#include "services/arm_control/gate_flags.h"
#include "services/common/exit_codes.h"
#include "services/common/flag_vocabulary.h"
#include "services/common/logging.h"
#include "services/common/service_options.h"

namespace {

using namespace msact;
using namespace msact::arm_bridge;

void AddRunFlags(CLI::App* run, RunConfig* config, std::string* mode, std::string* bus,
                 arm_control::GateFlags* gate_flags) {
  BridgeOptions& b = config->bridge;
  run->add_option("--mode", *mode,
                  "follower (obey ALOHA_COMMAND), teleop (leaders drive the "
                  "followers), passive (publish only)")
      ->capture_default_str();
  run->add_option("--bus", *bus,
                  "serial (U2D2 adapters at the configured ports), emulated (servo chains "
                  "behind pseudo-terminals, no hardware) or mirror (no servos: the goals "
                  "become the state)")
      ->capture_default_str();
  run->add_option("--arm-config", config->arm_config,
                  "servo IDs, ports and gripper geometry (config/arm_bridge/aloha.json); default: "
                  "ALOHA's layout")
      ->check(CLI::ExistingFile);
  run->add_option("--port-dir", config->port_dir,
                  "look for the configured port names in this directory (msact-arm-bridge "
                  "emulate --link-dir)");
  arm_control::AddGateFlags(run, &b.gate, gate_flags);
  run->add_flag("--accept-chunks", b.accept_chunks,
                "also execute POLICY_CHUNK action chunks (not with --auth-key-file)");
  run->add_flag("!--no-ensemble", b.chunks.temporal_ensemble,
                "execute the newest chunk instead of ACT's temporal ensemble");
  run->add_flag("!--no-ceremonies", b.ceremonies,
                "skip the slow moves to the start pose and, at exit, to the safe pose");
  run->add_option("--ceremony-speed", b.ceremony_speed_rad_s,
                  "joint speed of the ceremonies [rad/s]")
      ->capture_default_str();
  run->add_flag("!--keep-torque", b.torque_off_on_exit, "leave torque on at exit");
  run->add_flag("--park-leaders", b.park_leaders,
                "also move the leaders to their safe pose at exit");
  run->add_flag("!--no-auto-recover", b.auto_recover,
                "do not re-enable an arm whose servos answer again after a communication fault");
  run->add_flag("--reboot-on-hardware-error", b.reboot_on_hardware_error,
                "reboot servos that latch a hardware error (e.g. gripper overload) and go on");
  run->add_option("--bus-retries", config->rig.bus.retries, "retries of a failed transaction")
      ->capture_default_str();
  AddDurationOption(run, "--bus-timeout-margin", &config->rig.bus.timeout_margin_us,
                    "added to a transaction's wire time before it times out");
  run->add_option("--fault-after-missed-reads", config->rig.arm.fault_after_missed_reads,
                  "consecutive failed reads before an arm faults and holds")
      ->capture_default_str();
  run->add_flag("!--no-wire-timing", config->emulated_wire_timing,
                "emulated bus: answer at once instead of at 1 Mbps");
  run->add_flag("--emulated-leader-motion", config->emulated_leader_motion,
                "emulated teleop: the leaders move slowly on their own");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"msact-arm-bridge: Dynamixel Protocol 2.0 bridge to the ALOHA arms"};
  app.require_subcommand(1);
  CommonOptions common;
  AddCommonOptions(&app, &common);

  RunConfig run_config;
  std::string mode = "follower", bus = "serial";
  arm_control::GateFlags gate_flags;
  CLI::App* run = app.add_subcommand("run", "run the bridge")->fallthrough();
  AddRunFlags(run, &run_config, &mode, &bus, &gate_flags);

  EmulateConfig emulate_config;
  CLI::App* emulate =
      app.add_subcommand("emulate", "serve emulated arms on pseudo-terminals")->fallthrough();
  emulate
      ->add_option("--link-dir", emulate_config.link_dir,
                   "create symlinks named like the configured ports here")
      ->required();
  emulate->add_option("--arm-config", emulate_config.arm_config, "as for run")
      ->check(CLI::ExistingFile);
  emulate->add_flag("!--no-leaders", emulate_config.leaders, "followers only");
  emulate->add_flag("!--no-wire-timing", emulate_config.wire_timing, "answer at once");

  ScanConfig scan_config;
  CLI::App* scan = app.add_subcommand("scan", "ping every servo on one adapter")->fallthrough();
  scan->add_option("--port", scan_config.port, "e.g. /dev/ttyDXL_puppet_left")->required();
  scan->add_option("--baud", scan_config.baud_rate, "bit/s")->capture_default_str();

  std::string key_path;
  bool force = false;
  CLI::App* keygen = app.add_subcommand("keygen", "write a new command key")->fallthrough();
  keygen->add_option("--out", key_path, "key file to create (mode 0600)")->required();
  keygen->add_flag("--force", force, "overwrite an existing file");

  BenchConfig bench_config;
  CLI::App* bench =
      app.add_subcommand("bench", "bus cycle, loop jitter, command latency")->fallthrough();
  bench->add_option("--cycles", bench_config.bus_cycles, "bus cycles per case")
      ->capture_default_str();
  AddDurationOption(bench, "--duration", &bench_config.loop_seconds,
                    "length of the loop benchmark");
  bench->add_flag("!--no-wire-timing", bench_config.wire_timing, "emulator answers at once");

  if (const auto status = msact::ParseFlags(&app, argc, argv)) return *status;
  return RunMain("msact-arm-bridge", [&] {
    SetupLogging("msact-arm-bridge", common.log_level);
    if (*run) {
      run_config.common = common;
      if (!ParseBridgeMode(mode, &run_config.bridge.mode)) throw ConfigError("--mode: " + mode);
      run_config.bus = ParseBusKind(bus);
      arm_control::ApplyGateFlags(gate_flags, &run_config.bridge.gate);
      return RunBridge(run_config);
    }
    if (*emulate) {
      emulate_config.common = common;
      return RunEmulator(emulate_config);
    }
    if (*scan) return RunScan(scan_config);
    if (*keygen) return RunKeygen(key_path, force);
    bench_config.common = common;
    return RunBenchmark(bench_config);
  });
}
