#include "services/camera/camera_service.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "services/camera/frame_timing.h"
#include "services/common/channels.h"
#include "services/common/robot_spec.h"

namespace msact::camera {
namespace {

constexpr int64_t kMetricsPeriodNs = 1'000'000'000;
constexpr int64_t kStartupPollNs = 10'000'000;

std::string Seconds(int64_t duration_ns) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f s", static_cast<double>(duration_ns) * 1e-9);
  return text;
}

}  // namespace

CameraService::CameraService(const CameraServiceConfig& config,
                             std::vector<std::unique_ptr<CameraSource>> sources, LcmNode* node)
    : config_(config),
      node_(node),
      clock_(&node->clock()),
      loop_(PeriodNs(config.rate_hz) / 1000, clock_) {
  ValidateConfig(config_);
  if (sources.size() != config_.cameras.size()) {
    throw std::invalid_argument("CameraService: one source per configured camera");
  }
  node_->SetState(service_heartbeat_t::STATE_STARTING);
  // Every device is opened before any thread starts, so a missing device or an unsupported
  // mode stops the service before anything runs (sources opened so far close as they unwind).
  for (size_t i = 0; i < sources.size(); ++i) {
    if (sources[i] == nullptr) throw std::invalid_argument("CameraService: null source");
    sources[i]->Open();
  }
  for (size_t i = 0; i < sources.size(); ++i) {
    const CameraConfig& camera = config_.cameras[i];
    CaptureWorker::Options options;
    options.camera_name = camera.name;
    options.width_px = camera.width_px;
    options.height_px = camera.height_px;
    options.encoding = config_.encoding;
    options.jpeg_quality = config_.jpeg_quality;
    options.stall_timeout_us = config_.stall_timeout_us;
    options.reopen_min_delay_us = config_.reopen_min_delay_us;
    options.reopen_max_delay_us = config_.reopen_max_delay_us;
    Camera entry;
    entry.config = camera;
    entry.channel = CameraChannel(camera.name);
    entry.worker = std::make_unique<CaptureWorker>(options, std::move(sources[i]), clock_);
    cameras_.push_back(std::move(entry));
  }
  WaitForFirstFrames();
  start_ns_ = clock_->MonotonicNs();
  window_start_ns_ = start_ns_;
  for (Camera& camera : cameras_) camera.last_cpu_ns = camera.worker->counters().cpu_ns;
  node_->SetState(service_heartbeat_t::STATE_RUNNING);
  for (const Camera& camera : cameras_) {
    spdlog::info("{}: publishing on {} at {} Hz ({})", camera.config.name, camera.channel,
                 config_.rate_hz, ToString(config_.encoding));
  }
}

CameraService::~CameraService() = default;

void CameraService::WaitForFirstFrames() {
  const int64_t deadline_ns = clock_->MonotonicNs() + config_.startup_timeout_us * 1000;
  while (true) {
    std::string missing;
    for (const Camera& camera : cameras_) {
      if (camera.worker->counters().captured > 0) continue;
      const CaptureStatus status = camera.worker->status();
      missing += (missing.empty() ? "" : "; ") + camera.config.name + ": no frame within " +
                 Seconds(config_.startup_timeout_us * 1000) + " of opening" +
                 (status.detail.empty() ? "" : " (" + status.detail + ")");
    }
    if (missing.empty()) return;
    if (clock_->MonotonicNs() >= deadline_ns) {
      throw CameraError(missing +
                        " — for USB cameras check bandwidth (MJPG, fewer cameras per "
                        "controller) and cabling");
    }
    clock_->SleepUntilNs(clock_->MonotonicNs() + kStartupPollNs);
  }
}

void CameraService::Run(const StopPredicate& should_stop) {
  // Tick on the grid the synthetic sources take their frames on, whenever this thread wakes.
  const int64_t period_ns = loop_.period_us() * 1000;
  const int64_t grid_ns = (clock_->MonotonicNs() / period_ns + 1) * period_ns;
  clock_->SleepUntilNs(grid_ns);
  loop_.StartAt(grid_ns + period_ns);
  // Publishing starts now, with the first frames already waiting: frames replaced in the slot
  // before this were never due.
  for (Camera& camera : cameras_) {
    camera.overwritten_before_start = camera.worker->counters().overwritten;
  }
  Tick();
  while (!StopRequested(should_stop)) {
    node_->HandleFor(0);
    loop_.Wait();
    Tick();
  }
  UpdateMetrics(clock_->MonotonicNs());
  for (Camera& camera : cameras_) camera.capture_at_stop = camera.worker->counters();
  node_->SetState(service_heartbeat_t::STATE_STOPPING);
  node_->PublishHeartbeat();
}

void CameraService::Tick() {
  for (size_t i = 0; i < cameras_.size(); ++i) {
    Camera& camera = cameras_[i];
    std::optional<ReadyFrame> frame = camera.worker->TakeNewest();
    if (!frame) continue;
    const int64_t publish_utime = clock_->NowUtime();
    const int64_t capture_utime = frame->msg.utime;
    const size_t bytes = frame->msg.data.size();
    if (!node_->Publish(camera.channel, &frame->msg)) {
      ++camera.publish_failures;
      continue;
    }
    ++camera.published;
    camera.window.AddPublished(publish_utime - capture_utime, frame->encode_us, bytes);
    if (observer_) observer_({i, capture_utime, publish_utime, frame->encode_us, bytes});
  }
  const int64_t now_ns = clock_->MonotonicNs();
  UpdateHealth(now_ns);
  if (now_ns - window_start_ns_ >= kMetricsPeriodNs) UpdateMetrics(now_ns);
}

int64_t CameraService::LastFrameNs(const Camera& camera) const {
  return std::max(camera.worker->counters().last_frame_ns, start_ns_);
}

std::string CameraService::StallDetail(const Camera& camera, int64_t now_ns) const {
  const CaptureStatus status = camera.worker->status();
  if (status.state == CaptureState::kEnded) return camera.config.name + ": " + status.detail;
  return camera.config.name + ": no frame for " + Seconds(now_ns - LastFrameNs(camera)) +
         (status.detail.empty() ? "" : " (" + status.detail + ")");
}

void CameraService::UpdateHealth(int64_t now_ns) {
  bool changed = false;
  for (Camera& camera : cameras_) {
    const bool stalled = camera.worker->status().state == CaptureState::kEnded ||
                         now_ns - LastFrameNs(camera) > config_.stall_timeout_us * 1000;
    if (stalled == camera.stalled) continue;
    changed = true;
    camera.stalled = stalled;
    if (stalled) {
      spdlog::warn("{} stalled: {}", camera.config.name, StallDetail(camera, now_ns));
    } else {
      spdlog::info("{}: delivering again ({} re-opens so far)", camera.config.name,
                   camera.worker->counters().reopens);
    }
  }
  // A change is reported at once, not at the next 1 Hz heartbeat.
  if (changed) {
    UpdateMetrics(now_ns);
    node_->PublishHeartbeat();
  }
}

void CameraService::UpdateMetrics(int64_t now_ns) {
  const int64_t window_ns = std::max<int64_t>(1, now_ns - window_start_ns_);
  window_start_ns_ = now_ns;
  std::string detail;
  for (size_t i = 0; i < cameras_.size(); ++i) {
    Camera& camera = cameras_[i];
    const std::string& name = camera.config.name;
    const WindowSummary w = camera.window.TakeSummary(window_ns);
    const CameraReport report = Report(i);
    const CaptureCounters& c = report.capture;
    node_->SetMetric(name + ".delivered_hz", w.delivered_hz);
    node_->SetMetric(name + ".published", static_cast<double>(report.published));
    node_->SetMetric(name + ".device_gap_frames", static_cast<double>(c.device_gap_frames));
    node_->SetMetric(name + ".service_drop_frames",
                     static_cast<double>(report.service_drop_frames()));
    node_->SetMetric(name + ".corrupt_frames", static_cast<double>(c.corrupt_frames));
    node_->SetMetric(name + ".encode_us_mean", w.encode_us_mean);
    node_->SetMetric(name + ".encode_us_max", w.encode_us_max);
    node_->SetMetric(name + ".latency_us_p50", w.latency_us_p50);
    node_->SetMetric(name + ".latency_us_p99", w.latency_us_p99);
    node_->SetMetric(name + ".frame_bytes_mean", w.frame_bytes_mean);
    node_->SetMetric(name + ".cpu_percent", 100.0 *
                                                static_cast<double>(c.cpu_ns - camera.last_cpu_ns) /
                                                static_cast<double>(window_ns));
    camera.last_cpu_ns = c.cpu_ns;
    node_->SetMetric(name + ".stalled", camera.stalled ? 1.0 : 0.0);
    node_->SetMetric(name + ".since_frame_ms",
                     static_cast<double>(now_ns - LastFrameNs(camera)) * 1e-6);
    node_->SetMetric(name + ".device_errors", static_cast<double>(c.device_errors));
    node_->SetMetric(name + ".reopens", static_cast<double>(c.reopens));
    node_->SetMetric(name + ".estimated_timestamps", static_cast<double>(c.estimated_timestamps));
    const int64_t errors = c.device_errors + c.corrupt_frames;
    node_->CountError(errors - camera.reported_errors);
    camera.reported_errors = errors;
    if (camera.stalled) detail += (detail.empty() ? "" : "; ") + StallDetail(camera, now_ns);
  }
  const RateLoopStats loop = loop_.stats();
  node_->SetMetric("publish_overruns", static_cast<double>(loop.overruns));
  node_->SetMetric("publish_jitter_us_p99", loop.p99_abs_jitter_us);
  if (node_->state() != service_heartbeat_t::STATE_STOPPING) {
    node_->SetState(
        detail.empty() ? service_heartbeat_t::STATE_RUNNING : service_heartbeat_t::STATE_DEGRADED,
        detail);
  }
}

CameraReport CameraService::Report(size_t camera) const {
  const Camera& c = cameras_.at(camera);
  CameraReport report;
  report.name = c.config.name;
  report.published = c.published;
  report.publish_failures = c.publish_failures;
  report.overwritten_before_start = c.overwritten_before_start;
  report.capture = c.capture_at_stop ? *c.capture_at_stop : c.worker->counters();
  report.stalled = c.stalled;
  return report;
}

}  // namespace msact::camera
