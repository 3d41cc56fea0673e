#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "msact/action_chunk_t.hpp"
#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "services/arm_bridge/arm_interface.h"
#include "services/arm_bridge/chunk_executor.h"
#include "services/arm_control/command_gate.h"
#include "services/arm_control/rejection_log.h"
#include "services/common/channels.h"
#include "services/common/lcm_node.h"
#include "services/common/logging.h"
#include "services/common/stop_predicate.h"

namespace msact::arm_bridge {

/// Thrown when the bridge cannot start: an arm does not configure, options contradict.
class BridgeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class BridgeMode {
  kFollower,  ///< followers obey ALOHA_COMMAND (and POLICY_CHUNK if enabled)
  kTeleop,    ///< followers copy the leaders; the action goes out on ALOHA_COMMAND
  kPassive,   ///< read and publish only: no torque changes, no goal writes
};
bool ParseBridgeMode(const std::string& text, BridgeMode* mode);
const char* BridgeModeName(BridgeMode mode);

struct BridgeOptions {
  BridgeMode mode = BridgeMode::kFollower;
  /// The command contract (who may command, freshness, order, limits, step clamp, start-up
  /// guard, watchdog and hold); its key (if any) also signs the commands teleop publishes.
  arm_control::CommandGateOptions gate;
  /// Also execute POLICY_CHUNK (action chunks carry no MAC: refused together with a key).
  bool accept_chunks = false;
  ChunkExecutorOptions chunks;
  std::string teleop_source = "teleop";
  /// Start-up: move to the start pose (grippers to rest) slowly; shut-down: to the safe pose,
  /// then torque off. Off skips the motion (torque still goes on / off).
  bool ceremonies = true;
  double ceremony_speed_rad_s = 0.6;     ///< [rad/s] joint speed of both ceremonies
  double ceremony_min_duration_s = 1.0;  ///< [s]
  bool torque_off_on_exit = true;
  bool park_leaders = false;  ///< also move the leaders to their safe pose at shut-down
  /// Re-enable an arm whose servos answer again after a communication fault.
  bool auto_recover = true;
  /// Reboot servos that latch a hardware error (the gripper's overload, typically) and go on.
  bool reboot_on_hardware_error = false;
};

/// Figures of the running bridge, also published as heartbeat metrics.
struct BridgeStats {
  int64_t ticks = 0;
  int64_t goal_writes = 0;
  int64_t commands_ignored_not_ready = 0;
  int64_t chunks_accepted = 0;
  int64_t chunks_rejected = 0;
  int64_t recoveries = 0;
  double period_error_p50_us = 0;  ///< |tick period - 20 ms|
  double period_error_p99_us = 0;
  double bus_cycle_p50_us = 0;  ///< read of all arms + goal write
  double bus_cycle_p99_us = 0;
  double command_latency_p50_us = 0;  ///< LCM receive of a command -> its goal written
  double command_latency_p99_us = 0;
  double command_age_p50_us = 0;  ///< command utime -> its goal written (includes transport)
  double command_age_p99_us = 0;
};

/// The arm bridge's loop: reads every arm once per 50 Hz tick, publishes ALOHA_STATE (and
/// ALOHA_LEADER_STATE), and moves the followers according to the mode, through the command
/// contract msact-sim applies too (arm_control::CommandGate: filter, limits, step clamp,
/// start-up guard, watchdog and hold), then the per-arm fault gate.
/// A command is written the moment it arrives (the step limit scales with the time since the
/// previous write), so command-to-goal latency is the filter plus one sync write.
///
/// One thread: Run() owns the rate loop and polls LCM between ticks; handlers run inside it.
/// The robot config, arms, node and clock are borrowed and must outlive the bridge. Leaders
/// may be null except in teleop. The constructor subscribes on the node (ALOHA_COMMAND, and
/// POLICY_CHUNK if enabled): the node must not dispatch messages after the bridge is destroyed.
class ArmBridge {
 public:
  /// @throws BridgeError for contradicting options (chunks with a key, teleop without leaders).
  ArmBridge(const BridgeOptions& options, const RobotConfig* robot,
            std::array<ArmInterface*, aloha::kNumArms> followers,
            std::array<ArmInterface*, aloha::kNumArms> leaders, LcmNode* node,
            Clock* clock = &DefaultClock());
  ArmBridge(const ArmBridge&) = delete;
  ArmBridge& operator=(const ArmBridge&) = delete;

  /// Configures the arms, turns torque on and runs the start-up ceremony (teleop: then torque
  /// off the leaders); `should_stop` cuts the start-up move short (Stop parks the arms next).
  /// @throws BridgeError when an arm cannot be configured.
  void Start(const StopPredicate& should_stop = {});
  /// Ticks at 50 Hz until `should_stop` says stop.
  void Run(const StopPredicate& should_stop);
  /// The shut-down ceremony: healthy arms to their safe pose, then torque off.
  void Stop();
  /// One tick without waiting (Run calls it; tests drive it directly).
  void Tick();
  /// Handles queued LCM messages now (tests; Run does this between ticks).
  void HandleMessages() { node_->Drain(); }
  /// Refreshes the heartbeat's metrics and state now (Run does it twice a second).
  void UpdateMetrics();

  bool ready() const { return ready_; }
  bool holding() const { return gate_.holding(); }
  BridgeStats stats() const;
  const arm_control::CommandGate& gate() const { return gate_; }
  /// The 14-vector last written as goals [command units].
  const JointVector& last_goal() const { return gate_.last_goal(); }

 private:
  std::vector<ArmInterface*> ActiveArms() const;
  void ReadArms();
  void RecoverArms();
  arm_state_t MakeState(const std::array<ArmInterface*, aloha::kNumArms>& arms, bool followers);
  void PublishStates();
  void OnCommand(const arm_command_t& msg, const ReceiveInfo& info);
  void OnChunk(const action_chunk_t& msg, const ReceiveInfo& info);
  /// Evaluates the watchdog for the tick of state `seq` (a chunk covering it feeds it); on a
  /// change to or from holding, logs it and publishes the heartbeat at once.
  void UpdateHold(int64_t seq);
  std::optional<JointVector> FollowerTarget();
  /// Sets the heartbeat state from faults and the hold.
  void ReportServiceState();
  void WriteFollowers(const JointVector& target);
  /// Writes a just-accepted command or chunk at once (unless the last write was too recent).
  void WriteNewInput();
  /// Moves arms to per-arm targets [command units] slowly, reading and publishing as it goes.
  /// `should_stop` cuts it short.
  void MoveSlowly(const std::vector<std::pair<ArmInterface*, std::array<double, 7>>>& targets,
                  const std::string& what, const StopPredicate& should_stop);
  static std::array<double, aloha::kJointsPerArm> CommandUnits(const ArmInterface& arm);
  JointVector FollowerCommandUnits() const;

  BridgeOptions options_;
  const RobotConfig* robot_;
  std::array<ArmInterface*, aloha::kNumArms> followers_;
  std::array<ArmInterface*, aloha::kNumArms> leaders_;
  LcmNode* node_;
  Clock* clock_;
  arm_control::CommandGate gate_;
  ChunkExecutor chunks_;
  arm_control::RejectionLog reject_log_;
  RateLimitedLog chunk_reject_log_;

  bool ready_ = false;
  int64_t last_write_ns_ = -1;
  bool command_pending_ = false;  // accepted but not yet written
  bool chunk_is_newest_ = false;
  int64_t pending_recv_utime_ = 0;  // receive time of the command not yet written
  int64_t pending_command_utime_ = 0;
  int64_t teleop_seq_ = 0;                   // seq of the commands teleop publishes
  int64_t tick_seq_ = -1;                    // seq of the ALOHA_STATE published this tick
  std::map<int64_t, int64_t> observations_;  // our ALOHA_STATE seq -> utime (recent ticks)
  int64_t last_tick_ns_ = -1;
  BridgeStats stats_;
  /// The most recent samples of a figure, for its percentiles.
  class Window {
   public:
    void Add(double value);
    double Percentile(double p) const;

   private:
    static constexpr size_t kCapacity = 3000;
    std::vector<float> values_;
    size_t next_ = 0;
  };
  Window period_errors_us_;
  Window bus_cycles_us_;
  Window latencies_us_;
  Window ages_us_;
  std::array<int64_t, 4> next_recovery_ns_{};
  std::string phase_detail_;  // status detail while not ready (ceremonies)
  std::string faults_;        // of the arms, as of the last UpdateMetrics
};

}  // namespace msact::arm_bridge
