#include "services/camera/frame_encoder.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "services/camera/test_pattern.h"
#include "services/common/message_validation.h"

namespace msact::camera {
namespace {

constexpr int kWidth = 160;
constexpr int kHeight = 120;

CapturedFrame BgrFrame(int64_t index) {
  Image image;
  RenderTestPattern(index, "top", kWidth, kHeight, &image);
  CapturedFrame frame;
  frame.capture_utime = 1'700'000'000'123'456;
  frame.frame_index = index;
  frame.format = PixelFormat::kBgr8;
  frame.width_px = kWidth;
  frame.height_px = kHeight;
  frame.data = image.data;
  return frame;
}

CapturedFrame JpegFrame(int64_t index) {
  CapturedFrame frame = BgrFrame(index);
  ImageCodec codec;
  frame.data = codec.EncodeJpeg(
      ImageView{kWidth, kHeight, PixelFormat::kBgr8, kWidth * 3, frame.data.data()}, 85);
  frame.format = PixelFormat::kJpeg;
  return frame;
}

TEST(FrameEncoderTest, MjpegIsPassedThroughByteForByte) {
  FrameEncoder dut("top", kWidth, kHeight, OutputEncoding::kJpeg, 90);
  CapturedFrame frame = JpegFrame(42);
  frame.data.insert(frame.data.end(), {0, 0, 0});  // padding some cameras append
  const std::vector<uint8_t> delivered = frame.data;
  image_t msg;
  ASSERT_EQ(dut.Encode(&frame, &msg).status, EncodeStatus::kOk);
  EXPECT_EQ(msg.data, delivered);
  EXPECT_EQ(+msg.pixel_format, +image_t::PIXEL_FORMAT_JPEG);
  EXPECT_EQ(msg.row_stride, 0);
  EXPECT_EQ(msg.size, static_cast<int32_t>(delivered.size()));
  EXPECT_EQ(msg.utime, 1'700'000'000'123'456);
  EXPECT_EQ(msg.frame_index, 42);
  EXPECT_EQ(msg.camera_name, "top");
  EXPECT_EQ(msg.width, kWidth);
  EXPECT_EQ(msg.height, kHeight);
  EXPECT_EQ(Validate(msg), "");
}

TEST(FrameEncoderTest, RawFramesAreEncodedOrConverted) {
  ImageCodec codec;
  FrameEncoder jpeg("top", kWidth, kHeight, OutputEncoding::kJpeg, 90);
  CapturedFrame frame = BgrFrame(7);
  image_t msg;
  ASSERT_EQ(jpeg.Encode(&frame, &msg).status, EncodeStatus::kOk);
  EXPECT_EQ(+msg.pixel_format, +image_t::PIXEL_FORMAT_JPEG);
  EXPECT_EQ(Validate(msg), "");
  EXPECT_EQ(ReadFrameCounter(ImageView::Of(codec.DecodeJpeg(msg.data))), 7);

  // Twice through the same encoder: buffers handed out must not be reused underneath.
  FrameEncoder rgb("top", kWidth, kHeight, OutputEncoding::kRgb8, 90);
  for (int64_t index : {8, 9}) {
    CapturedFrame raw = BgrFrame(index);
    const std::vector<uint8_t> bgr = raw.data;
    image_t out;
    ASSERT_EQ(rgb.Encode(&raw, &out).status, EncodeStatus::kOk);
    EXPECT_EQ(+out.pixel_format, +image_t::PIXEL_FORMAT_RGB8);
    EXPECT_EQ(out.row_stride, kWidth * 3);
    ASSERT_EQ(out.data.size(), bgr.size());
    EXPECT_EQ(out.data[0], bgr[2]);  // R and B swapped
    EXPECT_EQ(out.data[2], bgr[0]);
    EXPECT_EQ(Validate(out), "");
  }
  CapturedFrame mjpeg = JpegFrame(10);
  image_t decoded;
  ASSERT_EQ(rgb.Encode(&mjpeg, &decoded).status, EncodeStatus::kOk);
  EXPECT_EQ(+decoded.pixel_format, +image_t::PIXEL_FORMAT_RGB8);
  EXPECT_EQ(ReadFrameCounter(
                ImageView{kWidth, kHeight, PixelFormat::kRgb8, kWidth * 3, decoded.data.data()}),
            10);
}

TEST(FrameEncoderTest, BadDeviceFramesAreCorruptNeverPublished) {
  FrameEncoder dut("top", kWidth, kHeight, OutputEncoding::kJpeg, 90);
  image_t msg;
  CapturedFrame truncated = JpegFrame(1);
  truncated.data.resize(truncated.data.size() / 2);
  EXPECT_EQ(dut.Encode(&truncated, &msg).status, EncodeStatus::kCorrupt);
  CapturedFrame garbage = JpegFrame(1);
  garbage.data[0] = 0;
  EXPECT_EQ(dut.Encode(&garbage, &msg).status, EncodeStatus::kCorrupt);
  FrameEncoder bigger("top", 320, 240, OutputEncoding::kJpeg, 90);
  CapturedFrame small_jpeg = JpegFrame(1);
  const EncodeResult size = bigger.Encode(&small_jpeg, &msg);
  EXPECT_EQ(size.status, EncodeStatus::kCorrupt);
  EXPECT_NE(size.detail.find("160x120, expected 320x240"), std::string::npos) << size.detail;
  CapturedFrame short_raw = BgrFrame(1);
  short_raw.data.pop_back();
  EXPECT_EQ(dut.Encode(&short_raw, &msg).status, EncodeStatus::kCorrupt);
  // SOI and EOI in place, the headers between destroyed: the codec refuses it.
  CapturedFrame broken = JpegFrame(1);
  std::fill(broken.data.begin() + 2, broken.data.begin() + 200, 0);
  const EncodeResult header = dut.Encode(&broken, &msg);
  EXPECT_EQ(header.status, EncodeStatus::kCorrupt);
  EXPECT_FALSE(header.detail.empty());
}

}  // namespace
}  // namespace msact::camera
