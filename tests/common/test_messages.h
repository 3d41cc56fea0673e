#pragma once
// Well-formed LCM messages for tests, so that each test states only the fields it is about.
// Every factory's result passes Validate() (message_validation.h).

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "msact/arm_state_t.hpp"
#include "msact/attention_points_t.hpp"
#include "msact/image_t.hpp"

namespace msact::testing {

/// A packed RGB8 frame of `width_px` x `height_px`, every byte `fill`.
inline image_t RgbFrame(const std::string& camera, int width_px, int height_px, int64_t utime,
                        int64_t seq = 0, uint8_t fill = 0) {
  image_t frame{};
  frame.utime = utime;
  frame.seq = seq;
  frame.camera_name = camera;
  frame.frame_index = seq;
  frame.width = width_px;
  frame.height = height_px;
  frame.row_stride = width_px * 3;
  frame.pixel_format = image_t::PIXEL_FORMAT_RGB8;
  frame.data.assign(static_cast<size_t>(width_px) * height_px * 3, fill);
  frame.size = static_cast<int32_t>(frame.data.size());
  return frame;
}

/// One camera's attention points: `points_px` [px] on a `width_px` x `height_px` frame taken at
/// `frame_utime`, each predicted to stay where it is for `num_future_steps` steps. Normalised
/// coordinates follow the policy's convention: x_px = x * (width_px - 1).
inline attention_points_t AttentionPoints(const std::string& camera, int width_px, int height_px,
                                          int64_t frame_utime,
                                          const std::vector<std::vector<float>>& points_px,
                                          int num_future_steps = 0) {
  attention_points_t a{};
  a.num_cameras = 1;
  a.num_points = static_cast<int32_t>(points_px.size());
  a.num_future_steps = num_future_steps;
  a.camera_names = {camera};
  a.image_width = {width_px};
  a.image_height = {height_px};
  a.frame_utime = {frame_utime};
  std::vector<std::vector<float>> points_xy;
  for (const std::vector<float>& p : points_px) {
    points_xy.push_back({p[0] / static_cast<float>(std::max(width_px - 1, 1)),
                         p[1] / static_cast<float>(std::max(height_px - 1, 1))});
  }
  a.points_px = {points_px};
  a.points_xy = {points_xy};
  a.future_xy = {std::vector<std::vector<std::vector<float>>>(num_future_steps, points_xy)};
  return a;
}

}  // namespace msact::testing
