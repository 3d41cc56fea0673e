#pragma once
// The small model configuration the model tests build: seconds per forward pass on one core.

#include <string>
#include <vector>

#include "services/policy/model/model_config.h"
#include "services/policy/model/synthetic_scene.h"

namespace msact::policy {

/// `variant` with `num_cameras` of top, front, left_wrist, right_wrist at 64x96, 5 joints,
/// chunks of 6, 3 attention points per camera, no dropout (so runs are repeatable).
inline ModelConfig TinyConfig(Variant variant, int num_cameras) {
  const std::vector<std::string> cameras{"top", "front", "left_wrist", "right_wrist"};
  SyntheticSceneConfig scene;
  scene.height_px = 64;
  scene.width_px = 96;
  ModelConfig c = SmallSyntheticModelConfig(variant, scene);
  c.camera_names.assign(cameras.begin(), cameras.begin() + num_cameras);
  c.attention_camera_names = DefaultAttentionCameras(c.camera_names);
  c.num_joints = 5;
  c.chunk_size = 6;
  c.num_points = 3;
  c.dropout = 0.0;
  return c;
}

}  // namespace msact::policy
