#include "services/camera/camera_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace msact::camera {
namespace {

// The error `fn` throws, or "" when it does not throw.
template <typename Fn>
std::string ConfigErrorOf(Fn fn) {
  try {
    fn();
  } catch (const CameraConfigError& error) {
    return error.what();
  }
  return "";
}

CameraConfig Pattern(const std::string& name) {
  CameraConfig camera;
  camera.name = name;
  return camera;
}

CameraServiceConfig TwoPatterns() {
  CameraServiceConfig config;
  config.cameras = {Pattern("top"), Pattern("front")};
  return config;
}

TEST(CameraConfigTest, ParsesAFileWithDefaultsFromTheTopLevel) {
  const CameraServiceConfig config = CameraConfigFromJson(R"({
    "rate_hz": 30, "encoding": "rgb8", "jpeg_quality": 75, "stall_timeout_ms": 400,
    "reopen_min_delay_ms": 100, "reopen_max_delay_ms": 2000, "startup_timeout_ms": 5000,
    "cameras": [
      {"name": "top", "source": "v4l2", "path": "/dev/v4l/by-id/usb-cam-video-index0",
       "width_px": 1280, "height_px": 720, "frame_rate_hz": 60, "request_mjpeg": false},
      {"name": "left_wrist", "source": "file", "path": "demo.avi", "loop": false},
      {"name": "front"}
    ]})",
                                                          "inline");
  EXPECT_DOUBLE_EQ(config.rate_hz, 30);
  EXPECT_EQ(config.encoding, OutputEncoding::kRgb8);
  EXPECT_EQ(config.jpeg_quality, 75);
  EXPECT_EQ(config.stall_timeout_us, 400'000);
  EXPECT_EQ(config.reopen_min_delay_us, 100'000);
  EXPECT_EQ(config.reopen_max_delay_us, 2'000'000);
  EXPECT_EQ(config.startup_timeout_us, 5'000'000);
  ASSERT_EQ(config.cameras.size(), 3u);
  EXPECT_EQ(config.cameras[0].source, SourceKind::kV4l2);
  EXPECT_EQ(config.cameras[0].width_px, 1280);
  EXPECT_DOUBLE_EQ(config.cameras[0].frame_rate_hz, 60);
  EXPECT_FALSE(config.cameras[0].request_mjpeg);
  EXPECT_EQ(config.cameras[1].source, SourceKind::kVideoFile);
  EXPECT_FALSE(config.cameras[1].loop);
  EXPECT_DOUBLE_EQ(config.cameras[1].frame_rate_hz, 30);  // the file's rate_hz
  EXPECT_EQ(config.cameras[2].source, SourceKind::kPattern);
  EXPECT_EQ(config.cameras[2].width_px, 640);
  EXPECT_NO_THROW(ValidateConfig(config));
}

TEST(CameraConfigTest, FileErrorsNameTheOriginAndTheCamera) {
  EXPECT_NE(ConfigErrorOf([] { CameraConfigFromJson("{", "cams.json"); }).find("cams.json"),
            std::string::npos);
  EXPECT_NE(ConfigErrorOf([] {
              CameraConfigFromJson(R"({"cameras": 3})", "f");
            }).find("'cameras' must be an array"),
            std::string::npos);
  const std::string typo = ConfigErrorOf(
      [] { CameraConfigFromJson(R"({"cameras": [{"name": "front", "widht_px": 320}]})", "f"); });
  EXPECT_NE(typo.find("camera front"), std::string::npos) << typo;
  EXPECT_NE(typo.find("widht_px"), std::string::npos) << typo;
  EXPECT_NE(ConfigErrorOf([] {
              CameraConfigFromJson(R"({"cameras": [{"name": "top", "width_px": "wide"}]})", "f");
            }).find("'width_px' has the wrong type"),
            std::string::npos);
  EXPECT_NE(ConfigErrorOf([] {
              CameraConfigFromJson(R"({"cameras": [{"name": "top", "source": "usb"}]})", "f");
            }).find("source 'usb'"),
            std::string::npos);
  EXPECT_NE(ConfigErrorOf([] {
              CameraConfigFromJson(R"({"rate": 50, "cameras": []})", "f");
            }).find("unknown key 'rate'"),
            std::string::npos);
  EXPECT_NE(ConfigErrorOf([] {
              LoadCameraConfigFile("/nonexistent/cameras.json");
            }).find("/nonexistent/cameras.json"),
            std::string::npos);
}

TEST(CameraConfigTest, ParsesCommandLineCameras) {
  CameraConfig c = ParseCameraSpec("top=pattern");
  EXPECT_EQ(c.name, "top");
  EXPECT_EQ(c.source, SourceKind::kPattern);
  c = ParseCameraSpec("front=/dev/video2");
  EXPECT_EQ(c.source, SourceKind::kV4l2);
  EXPECT_EQ(c.path, "/dev/video2");
  c = ParseCameraSpec("left_wrist=v4l2:/dev/v4l/by-id/usb-x-video-index0");
  EXPECT_EQ(c.source, SourceKind::kV4l2);
  EXPECT_EQ(c.path, "/dev/v4l/by-id/usb-x-video-index0");
  c = ParseCameraSpec("right_wrist=file:/tmp/a=b.avi");
  EXPECT_EQ(c.source, SourceKind::kVideoFile);
  EXPECT_EQ(c.path, "/tmp/a=b.avi");
  EXPECT_NE(ConfigErrorOf([] { ParseCameraSpec("top"); }).find("NAME=pattern"), std::string::npos);
  EXPECT_NE(ConfigErrorOf([] { ParseCameraSpec("top=webcam"); }).find("camera top"),
            std::string::npos);
}

TEST(CameraConfigTest, EachBadConfigurationGivesItsErrorNamingTheCamera) {
  struct Case {
    const char* what;
    void (*mutate)(CameraServiceConfig*);
    const char* expected;
  };
  const Case cases[] = {
      {"no cameras", [](CameraServiceConfig* c) { c->cameras.clear(); }, "no cameras"},
      {"duplicate", [](CameraServiceConfig* c) { c->cameras[1].name = "top"; },
       "camera 'top' is configured twice"},
      {"unknown name", [](CameraServiceConfig* c) { c->cameras[1].name = "wrist"; },
       "camera 'wrist' is not a camera of the rig (top, front, left_wrist, right_wrist)"},
      {"v4l2 without path",
       [](CameraServiceConfig* c) { c->cameras[1].source = SourceKind::kV4l2; },
       "camera 'front': no path given"},
      {"shared device",
       [](CameraServiceConfig* c) {
         for (CameraConfig& camera : c->cameras) {
           camera.source = SourceKind::kV4l2;
           camera.path = "/dev/video0";
         }
       },
       "camera 'front': /dev/video0 is used by another camera too"},
      {"tiny pattern", [](CameraServiceConfig* c) { c->cameras[0].width_px = 64; },
       "camera 'top': 64x480 px is not supported"},
      {"frame rate", [](CameraServiceConfig* c) { c->cameras[1].frame_rate_hz = 0; },
       "camera 'front': frame_rate_hz"},
      {"rate", [](CameraServiceConfig* c) { c->rate_hz = -1; }, "rate_hz"},
      {"quality", [](CameraServiceConfig* c) { c->jpeg_quality = 101; }, "jpeg_quality"},
      {"backoff", [](CameraServiceConfig* c) { c->reopen_max_delay_us = 1; }, "reopen"},
  };
  for (const Case& test_case : cases) {
    CameraServiceConfig config = TwoPatterns();
    test_case.mutate(&config);
    const std::string error = ConfigErrorOf([&] { ValidateConfig(config); });
    EXPECT_NE(error.find(test_case.expected), std::string::npos)
        << test_case.what << ": got '" << error << "'";
  }
  EXPECT_NO_THROW(ValidateConfig(TwoPatterns()));
}

TEST(CameraConfigTest, ExampleConfigFilesAreValid) {
  int files = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(MSACT_SOURCE_DIR) + "/config/camera")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    CameraServiceConfig config;
    ASSERT_NO_THROW(config = LoadCameraConfigFile(entry.path().string()));
    EXPECT_NO_THROW(ValidateConfig(config));
    EXPECT_EQ(config.cameras.size(), 4u);
    ++files;
  }
  EXPECT_GE(files, 2);
}

}  // namespace
}  // namespace msact::camera
