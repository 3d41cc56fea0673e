#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "msact/arm_state_t.hpp"
#include "msact/image_t.hpp"

namespace msact::policy {

/// One observation handed to inference: the newest state and, per camera the checkpoint needs,
/// the newest frame as it arrived (raw or JPEG; decoded by the inference thread).
struct Observation {
  int64_t state_utime = 0;      ///< [us since epoch] the state's capture time
  int64_t state_seq = 0;        ///< the arm side's tick counter
  int64_t arrival_ns = 0;       ///< [ns, monotonic] when the last input needed for it arrived
  std::vector<double> qpos;     ///< 14 joints, LCM units
  std::vector<image_t> frames;  ///< in the checkpoint's camera order
};

/// Why no observation could be assembled.
enum class AssembleStatus { kReady, kNoState, kMissingCamera, kStaleCamera };

/// Limits on input age; see ObservationAssembler.
struct AssemblyLimits {
  /// A frame belongs to the state only if its capture time is within this of the state's.
  int64_t max_frame_age_us = 100'000;
  int num_joints = 14;
  int expected_width_px = 0;  ///< 0: any size; otherwise frames of another size are invalid
  int expected_height_px = 0;
};

/// Keeps the newest frame per camera and the newest state, and assembles observations from
/// them. A frame replaced before any observation used it counts as dropped. An observation is
/// assembled only when every camera has a frame captured within max_frame_age_us of the state:
/// a silent or stale camera yields kMissingCamera/kStaleCamera and names it — never an
/// observation with old images. Frames and states that are structurally fine but unusable
/// (wrong size, unknown camera, wrong joint count) are counted as invalid and ignored.
/// Not thread-safe: call from the LCM thread.
class ObservationAssembler {
 public:
  ObservationAssembler(std::vector<std::string> cameras, const AssemblyLimits& limits);

  void OnFrame(const image_t& frame);
  /// Returns false (and counts it invalid) for a state of the wrong length.
  bool OnState(const arm_state_t& state, int64_t arrival_ns);
  /// Builds the observation for the newest state. On failure `problem_camera` names the camera.
  AssembleStatus Assemble(Observation* out, std::string* problem_camera);

  int64_t frames_dropped() const { return frames_dropped_; }
  int64_t invalid_inputs() const { return invalid_inputs_; }
  bool has_state() const { return has_state_; }
  const arm_state_t& state() const { return state_; }

 private:
  struct Slot {
    image_t frame;
    bool present = false;
    bool used = false;
  };
  std::vector<std::string> cameras_;
  AssemblyLimits limits_;
  std::vector<Slot> slots_;
  std::map<std::string, int> camera_index_;
  arm_state_t state_;
  int64_t state_arrival_ns_ = 0;
  bool has_state_ = false;
  int64_t frames_dropped_ = 0;
  int64_t invalid_inputs_ = 0;
};

}  // namespace msact::policy
