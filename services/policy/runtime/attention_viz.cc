#include "services/policy/runtime/attention_viz.h"

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "services/common/channels.h"

namespace msact::policy {

void DrawAttentionPoints(const std::vector<float>& points_xy, const std::vector<float>& next_xy,
                         Image* image) {
  cv::Mat canvas(image->height, image->width, CV_8UC3, image->data.data());
  const float sx = static_cast<float>(image->width - 1), sy = static_cast<float>(image->height - 1);
  const int radius = std::max(3, image->width / 80);
  for (size_t n = 0; n + 1 < points_xy.size(); n += 2) {
    const cv::Point2f now(points_xy[n] * sx, points_xy[n + 1] * sy);
    if (n + 1 < next_xy.size()) {
      const cv::Point2f next(next_xy[n] * sx, next_xy[n + 1] * sy);
      cv::arrowedLine(canvas, now, next, cv::Scalar(255, 220, 0), 2, cv::LINE_AA, 0, 0.3);
    }
    cv::circle(canvas, now, radius, cv::Scalar(0, 255, 0), 2, cv::LINE_AA);
  }
}

void WritePng(const Image& image, const std::string& path) {
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.data.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  if (!cv::imwrite(path, bgr)) throw std::runtime_error("cannot write " + path);
}

AttentionViewer::AttentionViewer(const std::string& camera, const std::string& out_dir,
                                 int max_frames, LcmNode* node)
    : camera_(camera), out_dir_(out_dir), max_frames_(max_frames) {
  std::filesystem::create_directories(out_dir);
  node->Subscribe<image_t>(
      CameraChannel(camera), [this](const image_t& m, const ReceiveInfo&) { OnFrame(m); }, 5);
  node->Subscribe<attention_points_t>(
      kAttentionChannel,
      [this](const attention_points_t& m, const ReceiveInfo&) { OnAttention(m); }, 5);
}

void AttentionViewer::OnFrame(const image_t& msg) {
  last_frame_ = msg;
  have_frame_ = true;
}

void AttentionViewer::OnAttention(const attention_points_t& msg) {
  if (!have_frame_ || done()) return;
  const auto it = std::find(msg.camera_names.begin(), msg.camera_names.end(), camera_);
  if (it == msg.camera_names.end()) return;
  const size_t c = it - msg.camera_names.begin();
  Image image;
  if (last_frame_.pixel_format == image_t::PIXEL_FORMAT_JPEG) {
    codec_.DecodeJpeg(last_frame_.data.data(), last_frame_.data.size(), PixelFormat::kRgb8, &image);
  } else {
    const ImageView view{last_frame_.width, last_frame_.height,
                         static_cast<PixelFormat>(last_frame_.pixel_format), last_frame_.row_stride,
                         last_frame_.data.data()};
    ConvertPixels(view, PixelFormat::kRgb8, &image);
  }
  std::vector<float> now, next;
  for (int n = 0; n < msg.num_points; ++n) {
    now.insert(now.end(), msg.points_xy[c][n].begin(), msg.points_xy[c][n].end());
    // The first predicted step is the next tick's position.
    if (msg.num_future_steps > 1) {
      next.insert(next.end(), msg.future_xy[c][1][n].begin(), msg.future_xy[c][1][n].end());
    }
  }
  DrawAttentionPoints(now, next, &image);
  char name[64];
  std::snprintf(name, sizeof(name), "/attention_%06d.png", written_);
  WritePng(image, out_dir_ + name);
  ++written_;
}

}  // namespace msact::policy
