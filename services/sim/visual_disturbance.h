#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <string>
#include <vector>

#include "services/sim/task_rules.h"

namespace msact::sim {

/// The visual disturbances of the paper's § Performance under Visual Disturbance, done in the
/// sim. Each changes only what the cameras see, never the physics or the reward: the bodies it
/// adds collide with nothing. Its randomness comes from the episode seed, so an episode looks
/// the same for every policy evaluated on it.
enum class Disturbance {
  kNone,
  kDistractor,  ///< four unseen objects (shapes and colours absent from the demos) on the table
  kTint,        ///< the lights turn warm (orange) or cool (blue), by seed
  kLowLight,    ///< every light at 25..40% of its brightness, by seed
  kOccluder,    ///< a skin-coloured forearm sweeps across the view above the table (a hand)
};

/// "none" (or "clean"), "distractor", "tint", "low_light", "occluder".
/// @throws std::invalid_argument naming the choices for any other name.
Disturbance ParseDisturbance(const std::string& name);
const char* DisturbanceName(Disturbance disturbance);

/// MJCF of the visual-only bodies a disturbance adds to the worldbody (distractor objects, the
/// occluder); empty for the lighting ones. Their geoms are named "disturbance/...".
std::string DisturbanceXml(Disturbance disturbance);

/// Applies a disturbance to a loaded scene. It edits visual fields only (positions of its own
/// geoms on the world body, light colours), which MuJoCo reads at every rendering; Reset()
/// before the scene's mj_forward, Update() after each step.
/// The model is borrowed and must outlive it.
class VisualDisturbance {
 public:
  /// @throws std::runtime_error when the scene lacks the geoms DisturbanceXml adds (a scene
  /// file given with --scene cannot take distractors or the occluder).
  VisualDisturbance(Disturbance disturbance, mjModel* model);

  /// Draws the episode's disturbance from `seed`: where distractors stand (at least 8 cm from
  /// every task object in `objects`), the tint's colour, the light level, the occluder's phase.
  void Reset(uint64_t seed, const std::vector<ObjectPose>& objects);
  /// Moves what moves (the occluder) to where it is at `tick`, in the model and in `data`'s
  /// geom poses (which rendering reads), leaving the rest of `data` untouched.
  void Update(int64_t tick, mjData* data);

  Disturbance disturbance() const { return disturbance_; }

 private:
  Disturbance disturbance_;
  mjModel* model_;
  std::vector<int> geoms_;            // the disturbance's own geoms
  std::vector<float> light_diffuse_;  // the scene's, 3 per light
  float headlight_ambient_[3];
  float headlight_diffuse_[3];
  int64_t occluder_phase_ticks_ = 0;
  double occluder_y_m_ = 0;
};

}  // namespace msact::sim
