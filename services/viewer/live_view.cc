#include "services/viewer/live_view.h"

#include <nlohmann/json.hpp>

namespace msact::viewer {
namespace {

using nlohmann::json;

json SeriesJson(const JointSeries& series) {
  return {{"t_s", series.t_s}, {"values", series.values}};
}

json CameraJson(const CameraSummary& c) {
  json out = {
      {"name", c.name},       {"latest_seq", c.latest_seq}, {"latest_utime", c.latest_utime},
      {"width", c.width},     {"height", c.height},         {"fps", c.fps},
      {"age_ms", c.age_ms},   {"stale", c.stale},           {"frames", c.frames},
      {"dropped", c.dropped}, {"overlay", nullptr}};
  if (c.overlay) {
    json points = json::array(), future = json::array();
    for (const auto& p : c.overlay->points_px) points.push_back({p[0], p[1]});
    for (const auto& step : c.overlay->future_px) {
      json row = json::array();
      for (const auto& p : step) row.push_back({p[0], p[1]});
      future.push_back(std::move(row));
    }
    out["overlay"] = {{"frame_seq", c.overlay->frame_seq},
                      {"frame_utime", c.overlay->frame_utime},
                      {"attention_seq", c.overlay->attention_seq},
                      {"points_px", std::move(points)},
                      {"future_px", std::move(future)}};
  }
  return out;
}

// What is wrong, from the pieces a snapshot computes anyway: stale cameras, arms holding or
// faulted, silent or failing services, recorder errors.
std::vector<Banner> BannersOf(const std::vector<CameraSummary>& cameras, const JointPlot& plot,
                              const std::vector<ServiceHealth>& services,
                              const RecordingView& recording) {
  std::vector<Banner> out;
  for (const CameraSummary& c : cameras) {
    if (!c.stale) continue;
    out.push_back({"error", c.frames == 0
                                ? "camera " + c.name + " has sent no frame"
                                : "camera " + c.name + " is stale: no frame for " +
                                      std::to_string(static_cast<int>(c.age_ms)) + " ms"});
  }
  if (plot.holding_now) {
    out.push_back({"error", "arms are holding" +
                                (plot.status_detail.empty() ? "" : ": " + plot.status_detail)});
  }
  for (Banner& banner : ServiceBanners(services)) out.push_back(std::move(banner));
  if (!recording.error.empty()) out.push_back({"error", "recorder: " + recording.error});
  return out;
}

}  // namespace

LiveView::LiveView(const Config& config)
    : config_(config), cameras_(config.cameras), joints_(config.joints), health_(config.health) {}

void LiveView::OnHeartbeat(const service_heartbeat_t& heartbeat, int64_t recv_utime) {
  const int64_t rejected = health_.OnHeartbeat(heartbeat, recv_utime);
  if (rejected > 0) joints_.OnRejected(rejected, recv_utime);
}

void LiveView::OnTaskStatus(const sim_task_status_t& status, int64_t recv_utime) {
  task_ = status;
  task_recv_utime_ = recv_utime;
}

std::vector<Banner> LiveView::Banners(int64_t now_utime) const {
  return BannersOf(cameras_.Summaries(now_utime), joints_.Plot(now_utime),
                   health_.Services(now_utime), recording_.View(now_utime));
}

json LiveView::Snapshot(int64_t now_utime) const {
  const std::vector<CameraSummary> summaries = cameras_.Summaries(now_utime);
  json cameras = json::array();
  for (const CameraSummary& c : summaries) cameras.push_back(CameraJson(c));

  const JointPlot plot = joints_.Plot(now_utime);
  json joints = {{"names", plot.joint_names},         {"window_s", plot.window_s},
                 {"state", SeriesJson(plot.state)},   {"command", SeriesJson(plot.command)},
                 {"leader", SeriesJson(plot.leader)}, {"holding_t_s", plot.holding_t_s},
                 {"rejected_t_s", plot.rejected_t_s}, {"rejected_counts", plot.rejected_counts},
                 {"holding_now", plot.holding_now}};

  const std::vector<ServiceHealth> rows = health_.Services(now_utime);
  json services = json::array();
  for (const ServiceHealth& s : rows) {
    json metrics = json::object();
    for (const auto& [name, value] : s.metrics) metrics[name] = value;
    services.push_back({{"service", s.service},
                        {"host", s.host},
                        {"pid", s.pid},
                        {"state", s.state},
                        {"detail", s.detail},
                        {"uptime_s", s.uptime_s},
                        {"silent_for_s", s.silent_for_s},
                        {"silent", s.silent},
                        {"received_hz", s.received_hz},
                        {"received", s.received},
                        {"dropped", s.dropped},
                        {"invalid", s.invalid},
                        {"errors", s.errors},
                        {"restarts", s.restarts},
                        {"metrics", std::move(metrics)}});
  }

  json policy = nullptr;
  if (const auto& p = health_.policy_status()) {
    json stages = json::array();
    for (int i = 0; i < p->num_stages; ++i) {
      stages.push_back({{"name", p->stage_names[i]},
                        {"mean_ms", p->stage_mean_ms[i]},
                        {"p99_ms", p->stage_p99_ms[i]}});
    }
    policy = {{"variant", p->variant},
              {"checkpoint", p->checkpoint},
              {"device", p->device},
              {"stages", std::move(stages)},
              {"end_to_end_mean_ms", p->end_to_end_mean_ms},
              {"end_to_end_p99_ms", p->end_to_end_p99_ms},
              {"inferences", p->inferences},
              {"observations_dropped", p->observations_dropped},
              {"ticks_without_command", p->ticks_without_command}};
  }

  json task = nullptr;
  if (task_) {
    task = {{"task", task_->task},
            {"episode_seed", task_->episode_seed},
            {"tick", task_->tick},
            {"reward_stage", task_->reward_stage},
            {"max_reward_stage", task_->max_reward_stage},
            {"stage_name", task_->stage_name},
            {"success", task_->success},
            {"held_ticks", task_->held_ticks},
            {"age_ms", static_cast<double>(now_utime - task_recv_utime_) / 1000.0}};
  }

  const RecordingView r = recording_.View(now_utime);
  json recorder = {{"seen", r.recorder_seen},
                   {"state", r.state},
                   {"countdown_s", r.countdown_s},
                   {"episode_index", r.episode_index},
                   {"ticks", r.ticks},
                   {"dropped_ticks", r.dropped_ticks},
                   {"elapsed_s", r.elapsed_s},
                   {"path", r.path},
                   {"error", r.error},
                   {"task", r.task}};

  json banners = json::array();
  for (const Banner& b : BannersOf(summaries, plot, rows, r))
    banners.push_back({{"level", b.level}, {"text", b.text}});

  return {{"now_utime", now_utime},          {"allow_control", config_.allow_control},
          {"cameras", std::move(cameras)},   {"joints", std::move(joints)},
          {"services", std::move(services)}, {"policy", std::move(policy)},
          {"task", std::move(task)},         {"recorder", std::move(recorder)},
          {"banners", std::move(banners)}};
}

}  // namespace msact::viewer
