#include "services/sim/offscreen_renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>

namespace msact::sim {
namespace {

EGLDisplay OpenSurfacelessDisplay() {
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  EGLDisplay display = EGL_NO_DISPLAY;
  if (get_platform_display != nullptr) {
    display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  }
  if (display == EGL_NO_DISPLAY) display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  return display;
}

}  // namespace

OffscreenRenderer::OffscreenRenderer(const mjModel* model, int max_width_px, int max_height_px,
                                     int msaa_samples)
    : model_(model) {
  if (max_width_px <= 0 || max_height_px <= 0) {
    throw std::invalid_argument("OffscreenRenderer: the image size must be positive");
  }
  EGLDisplay display = OpenSurfacelessDisplay();
  EGLint major = 0, minor = 0;
  if (display == EGL_NO_DISPLAY || eglInitialize(display, &major, &minor) != EGL_TRUE) {
    throw RenderError("EGL: cannot initialise a surfaceless display (is libegl-mesa0 installed?)");
  }
  display_ = display;
  // MuJoCo draws into its own framebuffer object, so the config needs no surface type,
  // depth or stencil of its own: any desktop-OpenGL config will do.
  const EGLint config_attributes[] = {EGL_SURFACE_TYPE, 0, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                      EGL_NONE};
  EGLConfig config;
  EGLint num_configs = 0;
  if (eglChooseConfig(display, config_attributes, &config, 1, &num_configs) != EGL_TRUE ||
      num_configs < 1) {
    throw RenderError("EGL: no OpenGL config on the surfaceless display");
  }
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) throw RenderError("EGL: cannot bind OpenGL");
  EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, nullptr);
  if (context == EGL_NO_CONTEXT) throw RenderError("EGL: cannot create an OpenGL context");
  egl_context_ = context;
  // MuJoCo renders into its own offscreen framebuffer, so no surface is needed.
  if (eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context) != EGL_TRUE) {
    throw RenderError("EGL: cannot make the context current without a surface");
  }
  mjv_defaultScene(&scene_);
  mjv_defaultCamera(&camera_);
  mjv_defaultOption(&option_);
  mjr_defaultContext(&context_);
  mjv_makeScene(model_, &scene_, 2000);
  // The GL context reads its buffer and shadow sizes from the model: give it a copy sized to
  // the images (the model itself is not ours to change).
  std::unique_ptr<mjModel, void (*)(mjModel*)> sized(mj_copyModel(nullptr, model_), mj_deleteModel);
  if (!sized) throw RenderError("MuJoCo: cannot copy the model for rendering");
  const int model_width = std::max(1, model_->vis.global.offwidth);
  const int model_shadow = model_->vis.quality.shadowsize;
  int shadow = 256;
  while (shadow < static_cast<int64_t>(model_shadow) * max_width_px / model_width) shadow *= 2;
  sized->vis.quality.shadowsize = std::min(shadow, model_shadow);
  sized->vis.global.offwidth = max_width_px;
  sized->vis.global.offheight = max_height_px;
  if (msaa_samples >= 0) sized->vis.quality.offsamples = msaa_samples;
  mjr_makeContext(sized.get(), &context_, mjFONTSCALE_100);
  if (context_.offFBO == 0) throw RenderError("MuJoCo: no offscreen framebuffer");
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
}

OffscreenRenderer::~OffscreenRenderer() {
  mjr_freeContext(&context_);
  mjv_freeScene(&scene_);
  auto display = static_cast<EGLDisplay>(display_);
  eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(display, static_cast<EGLContext>(egl_context_));
  eglTerminate(display);
}

void OffscreenRenderer::Render(mjData* data, int camera_id, int width_px, int height_px,
                               Image* out) {
  if (camera_id < 0 || camera_id >= model_->ncam) {
    throw std::invalid_argument("Render: no camera with id " + std::to_string(camera_id));
  }
  if (width_px <= 0 || height_px <= 0 || width_px > context_.offWidth ||
      height_px > context_.offHeight) {
    throw std::invalid_argument("Render: " + std::to_string(width_px) + "x" +
                                std::to_string(height_px) + " exceeds the offscreen buffer " +
                                std::to_string(context_.offWidth) + "x" +
                                std::to_string(context_.offHeight));
  }
  camera_.type = mjCAMERA_FIXED;
  camera_.fixedcamid = camera_id;
  mjv_updateScene(model_, data, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  const mjrRect viewport = {0, 0, width_px, height_px};
  mjr_render(viewport, &scene_, &context_);
  if (out->width != width_px || out->height != height_px || out->format != PixelFormat::kRgb8) {
    *out = Image(width_px, height_px, PixelFormat::kRgb8);
  }
  flipped_.resize(out->data.size());
  mjr_readPixels(flipped_.data(), nullptr, viewport, &context_);
  // OpenGL's first row is the bottom one.
  const size_t row = static_cast<size_t>(width_px) * 3;
  for (int y = 0; y < height_px; ++y) {
    std::memcpy(out->data.data() + y * row, flipped_.data() + (height_px - 1 - y) * row, row);
  }
}

}  // namespace msact::sim
