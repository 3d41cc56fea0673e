#include "services/policy/runtime/policy_service.h"

#include <poll.h>

#include <algorithm>
#include <numeric>

#include "msact/action_chunk_t.hpp"
#include "msact/arm_command_t.hpp"
#include "msact/attention_points_t.hpp"
#include "msact/modality_attention_t.hpp"
#include "msact/policy_status_t.hpp"
#include "msact/sim_control_t.hpp"
#include "services/common/channels.h"
#include "services/common/rate_loop.h"
#include "services/common/robot_spec.h"

namespace msact::policy {
namespace {

// [ns] a followed ALOHA_STATE publisher silent this long has stopped (10 ticks at 50 Hz).
constexpr int64_t kStateSourceSilenceNs = 200'000'000;

const char* const kStageNames[] = {"wait", "decode", "preprocess", "model", "post", "publish"};
constexpr int kNumStages = 6;

}  // namespace

AnswerMode ParseAnswerMode(const std::string& name) {
  if (name == "immediate") return AnswerMode::kImmediate;
  if (name == "wait") return AnswerMode::kWait;
  if (name == "auto") return AnswerMode::kAuto;
  throw std::invalid_argument("unknown answer mode '" + name + "' (auto, wait or immediate)");
}

PolicyService::PolicyService(const PolicyServiceConfig& config, PolicyBackend* backend,
                             LcmNode* node, Clock* clock)
    : config_(config),
      backend_(backend),
      node_(node),
      clock_(clock),
      assembler_(backend->camera_names(), {config.max_frame_age_us, backend->num_joints(), 0, 0}),
      ensembler_(backend->num_joints(), config.ensemble_k),
      worker_(backend),
      frame_width_(backend->camera_names().size(), 0),
      frame_height_(backend->camera_names().size(), 0),
      stage_samples_(kNumStages) {
  node_->Subscribe<arm_state_t>(
      kStateChannel, [this](const arm_state_t& m, const ReceiveInfo& i) { OnState(m, i); }, 1000);
  for (const std::string& camera : backend->camera_names()) {
    node_->Subscribe<image_t>(
        CameraChannel(camera), [this](const image_t& m, const ReceiveInfo& i) { OnFrame(m, i); },
        1000);
  }
  node_->Subscribe<sim_task_status_t>(
      kSimTaskStatusChannel,
      [this](const sim_task_status_t& m, const ReceiveInfo& i) { OnTaskStatus(m, i); }, 1000);
  node_->SetState(service_heartbeat_t::STATE_RUNNING);
}

PolicyService::~PolicyService() = default;

bool PolicyService::Waiting() const {
  return config_.answer == AnswerMode::kWait ||
         (config_.answer == AnswerMode::kAuto && sim_lockstep_);
}

void PolicyService::NoCommand(const std::string& why) {
  ++ticks_without_command_;
  node_->SetState(service_heartbeat_t::STATE_DEGRADED, why);
  int64_t suppressed = 0;
  if (problem_log_.ShouldLog(clock_->NowUtime(), &suppressed)) {
    spdlog::warn("no command: {} ({} similar ticks suppressed)", why, suppressed);
  }
}

void PolicyService::OnFrame(const image_t& msg, const ReceiveInfo&) {
  const auto& cameras = backend_->camera_names();
  const auto it = std::find(cameras.begin(), cameras.end(), msg.camera_name);
  if (it != cameras.end()) {
    frame_width_[it - cameras.begin()] = msg.width;
    frame_height_[it - cameras.begin()] = msg.height;
  }
  assembler_.OnFrame(msg);
}

void PolicyService::OnTaskStatus(const sim_task_status_t& msg, const ReceiveInfo&) {
  sim_lockstep_ = msg.step_mode == sim_control_t::STEP_MODE_LOCKSTEP;
  if (msg.tick < last_sim_tick_) {
    // A new episode: predictions for the old one must not leak into it.
    ensembler_.Reset();
  }
  last_sim_tick_ = msg.tick;
}

void PolicyService::OnState(const arm_state_t& msg, const ReceiveInfo&) {
  const int64_t arrival_ns = clock_->MonotonicNs();
  // One publisher is followed (its seq increases). A state not after it comes from another
  // publisher while the followed one is alive, and is ignored: answering both halved the command
  // rate, each one resetting the ensemble. Once the followed publisher has been silent for
  // kStateSourceSilenceNs, a lower seq is its restart (or a new rig) and is followed.
  if (msg.seq <= last_state_seq_) {
    if (arrival_ns - last_state_arrival_ns_ < kStateSourceSilenceNs) {
      ++states_from_other_publisher_;
      int64_t suppressed = 0;
      if (problem_log_.ShouldLog(clock_->NowUtime(), &suppressed)) {
        spdlog::warn(
            "ALOHA_STATE from two publishers: following the one at seq {}, ignoring seq {} ({} "
            "more suppressed); stop the other publisher",
            last_state_seq_, msg.seq, suppressed);
      }
      return;
    }
    spdlog::info("ALOHA_STATE restarted (seq {} after {}): following its new timeline", msg.seq,
                 last_state_seq_);
    ensembler_.Reset();
  }
  if (!assembler_.OnState(msg, arrival_ns)) {
    NoCommand("ALOHA_STATE has " + std::to_string(msg.num_joints) + " joints, the checkpoint " +
              std::to_string(backend_->num_joints()));
    return;
  }
  last_state_seq_ = msg.seq;
  last_state_arrival_ns_ = arrival_ns;
  Observation observation;
  std::string camera;
  switch (assembler_.Assemble(&observation, &camera)) {
    case AssembleStatus::kReady:
      break;
    case AssembleStatus::kNoState:
      return;
    case AssembleStatus::kMissingCamera:
      NoCommand("no frame yet on " + CameraChannel(camera));
      return;
    case AssembleStatus::kStaleCamera:
      NoCommand("camera " + camera + " is stale or silent (frame more than " +
                std::to_string(config_.max_frame_age_us / 1000) + " ms from the state)");
      return;
  }
  if (worker_.Submit(std::move(observation))) ++observations_dropped_;
  if (Waiting()) {
    owed_tick_ = msg.seq;
    owed_utime_ = msg.utime;
    return;
  }
  node_->SetState(service_heartbeat_t::STATE_RUNNING);
  if (ensembler_.Covers(msg.seq)) {
    PublishCommand(msg.seq, msg.utime, arrival_ns);
  } else {
    ++ticks_without_command_;  // the first inference has not finished yet
  }
}

void PolicyService::PublishCommand(int64_t tick, int64_t observation_utime, int64_t arrival_ns) {
  arm_command_t command;
  command.position.resize(backend_->num_joints());
  if (!ensembler_.ActionAt(tick, command.position.data())) return;
  command.utime = clock_->NowUtime();
  command.source = "policy";
  command.observation_utime = observation_utime;
  command.observation_seq = tick;
  command.num_joints = backend_->num_joints();
  command.auth_size = 0;
  node_->Publish(kCommandChannel, &command);
  ++commands_published_;
  end_to_end_samples_.push_back((clock_->MonotonicNs() - arrival_ns) / 1e6f);
}

void PolicyService::PublishChunkAndAttention(const CompletedInference& done) {
  const InferenceResult& r = done.result;
  action_chunk_t chunk;
  chunk.utime = clock_->NowUtime();
  chunk.observation_utime = done.observation_utime;
  chunk.observation_seq = done.observation_seq;
  chunk.step_period_us = aloha::kControlPeriodUs;
  chunk.num_steps = r.num_steps;
  chunk.num_joints = r.num_joints;
  chunk.actions.resize(r.num_steps);
  for (int i = 0; i < r.num_steps; ++i) {
    chunk.actions[i].assign(r.actions.begin() + i * r.num_joints,
                            r.actions.begin() + (i + 1) * r.num_joints);
  }
  node_->Publish(kChunkChannel, &chunk);
  if (!r.modality_intensity.empty()) {
    modality_attention_t modality;
    modality.utime = chunk.utime;
    modality.observation_utime = done.observation_utime;
    modality.observation_seq = done.observation_seq;
    modality.num_modalities = static_cast<int32_t>(r.modality_intensity.size());
    modality.modality_names = r.modality_names;
    modality.token_counts = r.modality_token_counts;
    modality.intensity = r.modality_intensity;
    node_->Publish(kModalityAttentionChannel, &modality);
  }
  const auto& attention = backend_->attention_camera_names();
  if (attention.empty()) return;
  attention_points_t points;
  points.utime = chunk.utime;
  points.observation_utime = done.observation_utime;
  points.observation_seq = done.observation_seq;
  points.num_cameras = static_cast<int32_t>(attention.size());
  points.num_points = backend_->num_points();
  points.num_future_steps = r.num_steps;
  const auto& cameras = backend_->camera_names();
  for (size_t a = 0; a < attention.size(); ++a) {
    const size_t c = std::find(cameras.begin(), cameras.end(), attention[a]) - cameras.begin();
    const int width = c < cameras.size() ? frame_width_[c] : 0;
    const int height = c < cameras.size() ? frame_height_[c] : 0;
    points.camera_names.push_back(attention[a]);
    points.image_width.push_back(width);
    points.image_height.push_back(height);
    points.frame_utime.push_back(c < done.frame_utime.size() ? done.frame_utime[c] : 0);
    std::vector<std::vector<float>> now(points.num_points), now_px(points.num_points);
    for (int n = 0; n < points.num_points; ++n) {
      const float x = r.current_points[a][2 * n], y = r.current_points[a][2 * n + 1];
      now[n] = {x, y};
      now_px[n] = {x * (width - 1), y * (height - 1)};
    }
    points.points_xy.push_back(now);
    points.points_px.push_back(now_px);
    std::vector<std::vector<std::vector<float>>> future(r.num_steps);
    for (int k = 0; k < r.num_steps; ++k) {
      future[k].resize(points.num_points);
      for (int n = 0; n < points.num_points; ++n) {
        const size_t i = (static_cast<size_t>(k) * points.num_points + n) * 2;
        future[k][n] = {r.future_points[a][i], r.future_points[a][i + 1]};
      }
    }
    points.future_xy.push_back(future);
  }
  node_->Publish(kAttentionChannel, &points);
}

void PolicyService::OnInference(CompletedInference done) {
  if (!done.ok) {
    ++inference_errors_;
    node_->CountError();
    NoCommand("inference failed: " + done.error);
    if (owed_tick_ == done.observation_seq) owed_tick_ = -1;
    return;
  }
  ++inferences_;
  const int64_t publish_start = clock_->MonotonicNs();
  ensembler_.AddChunk(done.observation_seq, done.result.actions, done.result.num_steps);
  if (owed_tick_ == done.observation_seq) {
    node_->SetState(service_heartbeat_t::STATE_RUNNING);
    PublishCommand(owed_tick_, owed_utime_, done.arrival_ns);
    owed_tick_ = -1;
  }
  PublishChunkAndAttention(done);
  const InferenceResult& r = done.result;
  const float stages[kNumStages] = {
      static_cast<float>((done.start_ns - done.arrival_ns) / 1e6),
      static_cast<float>(r.decode_ms),
      static_cast<float>(r.preprocess_ms),
      static_cast<float>(r.model_ms),
      static_cast<float>(r.post_ms),
      static_cast<float>((clock_->MonotonicNs() - publish_start) / 1e6)};
  for (int s = 0; s < kNumStages; ++s) stage_samples_[s].push_back(stages[s]);
}

policy_status_t PolicyService::MakeStatus() const {
  policy_status_t status;
  status.utime = clock_->NowUtime();
  status.variant = backend_->variant();
  status.device = backend_->device();
  status.num_stages = kNumStages;
  auto mean = [](const std::vector<float>& v) {
    return v.empty() ? 0.f : std::accumulate(v.begin(), v.end(), 0.f) / v.size();
  };
  for (int s = 0; s < kNumStages; ++s) {
    status.stage_names.push_back(kStageNames[s]);
    status.stage_mean_ms.push_back(mean(stage_samples_[s]));
    status.stage_p99_ms.push_back(static_cast<float>(Percentile(stage_samples_[s], 99)));
  }
  status.end_to_end_mean_ms = mean(end_to_end_samples_);
  status.end_to_end_p99_ms = static_cast<float>(Percentile(end_to_end_samples_, 99));
  status.inferences = inferences_;
  status.observations_dropped = observations_dropped_;
  status.queue_depth = worker_.queue_depth();
  status.commands_published = commands_published_;
  status.ticks_without_command = ticks_without_command_;
  return status;
}

void PolicyService::PublishStatusIfDue() {
  const int64_t now = clock_->NowUtime();
  if (now < next_status_utime_) return;
  next_status_utime_ = now + config_.status_period_us;
  policy_status_t status = MakeStatus();
  for (auto& samples : stage_samples_) samples.clear();
  end_to_end_samples_.clear();
  node_->Publish(kPolicyStatusChannel, &status);
  node_->SetMetric("commands_published", static_cast<double>(commands_published_));
  node_->SetMetric("ticks_without_command", static_cast<double>(ticks_without_command_));
  node_->SetMetric("inferences", static_cast<double>(inferences_));
  node_->SetMetric("observations_dropped", static_cast<double>(observations_dropped_));
  node_->SetMetric("frames_dropped", static_cast<double>(assembler_.frames_dropped()));
  node_->SetMetric("invalid_inputs", static_cast<double>(assembler_.invalid_inputs()));
  node_->SetMetric("inference_errors", static_cast<double>(inference_errors_));
  node_->SetMetric("states_from_other_publisher",
                   static_cast<double>(states_from_other_publisher_));
}

void PolicyService::Poll(int timeout_ms) {
  pollfd fds[2] = {{node_->lcm().getFileno(), POLLIN, 0}, {worker_.result_fd(), POLLIN, 0}};
  poll(fds, 2, timeout_ms);
  node_->HandleFor(0);
  if (auto done = worker_.TakeResult()) OnInference(std::move(*done));
  PublishStatusIfDue();
}

void PolicyService::Run(const StopPredicate& should_stop) {
  while (!StopRequested(should_stop)) Poll(100);
}

}  // namespace msact::policy
