// msact-camera: the camera service's executable. Subcommands:
//   run    publish the configured cameras as image_t on CAMERA_<NAME>  -> camera_service.h
//   bench  pattern cameras over udpm: CPU, latency, drops              -> camera_bench.h
#include <sched.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "services/camera/camera_bench.h"
#include "services/camera/camera_config.h"
#include "services/camera/camera_service.h"
#include "services/camera/camera_source.h"
#include "services/common/exit_codes.h"
#include "services/common/flag_vocabulary.h"
#include "services/common/image_size.h"
#include "services/common/lcm_node.h"
#include "services/common/logging.h"
#include "services/common/service_options.h"
#include "services/common/shutdown.h"

namespace msact::camera {
namespace {

constexpr const char* kServiceName = "msact-camera";
// OpenCV's V4L2 backend waits this long for a frame before a read fails (its default is 10 s);
// 1 s lets a stalled camera be closed and re-opened promptly.
constexpr const char* kV4l2SelectTimeoutS = "1";

// SCHED_FIFO for this thread; the capture threads created afterwards inherit it. Opt-in: on a
// loaded host it keeps the publish ticks and the captures on time. 0 leaves the default.
// @throws std::runtime_error when the system refuses (a failed request must not pass silently).
void RequestRealtimePriority(int priority) {
  if (priority == 0) return;
  sched_param param{};
  param.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
    throw std::runtime_error("cannot set SCHED_FIFO priority " + std::to_string(priority) + ": " +
                             std::strerror(errno) +
                             " (needs CAP_SYS_NICE or an rtprio limit, see limits.conf)");
  }
}

void AddRealtimeOption(CLI::App* cmd, int* priority) {
  cmd->add_option("--realtime-priority", *priority,
                  "SCHED_FIFO priority 1..99 for the publish and capture threads (0: off)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
}

struct RunFlags {
  std::string cameras_file;
  std::vector<std::string> camera_specs;
  double rate_hz = aloha::kControlRateHz;
  std::string encoding = "jpeg";
  int jpeg_quality = 90;
  std::string image = "480x640";  ///< HxW of --camera cameras
  double frame_rate_hz = 0;
  int realtime_priority = 0;
};

CLI::App* AddRunCommand(CLI::App& app, RunFlags* flags) {
  CLI::App* cmd = app.add_subcommand("run", "Publish the cameras as image_t on CAMERA_<NAME>");
  cmd->add_option("--cameras", flags->cameras_file,
                  "camera set (JSON, see config/camera/); flags below override its globals")
      ->check(CLI::ExistingFile);
  cmd->add_option("--camera", flags->camera_specs,
                  "add a camera: NAME=pattern | NAME=/dev/video0 | NAME=v4l2:PATH | "
                  "NAME=file:PATH (NAME: top, front, left_wrist, right_wrist); repeatable");
  cmd->add_option("--rate-hz", flags->rate_hz, "publish rate [Hz]")->capture_default_str();
  cmd->add_option("--encoding", flags->encoding,
                  "jpeg (MJPEG passed through, else TurboJPEG) or rgb8 (raw, single host)")
      ->capture_default_str();
  cmd->add_option("--jpeg-quality", flags->jpeg_quality, "1..100, for frames we encode")
      ->capture_default_str();
  cmd->add_option("--image", flags->image, "frame size HxW of --camera cameras [px]")
      ->check(ImageSizeCheck())
      ->capture_default_str();
  cmd->add_option("--frame-rate-hz", flags->frame_rate_hz,
                  "device frame rate of --camera cameras [Hz] (default: --rate-hz)");
  AddRealtimeOption(cmd, &flags->realtime_priority);
  return cmd;
}

// The file first, then the flags the user gave; validated before any device is touched.
CameraServiceConfig BuildConfig(const RunFlags& flags, const CLI::App& cmd) {
  CameraServiceConfig config;
  if (!flags.cameras_file.empty()) config = LoadCameraConfigFile(flags.cameras_file);
  if (flags.cameras_file.empty() || cmd.count("--rate-hz") > 0) config.rate_hz = flags.rate_hz;
  if (flags.cameras_file.empty() || cmd.count("--encoding") > 0) {
    config.encoding = ParseEncoding(flags.encoding);
  }
  if (flags.cameras_file.empty() || cmd.count("--jpeg-quality") > 0) {
    config.jpeg_quality = flags.jpeg_quality;
  }
  for (const std::string& spec : flags.camera_specs) {
    CameraConfig camera = ParseCameraSpec(spec);
    ParseImageSize(flags.image, &camera.height_px, &camera.width_px);
    camera.frame_rate_hz = flags.frame_rate_hz > 0 ? flags.frame_rate_hz : config.rate_hz;
    config.cameras.push_back(camera);
  }
  ValidateConfig(config);
  return config;
}

int RunService(const CommonOptions& common, const RunFlags& flags,
               const CameraServiceConfig& config) {
  RequestRealtimePriority(flags.realtime_priority);
  setenv("OPENCV_VIDEOIO_V4L_SELECT_TIMEOUT", kV4l2SelectTimeoutS, /*overwrite=*/0);
  InstallShutdownHandlers();
  LcmNode node(ResolveLcmUrl(common.lcm_url), kServiceName);
  std::vector<std::unique_ptr<CameraSource>> sources;
  for (const CameraConfig& camera : config.cameras) {
    sources.push_back(MakeCameraSource(camera, &node.clock()));
  }
  CameraService service(config, std::move(sources), &node);
  service.Run(ShutdownRequested);
  return 0;
}

struct BenchFlags {
  BenchOptions options;
  std::vector<std::string> encodings = {"jpeg", "rgb8"};
  std::string image = "480x640";  ///< HxW
  int realtime_priority = 0;
};

CLI::App* AddBenchCommand(CLI::App& app, BenchFlags* flags) {
  CLI::App* cmd =
      app.add_subcommand("bench",
                         "Pattern cameras through the service and a subscriber over udpm: CPU per "
                         "camera, capture-to-publish latency, frames dropped");
  BenchOptions& o = flags->options;
  cmd->add_option("--cameras", o.num_cameras, "pattern cameras, 1..4")->capture_default_str();
  cmd->add_option("--rate-hz", o.rate_hz, "publish and frame rate [Hz]")->capture_default_str();
  cmd->add_option("--image", flags->image, "frame size HxW [px]")
      ->check(ImageSizeCheck())
      ->capture_default_str();
  cmd->add_option("--jpeg-quality", o.jpeg_quality, "1..100")->capture_default_str();
  AddDurationOption(cmd, "--duration", &o.duration_s, "per encoding");
  cmd->add_option("--encodings", flags->encodings, "which runs: jpeg, rgb8 or both")
      ->delimiter(',');
  AddRealtimeOption(cmd, &flags->realtime_priority);
  return cmd;
}

int DoMain(int argc, char** argv) {
  CLI::App app{
      "msact-camera: publishes the rig's cameras as image_t with capture timestamps "
      "and frame accounting"};
  app.require_subcommand(1);
  app.fallthrough();  // common flags may follow the subcommand
  CommonOptions common;
  AddCommonOptions(&app, &common);
  RunFlags run;
  CLI::App* run_cmd = AddRunCommand(app, &run);
  BenchFlags bench;
  AddBenchCommand(app, &bench);
  if (const auto status = ParseFlags(&app, argc, argv)) return *status;
  return RunMain(kServiceName, [&] {
    SetupLogging(kServiceName, common.log_level);
    if (run_cmd->parsed()) return RunService(common, run, BuildConfig(run, *run_cmd));
    // Otherwise bench (require_subcommand(1)).
    bench.options.lcm_url = common.lcm_url;
    ParseImageSize(bench.image, &bench.options.height_px, &bench.options.width_px);
    bench.options.encodings.clear();
    for (const std::string& encoding : bench.encodings) {
      bench.options.encodings.push_back(ParseEncoding(encoding));
    }
    RequestRealtimePriority(bench.realtime_priority);
    return RunBench(bench.options, std::cout);
  });
}

}  // namespace
}  // namespace msact::camera

int main(int argc, char** argv) { return msact::camera::DoMain(argc, argv); }
