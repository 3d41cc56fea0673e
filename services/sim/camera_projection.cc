#include "services/sim/camera_projection.h"

#include <cmath>

namespace msact::sim {

std::optional<std::array<double, 2>> ProjectToImage(const mjModel* model, const mjData* data,
                                                    int camera_id, int width_px, int height_px,
                                                    const double world_m[3]) {
  const mjtNum* origin = data->cam_xpos + 3 * camera_id;
  const mjtNum* r = data->cam_xmat + 9 * camera_id;  // columns: the camera's x, y, z in world
  const double d[3] = {world_m[0] - origin[0], world_m[1] - origin[1], world_m[2] - origin[2]};
  const double x = r[0] * d[0] + r[3] * d[1] + r[6] * d[2];
  const double y = r[1] * d[0] + r[4] * d[1] + r[7] * d[2];
  const double z = r[2] * d[0] + r[5] * d[1] + r[8] * d[2];
  if (z >= 0) return std::nullopt;  // MuJoCo cameras look along their -z axis
  const double fovy_rad = model->cam_fovy[camera_id] * M_PI / 180.0;
  const double focal_px = 0.5 * height_px / std::tan(0.5 * fovy_rad);
  return std::array<double, 2>{0.5 * width_px + focal_px * x / -z,
                               0.5 * height_px - focal_px * y / -z};
}

}  // namespace msact::sim
