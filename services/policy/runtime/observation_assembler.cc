#include "services/policy/runtime/observation_assembler.h"

#include <cstdlib>

namespace msact::policy {

ObservationAssembler::ObservationAssembler(std::vector<std::string> cameras,
                                           const AssemblyLimits& limits)
    : cameras_(std::move(cameras)), limits_(limits), slots_(cameras_.size()) {
  for (size_t i = 0; i < cameras_.size(); ++i) camera_index_[cameras_[i]] = static_cast<int>(i);
}

void ObservationAssembler::OnFrame(const image_t& frame) {
  const auto it = camera_index_.find(frame.camera_name);
  const bool wrong_size =
      (limits_.expected_width_px > 0 && frame.width != limits_.expected_width_px) ||
      (limits_.expected_height_px > 0 && frame.height != limits_.expected_height_px);
  if (it == camera_index_.end() || wrong_size ||
      frame.pixel_format == image_t::PIXEL_FORMAT_GRAY8) {
    ++invalid_inputs_;
    return;
  }
  Slot& slot = slots_[it->second];
  if (slot.present && !slot.used) ++frames_dropped_;
  slot.frame = frame;
  slot.present = true;
  slot.used = false;
}

bool ObservationAssembler::OnState(const arm_state_t& state, int64_t arrival_ns) {
  if (state.num_joints != limits_.num_joints) {
    ++invalid_inputs_;
    return false;
  }
  state_ = state;
  state_arrival_ns_ = arrival_ns;
  has_state_ = true;
  return true;
}

AssembleStatus ObservationAssembler::Assemble(Observation* out, std::string* problem_camera) {
  if (!has_state_) return AssembleStatus::kNoState;
  for (size_t c = 0; c < slots_.size(); ++c) {
    if (!slots_[c].present) {
      *problem_camera = cameras_[c];
      return AssembleStatus::kMissingCamera;
    }
    if (std::llabs(slots_[c].frame.utime - state_.utime) > limits_.max_frame_age_us) {
      *problem_camera = cameras_[c];
      return AssembleStatus::kStaleCamera;
    }
  }
  out->state_utime = state_.utime;
  out->state_seq = state_.seq;
  out->arrival_ns = state_arrival_ns_;
  out->qpos = state_.position;
  out->frames.resize(slots_.size());
  for (size_t c = 0; c < slots_.size(); ++c) {
    out->frames[c] = slots_[c].frame;
    slots_[c].used = true;
  }
  return AssembleStatus::kReady;
}

}  // namespace msact::policy
