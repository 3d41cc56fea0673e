// msact-camera as a real second process over UDP multicast on loopback (udpm, ttl=0): pattern and
// video-file cameras are received and decoded, their burned-in counters advance without gaps at
// the configured rate, timestamps are capture times; bad configurations exit with an error that
// names the camera. Every test process has its own multicast port, so `ctest -j` never
// cross-talks.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/videoio.hpp>

#include "services/camera/test_pattern.h"
#include "services/common/channels.h"
#include "services/common/exit_codes.h"
#include "services/common/image_codec.h"
#include "services/common/lcm_node.h"
#include "services/common/robot_spec.h"

extern char** environ;

namespace msact::camera {
namespace {

constexpr int kWidth = 160;
constexpr int kHeight = 120;
constexpr int kRateHz = 50;
// The cameras run well below the publish rate, as real 30 fps cameras do: a frame is then lost
// only if a thread stalls for most of a frame period, which even a loaded machine does not do.
constexpr int kFrameRateHz = 10;
constexpr int64_t kFramePeriodUs = 1'000'000 / kFrameRateHz;
constexpr int kFileFrames = 40;  // 4 s: longer than the test listens
constexpr size_t kFramesWanted = 20;

std::string UniqueUrl() {
  const int port = 40000 + static_cast<int>(getpid() % 10000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
}

// Starts `args`; stdout and stderr go to `output_path`.
pid_t Spawn(const std::vector<std::string>& args, const std::string& output_path) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, output_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  const int status = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return status == 0 ? pid : -1;
}

int WaitExit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string ReadFile(const std::string& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

class CameraProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("msact_camera_process_test_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Runs msact-camera with `args` to completion; returns its exit code and output.
  int RunToExit(const std::vector<std::string>& args, std::string* output) {
    std::vector<std::string> argv = {MSACT_CAMERA_EXE};
    argv.insert(argv.end(), args.begin(), args.end());
    const std::string log = (dir_ / "out.log").string();
    const pid_t pid = Spawn(argv, log);
    EXPECT_GT(pid, 0);
    const int code = WaitExit(pid);
    *output = ReadFile(log);
    return code;
  }

  std::filesystem::path dir_;
};

TEST_F(CameraProcessTest, PatternAndFileCamerasArriveDecodableGaplessAndCaptureStamped) {
  const std::string video = (dir_ / "front.avi").string();
  {
    cv::VideoWriter writer(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), kFrameRateHz,
                           cv::Size(kWidth, kHeight));
    ASSERT_TRUE(writer.isOpened());
    Image frame;
    for (int i = 0; i < kFileFrames; ++i) {
      RenderTestPattern(i, "front", kWidth, kHeight, &frame);
      writer.write(cv::Mat(kHeight, kWidth, CV_8UC3, frame.data.data()));
    }
  }
  const std::string url = UniqueUrl();
  LcmNode dut(url, "msact-camera-process-test");
  struct Received {
    image_t msg;
    int64_t recv_utime;
  };
  std::map<std::string, std::vector<Received>> frames;
  std::vector<service_heartbeat_t> beats;
  for (const char* camera : {"top", "front"}) {
    dut.Subscribe<image_t>(CameraChannel(camera),
                           [&frames, camera](const image_t& m, const ReceiveInfo& info) {
                             frames[camera].push_back({m, info.recv_utime});
                           });
  }
  dut.Subscribe<service_heartbeat_t>("SERVICE_HEARTBEAT",
                                     [&beats](const service_heartbeat_t& m, const ReceiveInfo&) {
                                       if (m.service == "msact-camera") beats.push_back(m);
                                     });
  const std::string log = (dir_ / "camera.log").string();
  const pid_t camera =
      Spawn({MSACT_CAMERA_EXE, "run", "--lcm-url", url, "--camera", "top=pattern", "--camera",
             "front=file:" + video, "--rate-hz", std::to_string(kRateHz), "--frame-rate-hz",
             std::to_string(kFrameRateHz), "--image",
             std::to_string(kHeight) + "x" + std::to_string(kWidth)},
            log);
  ASSERT_GT(camera, 0);
  const int64_t deadline = dut.clock().MonotonicNs() + 30'000'000'000LL;
  const auto have_all = [&] {
    for (const auto& m : beats) {
      if (m.num_metrics > 0 && frames["top"].size() >= kFramesWanted &&
          frames["front"].size() >= kFramesWanted) {
        return true;
      }
    }
    return false;
  };
  while (dut.clock().MonotonicNs() < deadline && !have_all()) dut.HandleFor(50);
  kill(camera, SIGTERM);
  EXPECT_EQ(WaitExit(camera), 0) << ReadFile(log);

  // On failure, the service's own account of what happened.
  std::string accounting;
  for (const auto& beat : beats) {
    accounting += "\nheartbeat " + std::to_string(beat.seq) + ":";
    for (int i = 0; i < beat.num_metrics; ++i) {
      accounting += " " + beat.metric_names[i] + "=" + std::to_string(beat.metric_values[i]);
    }
  }
  SCOPED_TRACE(accounting);
  ImageCodec codec;
  for (const char* name : {"top", "front"}) {
    SCOPED_TRACE(name);
    const std::vector<Received>& got = frames[name];
    ASSERT_GE(got.size(), kFramesWanted) << ReadFile(log);
    for (size_t i = 0; i < kFramesWanted; ++i) {
      const image_t& m = got[i].msg;
      ASSERT_EQ(+m.pixel_format, +image_t::PIXEL_FORMAT_JPEG);
      EXPECT_EQ(m.camera_name, name);
      const Image decoded = codec.DecodeJpeg(m.data);
      ASSERT_EQ(decoded.width, kWidth);
      ASSERT_EQ(decoded.height, kHeight);
      // The counter burned into the picture is the frame_index the message carries.
      EXPECT_EQ(ReadFrameCounter(ImageView::Of(decoded)), m.frame_index) << "message " << i;
      // Stamped at capture: before it was received, and not long before.
      EXPECT_LT(m.utime, got[i].recv_utime);
      EXPECT_LT(got[i].recv_utime - m.utime, 1'000'000);
      if (i == 0) continue;
      const image_t& previous = got[i - 1].msg;
      EXPECT_EQ(m.frame_index, previous.frame_index + 1) << "message " << i;  // no gaps
      EXPECT_EQ(m.seq, previous.seq + 1) << "message " << i;
      // Capture times one frame period apart: the configured rate, from the capture clock.
      EXPECT_NEAR(static_cast<double>(m.utime - previous.utime), kFramePeriodUs, 1000)
          << "message " << i;
    }
  }
  // The accounting is on the heartbeat.
  const service_heartbeat_t* with_metrics = nullptr;
  for (const auto& m : beats) {
    if (m.num_metrics > 0) with_metrics = &m;
  }
  ASSERT_NE(with_metrics, nullptr);
  std::map<std::string, double> metrics;
  for (int i = 0; i < with_metrics->num_metrics; ++i) {
    metrics[with_metrics->metric_names[i]] = with_metrics->metric_values[i];
  }
  for (const char* name : {"top", "front"}) {
    const std::string camera = name;
    EXPECT_GT(metrics[camera + ".delivered_hz"], 0) << camera;
    EXPECT_EQ(metrics.count(camera + ".service_drop_frames"), 1u) << camera;
    EXPECT_EQ(metrics.count(camera + ".latency_us_p99"), 1u) << camera;
    EXPECT_EQ(metrics[camera + ".stalled"], 0) << camera;
  }
}

TEST_F(CameraProcessTest, BadConfigurationsExitWithAnErrorNamingTheCamera) {
  std::string output;
  EXPECT_EQ(RunToExit({"run", "--camera", "top=pattern", "--camera",
                       "front=/dev/v4l/by-id/no-such-camera", "--lcm-url", UniqueUrl()},
                      &output),
            1);
  EXPECT_NE(output.find("front: device /dev/v4l/by-id/no-such-camera does not exist"),
            std::string::npos)
      << output;
  // A configuration that cannot be used exits 2 (exit_codes.h), a device that fails exits 1.
  EXPECT_EQ(RunToExit({"run", "--camera", "top=pattern", "--camera", "top=pattern"}, &output),
            kExitConfigError);
  EXPECT_NE(output.find("camera 'top' is configured twice"), std::string::npos) << output;
  EXPECT_EQ(
      RunToExit({"run", "--camera", "left_wrist=/dev/null", "--lcm-url", UniqueUrl()}, &output), 1);
  EXPECT_NE(output.find("left_wrist: cannot open /dev/null as a V4L2 capture device"),
            std::string::npos)
      << output;
  const std::string config = (dir_ / "cameras.json").string();
  { std::ofstream(config) << R"({"cameras": [{"name": "top", "widht_px": 320}]})"; }
  EXPECT_EQ(RunToExit({"run", "--cameras", config}, &output), kExitConfigError);
  EXPECT_NE(output.find("camera top): unknown key 'widht_px'"), std::string::npos) << output;
}

}  // namespace
}  // namespace msact::camera
