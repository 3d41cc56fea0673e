// ViewerService over its real transports: LCM from another node on udpm, HTTP on a socket, a
// real HDF5 dataset for the browser.
#include "services/viewer/viewer_service.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "msact/recorder_control_t.hpp"
#include "msact/recorder_status_t.hpp"
#include "msact/service_heartbeat_t.hpp"
#include "services/common/channels.h"
#include "services/common/episode_io.h"
#include "services/common/image_codec.h"
#include "tests/common/test_messages.h"
#include "tests/common/test_support.h"
#include "tests/viewer/http_test_client.h"
#include "tests/viewer/test_episodes.h"

namespace msact::viewer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

image_t RawFrame(int64_t utime, uint8_t value) {
  return testing::RgbFrame("top", 16, 8, utime, 0, value);
}

class ViewerServiceTest : public ::testing::Test {
 protected:
  void Start(bool allow_control) {
    testing::WriteEpisode(dir_.path() / "episode_0.hdf5");
    std::ofstream(dir_.path() / "episode_1.hdf5.partial") << "cut off";
    ViewerConfig config;
    config.listen = "127.0.0.1:0";
    config.cameras = {"top"};
    config.dataset_dir = dir_.path().string();
    config.live.allow_control = allow_control;
    viewer_node_ = std::make_unique<LcmNode>(url_, "msact-viewer");
    service_ = std::make_unique<ViewerService>(config, viewer_node_.get());
    ASSERT_GT(service_->port(), 0);
  }
  // Publishes with the peer node and polls the viewer until `done` holds (or 5 s pass).
  template <typename F>
  bool PollUntil(F done) {
    for (int i = 0; i < 250; ++i) {
      service_->Poll(20);
      peer_.HandleFor(0);
      if (done()) return true;
    }
    return false;
  }
  json GetJson(const std::string& path, int expected_status = 200) {
    const testing::HttpResult r = testing::HttpRequest(service_->port(), "GET", path);
    EXPECT_EQ(r.status, expected_status) << path << ": " << r.body;
    return json::parse(r.body, nullptr, false);
  }

  testing::ScopedTempDir dir_{"msact_viewer_service"};
  std::string url_ = testing::UniqueUdpmUrl(45000, 4000);
  LcmNode peer_{url_, "peer"};
  std::unique_ptr<LcmNode> viewer_node_;
  std::unique_ptr<ViewerService> service_;
};

TEST_F(ViewerServiceTest, ServesThePageTheLiveStateAndFramesAsJpeg) {
  Start(false);
  const testing::HttpResult page = testing::HttpRequest(service_->port(), "GET", "/");
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.content_type, "text/html; charset=utf-8");
  EXPECT_NE(page.body.find("/viewer.js"), std::string::npos);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/viewer.js").status, 200);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/nothing").status, 404);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "DELETE", "/api/live").status, 405);

  image_t frame = RawFrame(5'000, 200);
  peer_.Publish(CameraChannel("top"), &frame);
  ASSERT_TRUE(PollUntil([&] {
    const json live = GetJson("/api/live");
    return live["cameras"].size() == 1 && live["cameras"][0]["latest_seq"] == 0;
  }));
  const json live = GetJson("/api/live");
  EXPECT_FALSE(live["allow_control"].get<bool>());
  EXPECT_EQ(live["cameras"][0]["width"], 16);
  EXPECT_EQ(live["dataset_dir"], dir_.path().string());

  const testing::HttpResult jpeg =
      testing::HttpRequest(service_->port(), "GET", "/api/frame?camera=top&seq=0");
  ASSERT_EQ(jpeg.status, 200);
  EXPECT_EQ(jpeg.content_type, "image/jpeg");
  ImageCodec codec;
  const Image decoded = codec.DecodeJpeg(std::vector<uint8_t>(jpeg.body.begin(), jpeg.body.end()));
  EXPECT_EQ(decoded.width, 16);
  EXPECT_EQ(decoded.height, 8);
  EXPECT_NEAR(decoded.data[0], 200, 3);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/api/frame?camera=top&seq=9").status,
            404);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/api/frame?camera=top&seq=x").status,
            400);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/api/frame").status, 400);
}

TEST_F(ViewerServiceTest, JpegFramesArePassedThroughByteForByte) {
  Start(false);
  ImageCodec codec;
  const image_t raw = RawFrame(1, 90);
  image_t jpeg = raw;
  jpeg.pixel_format = image_t::PIXEL_FORMAT_JPEG;
  jpeg.row_stride = 0;
  jpeg.data = codec.EncodeJpeg({16, 8, PixelFormat::kRgb8, 48, raw.data.data()}, 70);
  jpeg.size = static_cast<int32_t>(jpeg.data.size());
  peer_.Publish(CameraChannel("top"), &jpeg);
  ASSERT_TRUE(PollUntil([&] { return GetJson("/api/live")["cameras"].size() == 1; }));
  const testing::HttpResult r =
      testing::HttpRequest(service_->port(), "GET", "/api/frame?camera=top&seq=-1");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(std::vector<uint8_t>(r.body.begin(), r.body.end()), jpeg.data);
}

TEST_F(ViewerServiceTest, ReadOnlyRefusesRecordingRequests) {
  Start(false);
  recorder_status_t status{};
  status.state = recorder_status_t::STATE_IDLE;
  peer_.Publish(kRecorderStatusChannel, &status);
  ASSERT_TRUE(PollUntil([&] { return GetJson("/api/live")["recorder"]["seen"].get<bool>(); }));
  const testing::HttpResult r = testing::HttpRequest(
      service_->port(), "POST", "/api/recorder", R"({"action": "start", "countdown_s": 0})",
      "X-Msact-Control: 1\r\nContent-Type: application/json\r\n");
  EXPECT_EQ(r.status, 403);
  EXPECT_NE(r.body.find("--allow-control"), std::string::npos);
}

TEST_F(ViewerServiceTest, WithControlAStartBecomesOneRecorderControlMessage) {
  Start(true);
  std::vector<recorder_control_t> sent;
  peer_.Subscribe<recorder_control_t>(
      kRecorderControlChannel,
      [&](const recorder_control_t& m, const ReceiveInfo&) { sent.push_back(m); });
  recorder_status_t status{};
  status.state = recorder_status_t::STATE_IDLE;
  peer_.Publish(kRecorderStatusChannel, &status);
  ASSERT_TRUE(PollUntil([&] { return GetJson("/api/live")["recorder"]["seen"].get<bool>(); }));
  const std::string body = R"({"action": "start", "countdown_s": 0, "duration_s": 2, "task": "t"})";
  // Without the header (what a cross-site form could send) it is refused.
  EXPECT_EQ(testing::HttpRequest(service_->port(), "POST", "/api/recorder", body).status, 403);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/api/recorder").status, 405);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "POST", "/api/recorder", "{not json",
                                 "X-Msact-Control: 1\r\n")
                .status,
            400);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "POST", "/api/recorder", body,
                                 "X-Msact-Control: 1\r\n")
                .status,
            202);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "POST", "/api/recorder", body,
                                 "X-Msact-Control: 1\r\n")
                .status,
            409);  // already counting down
  ASSERT_TRUE(PollUntil([&] { return !sent.empty(); }));
  EXPECT_EQ(sent[0].command, +recorder_control_t::COMMAND_START);
  EXPECT_EQ(sent[0].task, "t");
  EXPECT_DOUBLE_EQ(sent[0].duration_s, 2);
  EXPECT_EQ(sent.size(), 1u);
}

TEST_F(ViewerServiceTest, TheDatasetBrowserListsEpisodesAndServesTheirFrames) {
  Start(false);
  const json list = GetJson("/api/dataset");
  ASSERT_EQ(list["episodes"].size(), 2u);
  const json& e0 = list["episodes"][0];
  EXPECT_EQ(e0["name"], "episode_0.hdf5");
  EXPECT_EQ(e0["ticks"], 3);
  EXPECT_EQ(e0["image"], "8x16");
  EXPECT_EQ(e0["task"], "transfer_cube");
  EXPECT_DOUBLE_EQ(e0["quality"]["mean_rate_hz"].get<double>(), 49.5);
  EXPECT_TRUE(list["episodes"][1]["partial"].get<bool>());
  EXPECT_NE(list["episodes"][1]["error"].get<std::string>().find("repair"), std::string::npos);

  const json episode = GetJson("/api/dataset/episode?name=episode_0.hdf5");
  EXPECT_EQ(episode["qpos"].size(), 3u);
  EXPECT_EQ(episode["qpos"][0].size(), 14u);
  EXPECT_EQ(episode["dropped"]["top"], json::array({2}));
  EXPECT_NEAR(episode["t_s"][2].get<double>(), 0.04, 1e-9);

  const testing::HttpResult frame = testing::HttpRequest(
      service_->port(), "GET", "/api/dataset/frame?name=episode_0.hdf5&camera=top&tick=1");
  ASSERT_EQ(frame.status, 200);
  ImageCodec codec;
  const Image decoded =
      codec.DecodeJpeg(std::vector<uint8_t>(frame.body.begin(), frame.body.end()));
  EXPECT_NEAR(decoded.data[0], 20, 3);

  // Only files the listing names: no way out of the directory, no partials, no bad ticks.
  GetJson("/api/dataset/episode?name=..%2Fepisode_0.hdf5", 404);
  GetJson("/api/dataset/episode?name=episode_1.hdf5.partial", 404);
  GetJson("/api/dataset/frame?name=episode_0.hdf5&camera=top&tick=3", 404);
  GetJson("/api/dataset/frame?name=episode_0.hdf5&camera=front&tick=0", 404);
  GetJson("/api/dataset/frame?name=episode_0.hdf5&camera=top&tick=1x", 400);
}

// Whatever a client sends — any method, path, query or body, with or without the control
// header — gets an answer of a known status, and the viewer goes on serving.
TEST_F(ViewerServiceTest, HostileRequestsGetAnAnswerAndTheViewerGoesOn) {
  Start(true);
  recorder_status_t status{};
  status.state = recorder_status_t::STATE_IDLE;
  peer_.Publish(kRecorderStatusChannel, &status);
  // A heartbeat's strings are anyone's bytes: these are no UTF-8.
  service_heartbeat_t heartbeat{};
  heartbeat.utime = 1000;
  heartbeat.service = "caf\xE9";
  heartbeat.host = "\xFF";
  heartbeat.state_detail = "\xC3";
  peer_.Publish(kHeartbeatChannel, &heartbeat);
  ASSERT_TRUE(PollUntil([&] {
    const json live = GetJson("/api/live");
    return live["recorder"]["seen"].get<bool>() &&
           live.dump().find("caf\xEF\xBF\xBD") != std::string::npos;
  }));
  std::mt19937 random(20261216);
  const std::vector<std::string> methods = {"GET", "POST", "PUT", "DELETE", "HEAD", "OPTIONS"};
  const std::vector<std::string> paths = {"/",
                                          "/viewer.js",
                                          "/api/live",
                                          "/api/frame",
                                          "/api/recorder",
                                          "/api/dataset",
                                          "/api/dataset/episode",
                                          "/api/dataset/frame",
                                          "/api/../../etc/passwd",
                                          "/%00",
                                          "/%FF",
                                          "//api/live"};
  const std::vector<std::string> keys = {"camera", "seq", "name", "tick", "action", "x"};
  const std::vector<std::string> values = {"top",
                                           "-1",
                                           "0",
                                           "99999999999999999999",
                                           "episode_0.hdf5",
                                           "../episode_0.hdf5",
                                           "%2e%2e%2fepisode_0.hdf5",
                                           "%",
                                           "%zz",
                                           "%FF%C3",
                                           "",
                                           std::string(3000, 'a'),
                                           "1e9",
                                           "-0x10"};
  const std::vector<std::string> bodies = {
      "",
      "{",
      "null",
      "[]",
      R"({"action": 5})",
      R"({"action": "start", "countdown_s": 1e308})",
      R"({"action": "start", "countdown_s": -1, "duration_s": "x"})",
      R"({"action": "keep"})",
      R"({"action": "cancel"})",
      std::string(70 * 1024, '{')};
  const std::set<int> known = {200, 202, 400, 403, 404, 405, 409, 413, 422};
  const auto pick = [&](const auto& list) { return list[random() % list.size()]; };
  for (int i = 0; i < 400; ++i) {
    std::string path = pick(paths);
    for (int q = static_cast<int>(random() % 4); q > 0; --q) {
      path += (path.find('?') == std::string::npos ? "?" : "&") + pick(keys) + "=" + pick(values);
    }
    const std::string headers = random() % 2 ? "X-Msact-Control: 1\r\n" : "";
    const std::string method = pick(methods);
    const testing::HttpResult r =
        testing::HttpRequest(service_->port(), method, path, pick(bodies), headers);
    if (method == "HEAD") continue;  // no body to read back
    EXPECT_TRUE(known.count(r.status)) << method << " " << path << " -> " << r.status;
    if (i % 50 == 0) service_->Poll(0);
  }
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/api/live").status, 200);
  EXPECT_EQ(testing::HttpRequest(service_->port(), "GET", "/api/dataset").status, 200);
}

TEST_F(ViewerServiceTest, ADamagedEpisodeIsListedWithItsErrorAndRefusedWhenOpened) {
  Start(false);
  {
    std::ofstream damaged(dir_.path() / "episode_2.hdf5");
    damaged << "this is not HDF5";
  }
  const json list = GetJson("/api/dataset");
  ASSERT_EQ(list["episodes"].size(), 3u);
  EXPECT_FALSE(list["episodes"][2]["error"].get<std::string>().empty());
  GetJson("/api/dataset/episode?name=episode_2.hdf5", 422);
  // The good one still opens afterwards.
  GetJson("/api/dataset/episode?name=episode_0.hdf5", 200);
}

}  // namespace
}  // namespace msact::viewer
