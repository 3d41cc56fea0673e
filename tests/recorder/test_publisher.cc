// A stand-in for the sim in the recorder's multi-process tests: publishes deterministic
// ALOHA_STATE (the 50 Hz tick source), ALOHA_COMMAND and CAMERA_* frames (raw RGB8, or JPEG for
// --jpeg-cameras) over LCM until --ticks are sent or SIGTERM. Frames of tick k carry the
// state's utime as capture time. --withhold CAM:K never sends a frame, --delay CAM:K sends it
// only after state K+1, --stale CAM:K stamps it 100 ms before its state.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <set>
#include <utility>

#include "services/common/channels.h"
#include "services/common/lcm_node.h"
#include "services/common/rate_loop.h"
#include "services/common/shutdown.h"
#include "tests/recorder/test_traffic.h"

namespace {

using FrameSet = std::set<std::pair<std::string, int64_t>>;

FrameSet ParseFrames(const std::vector<std::string>& items) {
  FrameSet frames;
  for (const std::string& item : items) {
    const size_t colon = item.find(':');
    if (colon == std::string::npos) throw CLI::ValidationError("expected CAM:TICK, got " + item);
    frames.insert({item.substr(0, colon), std::stoll(item.substr(colon + 1))});
  }
  return frames;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace msact;
  CLI::App app("msact recorder test publisher");
  std::string url;
  std::vector<std::string> cameras{"top", "front"}, jpeg_cameras, withhold, delay, stale;
  int width = 24, height = 18, period_ms = 20;
  int64_t ticks = 0;
  app.add_option("--url", url)->required();
  app.add_option("--cameras", cameras)->delimiter(',');
  app.add_option("--jpeg-cameras", jpeg_cameras)->delimiter(',');
  app.add_option("--width", width);
  app.add_option("--height", height);
  app.add_option("--period-ms", period_ms);
  app.add_option("--ticks", ticks, "0: until SIGTERM");
  app.add_option("--withhold", withhold)->delimiter(',');
  app.add_option("--delay", delay)->delimiter(',');
  app.add_option("--stale", stale)->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  const FrameSet withheld = ParseFrames(withhold), delayed = ParseFrames(delay),
                 stale_frames = ParseFrames(stale);

  InstallShutdownHandlers();
  LcmNode node(url, "msact-recorder-test-publisher");
  node.SetState(service_heartbeat_t::STATE_RUNNING);
  ImageCodec codec;
  RateLoop loop(period_ms * 1000LL, &DefaultClock());
  const int64_t start_utime = DefaultClock().NowUtime();
  std::vector<image_t> held_back;
  loop.Start();
  for (int64_t k = 0; (ticks == 0 || k < ticks) && !ShutdownRequested(); ++k) {
    const int64_t utime = start_utime + k * period_ms * 1000LL;
    std::vector<image_t> delayed_now;
    for (size_t c = 0; c < cameras.size(); ++c) {
      const std::string& name = cameras[c];
      if (withheld.count({name, k})) continue;
      const bool jpeg =
          std::find(jpeg_cameras.begin(), jpeg_cameras.end(), name) != jpeg_cameras.end();
      const int64_t capture = stale_frames.count({name, k}) ? utime - 100'000 : utime;
      image_t frame =
          test_traffic::Frame(&codec, k, static_cast<int>(c), name, width, height, jpeg, capture);
      if (delayed.count({name, k})) {
        delayed_now.push_back(std::move(frame));
      } else {
        node.PublishAsIs(CameraChannel(name), frame);
      }
    }
    node.PublishAsIs("ALOHA_STATE", test_traffic::State(k, utime));
    for (const image_t& frame : held_back)
      node.PublishAsIs(CameraChannel(frame.camera_name), frame);
    held_back = std::move(delayed_now);
    node.PublishAsIs("ALOHA_COMMAND", test_traffic::Command(k, utime));
    node.HandleFor(0);
    loop.Wait();
  }
  return 0;
}
