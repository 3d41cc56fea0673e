#include "services/camera/test_pattern.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace msact::camera {
namespace {

constexpr int kCodeColumns = 16;
constexpr int kCodeRows = 3;  // 32 index bits in two rows, then 16 check bits

int BlockSidePx(int width_px) { return std::max(8, width_px / 20 / 8 * 8); }
int CodeLeftPx(int width_px) {
  return (width_px - kCodeColumns * BlockSidePx(width_px)) / 2 / 8 * 8;
}

// Bit `i` of the code (i in 0..47): index bits 31..0, then ~index bits 15..0.
bool CodeBit(uint32_t index, int i) {
  if (i < 32) return ((index >> (31 - i)) & 1u) != 0;
  return ((~index >> (47 - i)) & 1u) != 0;
}

}  // namespace

void RenderTestPattern(int64_t frame_index, const std::string& label, int width_px, int height_px,
                       Image* out) {
  if (width_px < kMinPatternWidthPx || height_px < kMinPatternHeightPx) {
    throw std::invalid_argument("test pattern needs at least 128x96 px");
  }
  if (out->width != width_px || out->height != height_px || out->format != PixelFormat::kBgr8) {
    *out = Image(width_px, height_px, PixelFormat::kBgr8);
  }
  cv::Mat frame(height_px, width_px, CV_8UC3, out->data.data());
  frame.setTo(cv::Scalar(60, 50, 40));
  // Shapes that move: a disc sweeping right, a square sweeping down, a bar that rotates.
  const int64_t t = frame_index;
  const int code_bottom = kCodeRows * BlockSidePx(width_px);
  const int free_height = height_px - code_bottom;
  const int radius = std::max(4, height_px / 12);
  cv::circle(frame, cv::Point(static_cast<int>((t * 7) % width_px), code_bottom + free_height / 3),
             radius, cv::Scalar(40, 200, 240), cv::FILLED);
  const int side = std::max(6, height_px / 8);
  cv::rectangle(
      frame,
      cv::Rect(width_px / 5, code_bottom + static_cast<int>((t * 3) % free_height), side, side),
      cv::Scalar(220, 80, 60), cv::FILLED);
  const cv::Point center(width_px * 3 / 4, code_bottom + free_height / 2);
  const double angle = static_cast<double>(t % 360) * CV_PI / 180.0;
  const int arm = std::min(width_px, free_height) / 5;
  cv::line(frame, center,
           center + cv::Point(static_cast<int>(arm * std::cos(angle)),
                              static_cast<int>(arm * std::sin(angle))),
           cv::Scalar(90, 230, 90), std::max(2, width_px / 160));
  const double scale = std::max(0.4, width_px / 640.0);
  cv::putText(frame, label + " #" + std::to_string(frame_index),
              cv::Point(8, height_px - static_cast<int>(12 * scale)), cv::FONT_HERSHEY_SIMPLEX,
              scale, cv::Scalar(255, 255, 255), std::max(1, static_cast<int>(2 * scale)));
  // The counter code.
  const int block = BlockSidePx(width_px);
  const int left = CodeLeftPx(width_px);
  const uint32_t index = static_cast<uint32_t>(frame_index & 0xffffffffLL);
  for (int i = 0; i < kCodeColumns * kCodeRows; ++i) {
    const cv::Rect cell(left + (i % kCodeColumns) * block, (i / kCodeColumns) * block, block,
                        block);
    frame(cell).setTo(CodeBit(index, i) ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0));
  }
}

std::optional<int64_t> ReadFrameCounter(const ImageView& image) {
  if (image.format == PixelFormat::kJpeg || image.data == nullptr ||
      image.width < kMinPatternWidthPx || image.height < kMinPatternHeightPx) {
    return std::nullopt;
  }
  const int channels = BytesPerPixel(image.format);
  const int block = BlockSidePx(image.width);
  const int left = CodeLeftPx(image.width);
  uint64_t bits = 0;  // 48 bits, first bit most significant
  for (int i = 0; i < kCodeColumns * kCodeRows; ++i) {
    // Mean brightness of the block's central half, away from JPEG ringing at its edges.
    const int x0 = left + (i % kCodeColumns) * block + block / 4;
    const int y0 = (i / kCodeColumns) * block + block / 4;
    int64_t sum = 0;
    int count = 0;
    for (int y = y0; y < y0 + block / 2; ++y) {
      const uint8_t* row = image.data + static_cast<size_t>(y) * image.row_stride;
      for (int x = x0; x < x0 + block / 2; ++x) {
        for (int c = 0; c < channels; ++c) sum += row[x * channels + c];
        count += channels;
      }
    }
    bits = (bits << 1) | (sum >= 128LL * count ? 1u : 0u);
  }
  const uint32_t index = static_cast<uint32_t>(bits >> 16);
  const uint32_t check = static_cast<uint32_t>(bits & 0xffffu);
  if (check != (~index & 0xffffu)) return std::nullopt;
  return static_cast<int64_t>(index);
}

}  // namespace msact::camera
