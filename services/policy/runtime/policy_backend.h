#pragma once

#include <string>
#include <vector>

#include "services/policy/runtime/observation_assembler.h"

namespace msact::policy {

/// One inference's outputs, denormalised: actions (num_steps x num_joints, row-major, LCM
/// units); per attention camera, the N points extracted from the current frame and the
/// K x N points the decoder predicts, (x, y) normalised to [0, 1]; and the stage times [ms].
struct InferenceResult {
  int num_steps = 0;
  int num_joints = 0;
  std::vector<double> actions;
  std::vector<std::vector<float>> current_points;  ///< per attention camera: N x 2
  std::vector<std::vector<float>> future_points;   ///< per attention camera: K x N x 2
  /// The decoder's attention per input modality (ModelOutput::modality_intensity); empty when
  /// the backend has none.
  std::vector<std::string> modality_names;
  std::vector<int> modality_token_counts;
  std::vector<float> modality_intensity;
  double decode_ms = 0;
  double preprocess_ms = 0;
  double model_ms = 0;
  double post_ms = 0;
};

/// What the policy service needs from a model: the cameras it reads and one inference.
/// PolicyEngine (LibTorch) is the real one; tests use light fakes. Infer() is called from the
/// service's inference thread only; the accessors from any thread (they must not change).
class PolicyBackend {
 public:
  virtual ~PolicyBackend() = default;
  /// @throws std::invalid_argument for an observation it cannot use (e.g. an undecodable JPEG).
  virtual InferenceResult Infer(const Observation& observation) = 0;
  virtual const std::vector<std::string>& camera_names() const = 0;
  virtual const std::vector<std::string>& attention_camera_names() const = 0;
  virtual int num_joints() const = 0;
  virtual int num_points() const = 0;
  virtual std::string variant() const = 0;
  virtual std::string device() const = 0;
};

}  // namespace msact::policy
