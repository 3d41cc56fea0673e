#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "msact/attention_points_t.hpp"
#include "msact/modality_attention_t.hpp"
#include "services/common/image.h"
#include "services/common/lcm_node.h"
#include "services/sim/aloha_sim.h"

namespace msact::sim {

/// What one tick of an evaluation episode looked like to the analyses of attention drift and
/// modality intensity. Pixel coordinates are in the traced camera's image (column, row).
struct TracedTick {
  int64_t tick = 0;
  int64_t observation_utime = 0;  ///< [us] the published observation's, which the policy's
                                  ///< messages name
  int stage = 0;                  ///< reward stage at this tick's observation
  std::vector<std::array<double, 2>> objects_px;   ///< task objects' centres
  std::vector<std::array<double, 2>> grippers_px;  ///< left, right: between the fingers
  std::vector<std::array<double, 2>> points_px;    ///< the policy's points; empty if none came
  std::vector<float> intensity;                    ///< modality_attention_t; empty if none came
};

/// Records evaluation episodes for the attention analyses: per tick the reward stage, where
/// the task objects and the grippers appear in `camera`'s image, and the POLICY_ATTENTION points
/// and POLICY_MODALITY_ATTENTION intensities the policy published for that tick's observation
/// (matched by observation utime, whenever they arrive); and the camera's frame at the first
/// tick, wherever a new stage is first reached, and at the last tick.
/// The node is borrowed; use it from its thread, as SimService does.
class EpisodeTracer {
 public:
  EpisodeTracer(LcmNode* node, std::string camera);

  const std::string& camera() const { return camera_; }
  void BeginEpisode();
  /// After a tick's observation was published: its capture utime and the rendered frame.
  void OnObservation(const AlohaSim& sim, int camera_id, int64_t observation_utime,
                     const Image& frame);
  /// Writes trace.json and the frames (frame_<tick>.ppm) into `dir` (created).
  /// @throws std::runtime_error when a file cannot be written.
  void WriteEpisode(const std::string& dir);

 private:
  std::string camera_;
  int width_ = 0, height_ = 0;
  std::vector<TracedTick> ticks_;
  std::map<int64_t, Image> frames_;  // by tick
  Image last_frame_;
  int64_t last_tick_ = -1;
  int last_stage_ = 0;
  std::map<int64_t, attention_points_t> points_;      // by observation utime
  std::map<int64_t, modality_attention_t> modality_;  // by observation utime
  const mjModel* finger_geoms_model_ = nullptr;
  std::vector<std::pair<int, int>> finger_geoms_;  ///< per arm, the two finger geoms (-1: none)
};

}  // namespace msact::sim
