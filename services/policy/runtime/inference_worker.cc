#include "services/policy/runtime/inference_worker.h"

#include <fcntl.h>
#include <unistd.h>

#include <stdexcept>

#include "services/common/clock.h"

namespace msact::policy {

InferenceWorker::InferenceWorker(PolicyBackend* backend) : backend_(backend) {
  if (pipe2(pipe_, O_NONBLOCK | O_CLOEXEC) != 0) throw std::runtime_error("pipe2 failed");
  thread_ = std::thread([this] { Loop(); });
}

InferenceWorker::~InferenceWorker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
  close(pipe_[0]);
  close(pipe_[1]);
}

bool InferenceWorker::Submit(Observation observation) {
  bool replaced = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    replaced = pending_.has_value();
    pending_ = std::move(observation);
  }
  wake_.notify_one();
  return replaced;
}

std::optional<CompletedInference> InferenceWorker::TakeResult() {
  char drain[64];
  while (read(pipe_[0], drain, sizeof(drain)) > 0) {
  }
  std::lock_guard<std::mutex> lock(mutex_);
  std::optional<CompletedInference> result = std::move(done_);
  done_.reset();
  return result;
}

int InferenceWorker::queue_depth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return (pending_ ? 1 : 0) + (busy_ ? 1 : 0);
}

void InferenceWorker::Loop() {
  for (;;) {
    Observation observation;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stop_ || pending_.has_value(); });
      if (stop_) return;
      observation = std::move(*pending_);
      pending_.reset();
      busy_ = true;
    }
    CompletedInference done;
    done.observation_seq = observation.state_seq;
    done.observation_utime = observation.state_utime;
    done.arrival_ns = observation.arrival_ns;
    for (const image_t& frame : observation.frames) done.frame_utime.push_back(frame.utime);
    done.start_ns = DefaultClock().MonotonicNs();
    try {
      done.result = backend_->Infer(observation);
      done.ok = true;
    } catch (const std::exception& error) {
      done.error = error.what();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = std::move(done);
      busy_ = false;
    }
    const char signal = 1;
    [[maybe_unused]] const ssize_t written = write(pipe_[1], &signal, 1);
  }
}

}  // namespace msact::policy
