#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <optional>

namespace msact::sim {

/// Where a world point appears in a MuJoCo camera's image of width_px x height_px, as the
/// offscreen renderer draws it: (column, row) [px] from the top-left corner, continuous
/// (pixel i covers [i, i + 1)). std::nullopt behind the camera. Uses the camera's current pose
/// in `data` (after mj_forward or a step) and its vertical field of view.
std::optional<std::array<double, 2>> ProjectToImage(const mjModel* model, const mjData* data,
                                                    int camera_id, int width_px, int height_px,
                                                    const double world_m[3]);

}  // namespace msact::sim
