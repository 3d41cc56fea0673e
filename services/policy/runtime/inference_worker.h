#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "services/policy/runtime/policy_backend.h"

namespace msact::policy {

/// A finished inference, with the observation it answers.
struct CompletedInference {
  int64_t observation_seq = 0;
  int64_t observation_utime = 0;
  int64_t arrival_ns = 0;  ///< [ns, monotonic] arrival of the observation's last input
  /// [us since epoch] capture time of the frame used per camera, in the checkpoint's order
  std::vector<int64_t> frame_utime;
  int64_t start_ns = 0;  ///< [ns, monotonic] when inference started on it
  bool ok = false;
  std::string error;  ///< when !ok
  InferenceResult result;
};

/// Runs inference on its own thread so that it never blocks LCM handling. Input is a one-slot
/// "newest wins" mailbox: submitting while an observation is still waiting replaces it (the
/// replaced one is counted as dropped). Output is a one-slot mailbox too, and a pipe becomes
/// readable when a result is ready, so the LCM thread can poll() it beside LCM's socket.
///
/// Starts its thread in the constructor and joins it in the destructor. Submit/TakeResult are
/// for one other thread (the LCM thread). The backend is borrowed and must outlive the worker.
class InferenceWorker {
 public:
  explicit InferenceWorker(PolicyBackend* backend);
  ~InferenceWorker();
  InferenceWorker(const InferenceWorker&) = delete;
  InferenceWorker& operator=(const InferenceWorker&) = delete;

  /// Returns true when a waiting observation was replaced (dropped).
  bool Submit(Observation observation);
  /// The newest finished inference, if any (clears the pipe).
  std::optional<CompletedInference> TakeResult();
  /// Readable when a result is ready.
  int result_fd() const { return pipe_[0]; }
  /// Observations waiting (0 or 1) plus the one being processed.
  int queue_depth() const;

 private:
  void Loop();

  PolicyBackend* backend_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::optional<Observation> pending_;
  std::optional<CompletedInference> done_;
  bool busy_ = false;
  bool stop_ = false;
  int pipe_[2] = {-1, -1};
  std::thread thread_;
};

}  // namespace msact::policy
