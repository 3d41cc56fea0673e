// There is no camera on the build machines: these tests run the real V4L2 code path (OpenCV's
// CAP_V4L2 backend) as far as a machine without a device allows — the errors a missing device
// or a non-camera give, before anything starts.
#include "services/camera/v4l2_source.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace msact::camera {
namespace {

std::string OpenError(const std::string& path) {
  CameraConfig camera;
  camera.name = "left_wrist";
  camera.source = SourceKind::kV4l2;
  camera.path = path;
  FakeClock clock;
  V4l2Source dut(camera, &clock);
  EXPECT_EQ(dut.Describe(), "v4l2:" + path);
  try {
    dut.Open();
  } catch (const CameraError& error) {
    return error.what();
  }
  return "";
}

TEST(V4l2SourceTest, MissingDeviceNamesTheCameraAndThePath) {
  const std::string error = OpenError("/dev/v4l/by-id/usb-nonexistent-video-index0");
  EXPECT_NE(error.find("left_wrist: device /dev/v4l/by-id/usb-nonexistent-video-index0 does not "
                       "exist"),
            std::string::npos)
      << error;
}

TEST(V4l2SourceTest, SomethingThatIsNotACameraIsRefused) {
  EXPECT_NE(OpenError("/dev/null").find("left_wrist: cannot open /dev/null as a V4L2 capture"),
            std::string::npos);
  const std::string file =
      std::filesystem::temp_directory_path() / ("msact_v4l2_test_" + std::to_string(getpid()));
  { std::ofstream(file) << "plain file"; }
  EXPECT_NE(OpenError(file).find("as a V4L2 capture device"), std::string::npos);
  std::filesystem::remove(file);
}

TEST(V4l2SourceTest, ReadBeforeOpenIsADeviceErrorNotACrash) {
  CameraConfig camera;
  camera.name = "top";
  camera.source = SourceKind::kV4l2;
  camera.path = "/dev/video0";
  FakeClock clock;
  V4l2Source dut(camera, &clock);
  CapturedFrame frame;
  EXPECT_EQ(dut.Read(&frame).status, ReadStatus::kDeviceError);
  dut.Close();  // idempotent
}

}  // namespace
}  // namespace msact::camera
