#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "msact/arm_state_t.hpp"
#include "msact/image_t.hpp"
#include "msact/policy_status_t.hpp"
#include "msact/sim_task_status_t.hpp"
#include "services/common/clock.h"
#include "services/common/lcm_node.h"
#include "services/common/stop_predicate.h"
#include "services/policy/runtime/inference_worker.h"
#include "services/policy/runtime/observation_assembler.h"
#include "services/policy/runtime/policy_backend.h"
#include "services/policy/runtime/temporal_ensembler.h"

namespace msact::policy {

/// When the command for a tick is published.
enum class AnswerMode {
  kImmediate,  ///< at once, from the chunks that cover the tick (real time; inference may lag)
  kWait,       ///< after the chunk predicted from this tick's observation (ACT's evaluation;
               ///< the sim's lockstep mode)
  kAuto,       ///< kWait while SIM_TASK_STATUS reports lockstep, else kImmediate
};
AnswerMode ParseAnswerMode(const std::string& name);

struct PolicyServiceConfig {
  AnswerMode answer = AnswerMode::kAuto;
  /// A frame is used with a state only if captured within this of it [us].
  int64_t max_frame_age_us = 100'000;
  double ensemble_k = 0.01;            ///< ACT's temporal-ensembling weight rate
  int64_t status_period_us = 500'000;  ///< POLICY_STATUS rate (2 Hz)
};

/// The policy as an LCM service (msact-policy serve). Subscribes ALOHA_STATE (the tick source:
/// one state per 50 Hz tick, its seq the tick counter), the CAMERA_<NAME> channels the
/// checkpoint needs and SIM_TASK_STATUS (episode boundaries, step mode); keeps only the newest
/// frame per camera; hands each complete observation to an InferenceWorker (never blocking LCM
/// handling, newest wins); temporally ensembles the resulting chunks against the ticks they
/// were predicted for; and publishes ALOHA_COMMAND for every tick it can answer (carrying the
/// observation's utime/seq), POLICY_CHUNK and POLICY_ATTENTION per inference, POLICY_STATUS at
/// status_period_us and the heartbeat.
///
/// A missing or stale camera, a wrong-sized frame or state, an undecodable JPEG: a rate-limited
/// log line, a counter, and no command for the tick (the arm side holds). Never a command from
/// stale or missing inputs.
///
/// The backend, node and clock are borrowed and must outlive the service. Run() and Poll() on
/// the thread that owns the node; inference runs on the worker's thread.
class PolicyService {
 public:
  PolicyService(const PolicyServiceConfig& config, PolicyBackend* backend, LcmNode* node,
                Clock* clock);
  ~PolicyService();

  /// Waits up to timeout_ms for LCM traffic or a finished inference and handles both.
  void Poll(int timeout_ms);
  /// Polls until `should_stop` says stop.
  void Run(const StopPredicate& should_stop);

  int64_t commands_published() const { return commands_published_; }
  int64_t ticks_without_command() const { return ticks_without_command_; }
  int64_t inferences() const { return inferences_; }
  int64_t observations_dropped() const { return observations_dropped_; }
  int64_t inference_errors() const { return inference_errors_; }
  /// ALOHA_STATE messages ignored because they came from a publisher other than the one followed.
  int64_t states_from_other_publisher() const { return states_from_other_publisher_; }
  const ObservationAssembler& assembler() const { return assembler_; }
  /// Stage and end-to-end latencies [ms] over the samples since the last POLICY_STATUS.
  policy_status_t MakeStatus() const;

 private:
  void OnState(const arm_state_t& msg, const ReceiveInfo& info);
  void OnFrame(const image_t& msg, const ReceiveInfo& info);
  void OnTaskStatus(const sim_task_status_t& msg, const ReceiveInfo& info);
  void OnInference(CompletedInference done);
  bool Waiting() const;
  void PublishCommand(int64_t tick, int64_t observation_utime, int64_t arrival_ns);
  void PublishChunkAndAttention(const CompletedInference& done);
  void PublishStatusIfDue();
  void NoCommand(const std::string& why);

  PolicyServiceConfig config_;
  PolicyBackend* backend_;
  LcmNode* node_;
  Clock* clock_;
  ObservationAssembler assembler_;
  TemporalEnsembler ensembler_;
  InferenceWorker worker_;
  std::vector<int> frame_width_, frame_height_;  // last seen full size per camera
  bool sim_lockstep_ = false;
  int64_t last_sim_tick_ = -1;
  int64_t last_state_seq_ = -1;
  int64_t last_state_arrival_ns_ = -1;  // [ns, monotonic] of the followed publisher's newest
  int64_t states_from_other_publisher_ = 0;
  int64_t owed_tick_ = -1;  // kWait: the tick whose answer awaits its inference
  int64_t owed_utime_ = 0;
  int64_t commands_published_ = 0;
  int64_t ticks_without_command_ = 0;
  int64_t inferences_ = 0;
  int64_t observations_dropped_ = 0;
  int64_t inference_errors_ = 0;
  RateLimitedLog problem_log_;
  int64_t next_status_utime_ = 0;
  int64_t status_seq_ = 0;
  // Per-stage latency samples since the last POLICY_STATUS [ms].
  std::vector<std::vector<float>> stage_samples_;
  std::vector<float> end_to_end_samples_;
};

}  // namespace msact::policy
