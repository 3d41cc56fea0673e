// msact-viewer: the operator's live view in a browser — camera streams with the policy's
// attention points, joints, service health, the recording session and a dataset browser.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "services/common/exit_codes.h"
#include "services/common/lcm_node.h"
#include "services/common/robot_spec.h"
#include "services/common/service_options.h"
#include "services/common/shutdown.h"
#include "services/viewer/viewer_service.h"

namespace msact {
namespace {

constexpr const char* kServiceName = "msact-viewer";
constexpr int kPollMs = 20;

}  // namespace
}  // namespace msact

int main(int argc, char** argv) {
  using namespace msact;
  CLI::App app{"msact-viewer: the stack's live view and dataset browser, served over HTTP"};
  CommonOptions common;
  AddCommonOptions(&app, &common);
  viewer::ViewerConfig config;
  config.cameras.assign(aloha::CameraNames().begin(), aloha::CameraNames().end());
  app.add_option("--listen", config.listen,
                 "HOST:PORT to serve on; 0.0.0.0:PORT for other hosts (default: this host only)")
      ->capture_default_str();
  app.add_flag("--allow-control", config.live.allow_control,
               "let the page start, keep and discard recordings (default: read-only)");
  app.add_option("--dataset", config.dataset_dir, "directory of episode_<N>.hdf5 files to browse");
  app.add_option("--cameras", config.cameras, "camera names (channels CAMERA_<NAME>)")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--frame-buffer", config.live.cameras.frames_per_camera,
                 "frames held per camera, so points meet the frame they were computed on")
      ->check(CLI::Range(2, 200))
      ->capture_default_str();
  app.add_option("--http-threads", config.http_threads)
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  if (const auto status = msact::ParseFlags(&app, argc, argv)) return *status;
  return RunMain(kServiceName, [&]() -> int {
    SetupLogging(kServiceName, common.log_level);
    InstallShutdownHandlers();
    LcmNode node(ResolveLcmUrl(common.lcm_url), kServiceName);
    viewer::ViewerService service(config, &node);
    spdlog::info("serving the live view on {} ({}{})", service.url(),
                 config.live.allow_control ? "recording control on" : "read-only",
                 config.dataset_dir.empty() ? "" : ", dataset " + config.dataset_dir);
    while (!ShutdownRequested()) service.Poll(kPollMs);
    node.SetState(service_heartbeat_t::STATE_STOPPING);
    node.PublishHeartbeat();
    return 0;
  });
}
