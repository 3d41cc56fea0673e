#include "services/camera/capture_worker.h"

#include <time.h>

#include <algorithm>
#include <utility>

#include <spdlog/spdlog.h>

namespace msact::camera {
namespace {

// Sleeps in slices no longer than this, so a stop request is seen promptly.
constexpr int64_t kMaxSleepSliceNs = 50'000'000;

}  // namespace

CaptureWorker::CaptureWorker(const Options& options, std::unique_ptr<CameraSource> source,
                             Clock* clock)
    : options_(options),
      source_(std::move(source)),
      clock_(clock),
      encoder_(options.camera_name, options.width_px, options.height_px, options.encoding,
               options.jpeg_quality),
      backoff_(options.reopen_min_delay_us, options.reopen_max_delay_us),
      last_activity_ns_(clock->MonotonicNs()),
      thread_([this] { Run(); }) {}

CaptureWorker::~CaptureWorker() {
  stop_ = true;
  thread_.join();
  source_->Close();
}

std::optional<ReadyFrame> CaptureWorker::TakeNewest() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::optional<ReadyFrame> frame = std::move(slot_);
  slot_.reset();
  return frame;
}

CaptureCounters CaptureWorker::counters() const {
  CaptureCounters c;
  c.captured = captured_;
  c.device_gap_frames = device_gap_frames_;
  c.overwritten = overwritten_;
  c.encode_failures = encode_failures_;
  c.corrupt_frames = corrupt_frames_;
  c.estimated_timestamps = estimated_timestamps_;
  c.device_errors = device_errors_;
  c.reopens = reopens_;
  c.cpu_ns = cpu_ns_;
  c.last_frame_ns = last_frame_ns_;
  return c;
}

CaptureStatus CaptureWorker::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void CaptureWorker::SetStatus(CaptureState state, const std::string& detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_ = {state, detail};
}

void CaptureWorker::Run() {
  CapturedFrame frame;
  while (!stop_) {
    if (!open_) {
      TryReopen();
    } else {
      const ReadResult result = source_->Read(&frame);
      switch (result.status) {
        case ReadStatus::kFrame:
          OnFrame(&frame);
          // Frames that cannot be used (wrong size, bad JPEG) are no better than none.
          [[fallthrough]];
        case ReadStatus::kTimeout:
          if (clock_->MonotonicNs() - last_activity_ns_ > options_.stall_timeout_us * 1000) {
            Fail("no usable frame for " + std::to_string(options_.stall_timeout_us / 1000) + " ms");
          }
          break;
        case ReadStatus::kDeviceError:
          Fail(result.detail);
          break;
        case ReadStatus::kEndOfStream:
          SetStatus(CaptureState::kEnded, result.detail);
          spdlog::warn("{}: {}", options_.camera_name, result.detail);
          cpu_ns_ = ThreadCpuNs();
          return;
      }
    }
    cpu_ns_ = ThreadCpuNs();
  }
}

void CaptureWorker::OnFrame(CapturedFrame* frame) {
  const int64_t read_ns = clock_->MonotonicNs();
  ++captured_;
  if (!frame->device_timestamp) ++estimated_timestamps_;
  if (has_index_ && frame->frame_index > last_index_ + 1) {
    device_gap_frames_ += frame->frame_index - last_index_ - 1;
  }
  has_index_ = true;
  last_index_ = frame->frame_index;

  ReadyFrame ready;
  const EncodeResult result = encoder_.Encode(frame, &ready.msg);
  ready.encode_us = (clock_->MonotonicNs() - read_ns) / 1000;
  if (result.status != EncodeStatus::kOk) {
    ++(result.status == EncodeStatus::kCorrupt ? corrupt_frames_ : encode_failures_);
    int64_t suppressed = 0;
    if (error_log_.ShouldLog(clock_->NowUtime(), &suppressed)) {
      spdlog::warn("{}: dropped frame {}: {} ({} more suppressed)", options_.camera_name,
                   frame->frame_index, result.detail, suppressed);
    }
    return;
  }
  last_activity_ns_ = read_ns;
  last_frame_ns_ = read_ns;
  backoff_.Reset();
  std::lock_guard<std::mutex> lock(mutex_);
  if (slot_) ++overwritten_;
  slot_ = std::move(ready);
}

void CaptureWorker::Fail(const std::string& reason) {
  ++device_errors_;
  source_->Close();
  open_ = false;
  const int64_t delay_us = backoff_.NextDelayUs();
  next_open_ns_ = clock_->MonotonicNs() + delay_us * 1000;
  SetStatus(CaptureState::kReopening, reason);
  spdlog::warn("{}: {} failed: {}; re-opening in {} ms", options_.camera_name, source_->Describe(),
               reason, delay_us / 1000);
}

void CaptureWorker::TryReopen() {
  const int64_t now_ns = clock_->MonotonicNs();
  if (now_ns < next_open_ns_) {
    clock_->SleepUntilNs(std::min(next_open_ns_, now_ns + kMaxSleepSliceNs));
    return;
  }
  try {
    source_->Open();
  } catch (const std::exception& error) {
    const int64_t delay_us = backoff_.NextDelayUs();
    next_open_ns_ = clock_->MonotonicNs() + delay_us * 1000;
    SetStatus(CaptureState::kReopening, error.what());
    int64_t suppressed = 0;
    if (error_log_.ShouldLog(clock_->NowUtime(), &suppressed)) {
      spdlog::warn("re-open failed: {}; next try in {} ms ({} more suppressed)", error.what(),
                   delay_us / 1000, suppressed);
    }
    return;
  }
  open_ = true;
  ++reopens_;
  last_activity_ns_ = clock_->MonotonicNs();
  SetStatus(CaptureState::kStreaming, "");
  spdlog::info("{}: {} re-opened", options_.camera_name, source_->Describe());
}

}  // namespace msact::camera
