// InferenceWorker in process with a backend the test releases step by step: newest-wins input,
// the result pipe, failures carried as results, and a clean stop while busy. Part of the
// ThreadSanitizer job (deploy/check tsan).
#include "services/policy/runtime/inference_worker.h"

#include <gtest/gtest.h>
#include <poll.h>

#include <stdexcept>

#include "tests/policy/runtime/inference_gate.h"

namespace msact::policy {
namespace {

// Infer() blocks until the test releases it; records the seqs it ran on.
class GatedBackend final : public PolicyBackend {
 public:
  InferenceResult Infer(const Observation& observation) override {
    gate_.Pass(observation.state_seq);
    if (observation.state_seq < 0) throw std::invalid_argument("undecodable frame");
    InferenceResult result;
    result.num_steps = 1;
    result.num_joints = 1;
    result.actions = {static_cast<double>(observation.state_seq)};
    return result;
  }
  void Release() { gate_.Release(); }
  /// Waits until Infer() has started `n` times.
  void WaitForStarts(size_t n) { gate_.WaitForStarts(n); }
  std::vector<int64_t> started() { return gate_.started(); }
  const std::vector<std::string>& camera_names() const override { return cameras_; }
  const std::vector<std::string>& attention_camera_names() const override { return cameras_; }
  int num_joints() const override { return 1; }
  int num_points() const override { return 0; }
  std::string variant() const override { return "gated"; }
  std::string device() const override { return "cpu"; }

 private:
  InferenceGate gate_{/*closed=*/true};
  std::vector<std::string> cameras_;
};

Observation At(int64_t seq) {
  Observation observation;
  observation.state_seq = seq;
  observation.state_utime = 1'000'000 + seq;
  observation.qpos = {0.0};
  image_t frame{};
  frame.utime = 2'000'000 + seq;
  observation.frames.push_back(frame);
  return observation;
}

// Waits for the result pipe to become readable.
bool ResultReady(const InferenceWorker& worker, int timeout_ms) {
  pollfd fd{worker.result_fd(), POLLIN, 0};
  return poll(&fd, 1, timeout_ms) == 1;
}

TEST(InferenceWorkerTest, TheNewestObservationWinsWhileTheBackendIsBusy) {
  GatedBackend backend;
  InferenceWorker worker(&backend);
  EXPECT_FALSE(worker.Submit(At(1)));
  backend.WaitForStarts(1);
  EXPECT_EQ(worker.queue_depth(), 1);
  EXPECT_FALSE(worker.Submit(At(2)));
  EXPECT_TRUE(worker.Submit(At(3))) << "2 was still waiting: replaced";
  EXPECT_EQ(worker.queue_depth(), 2);
  EXPECT_FALSE(ResultReady(worker, 0));
  backend.Release();
  ASSERT_TRUE(ResultReady(worker, 5000));
  std::optional<CompletedInference> first = worker.TakeResult();
  ASSERT_TRUE(first);
  EXPECT_TRUE(first->ok);
  EXPECT_EQ(first->observation_seq, 1);
  EXPECT_EQ(first->observation_utime, 1'000'001);
  EXPECT_EQ(first->frame_utime, std::vector<int64_t>{2'000'001});
  EXPECT_EQ(first->result.actions, std::vector<double>{1.0});
  backend.WaitForStarts(2);
  backend.Release();
  ASSERT_TRUE(ResultReady(worker, 5000));
  EXPECT_EQ(worker.TakeResult()->observation_seq, 3);
  EXPECT_EQ(backend.started(), (std::vector<int64_t>{1, 3}));
  EXPECT_FALSE(ResultReady(worker, 0)) << "taking the result drains the pipe";
  EXPECT_FALSE(worker.TakeResult());
}

TEST(InferenceWorkerTest, ABackendErrorComesBackAsAFailedResult) {
  GatedBackend backend;
  InferenceWorker worker(&backend);
  worker.Submit(At(-1));
  backend.Release();
  ASSERT_TRUE(ResultReady(worker, 5000));
  std::optional<CompletedInference> done = worker.TakeResult();
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->ok);
  EXPECT_EQ(done->error, "undecodable frame");
  // The worker goes on.
  worker.Submit(At(4));
  backend.Release();
  ASSERT_TRUE(ResultReady(worker, 5000));
  EXPECT_TRUE(worker.TakeResult()->ok);
}

TEST(InferenceWorkerTest, StopsCleanlyWithAnObservationWaiting) {
  GatedBackend backend;
  {
    InferenceWorker worker(&backend);
    worker.Submit(At(1));
    backend.WaitForStarts(1);
    worker.Submit(At(2));
    // The destructor waits for the inference running (it cannot interrupt a backend), which
    // may pick up the waiting one before it sees the stop: both may run, neither hangs.
    backend.Release();
    backend.Release();
  }
  EXPECT_EQ(backend.started().front(), 1);
}

}  // namespace
}  // namespace msact::policy
