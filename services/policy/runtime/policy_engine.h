#pragma once

#include <memory>
#include <string>
#include <vector>

#include "services/policy/runtime/policy_backend.h"

namespace msact::policy {

/// How to run a checkpoint.
struct PolicyEngineConfig {
  std::string checkpoint_dir;
  std::string device = "cpu";  ///< "cpu", "cuda", "cuda:1"
  int threads = 2;             ///< intra-op CPU threads (torch::set_num_threads, process-wide)
  /// Autocast of the forward pass ("fp32", "bf16", "fp16"; see Precision). Outputs are float32.
  std::string precision = "fp32";
};

/// Runs a trained MSACT/ACT/SA checkpoint on observations: JPEG decode (TurboJPEG, one thread
/// per camera), resize to the checkpoint's resolution, one host-to-device copy, the forward
/// pass without autograd (z = 0), denormalisation. Buffers are reused between calls.
///
/// Holds the model: Infer() must be called from one thread at a time (the inference thread).
class PolicyEngine final : public PolicyBackend {
 public:
  /// Loads the checkpoint. @throws std::runtime_error (CheckpointError) naming what is wrong.
  explicit PolicyEngine(const PolicyEngineConfig& config);
  ~PolicyEngine();
  PolicyEngine(const PolicyEngine&) = delete;
  PolicyEngine& operator=(const PolicyEngine&) = delete;

  /// @throws std::invalid_argument for an undecodable frame or a wrong-sized state.
  InferenceResult Infer(const Observation& observation) override;

  const std::vector<std::string>& camera_names() const override;
  const std::vector<std::string>& attention_camera_names() const override;
  std::string variant() const override;
  std::string device() const override;
  int num_points() const override;
  int num_joints() const override;
  int chunk_size() const;
  int image_width_px() const;
  int image_height_px() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace msact::policy
