#pragma once

#include <mujoco/mujoco.h>

#include <stdexcept>

#include "services/common/image.h"

namespace msact::sim {

/// Thrown when no headless OpenGL context can be created.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Headless MuJoCo rendering through EGL on Mesa's surfaceless platform (no X server): renders
/// a fixed camera of a model into an RGB8 image of any size up to the one it was made for.
///
/// The offscreen buffer is that size, not the model's offwidth x offheight, and the shadow map
/// keeps the model's shadow texels per image pixel (`quality/shadowsize` at `global/offwidth`):
/// ACT's scene asks for 4096 px shadows, meant for 640-px-wide images, and at 64 px wide that
/// shadow pass took most of each tick in Mesa's software rasteriser. At the model's own
/// offscreen width the images are the model's exactly.
///
/// Owns an EGL context, which is current on the creating thread: construct, render and destroy
/// on one thread. The model must outlive the renderer.
class OffscreenRenderer {
 public:
  /// For images up to `max_width_px` x `max_height_px`, with `msaa_samples` of multisample
  /// anti-aliasing (-1: the model's `quality/offsamples`; 0 renders ACT's scene about 2.5x
  /// faster on a CPU). @throws RenderError when EGL or MuJoCo's GL context cannot be created.
  OffscreenRenderer(const mjModel* model, int max_width_px, int max_height_px,
                    int msaa_samples = -1);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  /// Renders camera `camera_id` of the current state into `out` (RGB8, width x height, top row
  /// first). @throws std::invalid_argument for a bad camera or a size beyond the buffer.
  void Render(mjData* data, int camera_id, int width_px, int height_px, Image* out);

  int max_width() const { return context_.offWidth; }
  int max_height() const { return context_.offHeight; }
  /// Multisample anti-aliasing samples per pixel (0: none).
  int msaa_samples() const { return context_.offSamples; }
  /// [px] side of the shadow map (drawn only when a light casts shadows).
  int shadow_size_px() const { return context_.shadowSize; }

 private:
  const mjModel* model_;
  void* display_ = nullptr;  // EGLDisplay
  void* egl_context_ = nullptr;
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_;
  std::vector<uint8_t> flipped_;
};

}  // namespace msact::sim
