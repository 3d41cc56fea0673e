// The live page in a real headless browser (Debian's chromium-headless-shell, driven over the
// DevTools protocol) against real processes on udpm: msact-sim (realtime), msact-policy serve
// with a tiny MSACT, msact-recorder and msact-viewer. Frames must advance, the attention points
// must be drawn where POLICY_ATTENTION put them on the frame they were computed on (read back
// from a screenshot's pixels), the joint plot must update, and a recording started from the
// page must produce an episode that msact-dataset verify accepts. Screenshots are kept in
// MSACT_TEST_ARTIFACTS_DIR.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "msact/attention_points_t.hpp"
#include "services/common/channels.h"
#include "services/common/lcm_node.h"
#include "tests/common/test_support.h"
#include "tests/common/tiny_checkpoint.h"
#include "tests/viewer/http_test_client.h"

namespace msact {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kChromium = "/usr/bin/chromium-headless-shell";

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address));
  socklen_t length = sizeof(address);
  getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  close(fd);
  return ntohs(address.sin_port);
}

std::vector<uint8_t> DecodeBase64(const std::string& text) {
  std::vector<uint8_t> out;
  int buffer = 0, bits = 0;
  for (char c : text) {
    int value;
    if (c >= 'A' && c <= 'Z')
      value = c - 'A';
    else if (c >= 'a' && c <= 'z')
      value = c - 'a' + 26;
    else if (c >= '0' && c <= '9')
      value = c - '0' + 52;
    else if (c == '+')
      value = 62;
    else if (c == '/')
      value = 63;
    else
      continue;
    buffer = (buffer << 6) | value;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<uint8_t>((buffer >> bits) & 0xff));
    }
  }
  return out;
}

// "#rrggbb" -> (r, g, b).
cv::Vec3i HexColour(const std::string& hex) {
  return {std::stoi(hex.substr(1, 2), nullptr, 16), std::stoi(hex.substr(3, 2), nullptr, 16),
          std::stoi(hex.substr(5, 2), nullptr, 16)};
}

// The DevTools protocol over one page target.
class DevTools {
 public:
  explicit DevTools(const std::string& ws_path, int port) : socket_(port, ws_path) {}
  bool connected() const { return socket_.connected(); }
  json Call(const std::string& method, const json& params = json::object()) {
    const int id = ++next_id_;
    socket_.Send(json{{"id", id}, {"method", method}, {"params", params}}.dump());
    for (int waited = 0; waited < 300; ++waited) {
      const std::string message = socket_.Receive(100);
      if (message.empty()) continue;
      const json reply = json::parse(message, nullptr, false);
      if (reply.is_object() && reply.value("id", -1) == id) return reply;
    }
    ADD_FAILURE() << method << ": no reply";
    return json::object();
  }
  // The value of a JavaScript expression (promises awaited).
  json Evaluate(const std::string& expression) {
    const json reply =
        Call("Runtime.evaluate",
             {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}});
    if (!reply.contains("result") || reply["result"].contains("exceptionDetails")) {
      ADD_FAILURE() << expression << ": " << reply.dump();
      return nullptr;
    }
    return reply["result"]["result"].value("value", json());
  }
  cv::Mat Screenshot(const fs::path& keep_as) {
    const json reply = Call("Page.captureScreenshot", {{"format", "png"}});
    const std::vector<uint8_t> png = DecodeBase64(reply["result"].value("data", ""));
    cv::Mat image = cv::imdecode(png, cv::IMREAD_COLOR);
    if (!image.empty()) cv::imwrite(keep_as.string(), image);
    return image;
  }

 private:
  testing::WebSocketClient socket_;
  int next_id_ = 0;
};

class ViewerBrowserTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kChromium)) GTEST_SKIP() << kChromium << " is not installed";
    fs::create_directories(MSACT_TEST_ARTIFACTS_DIR);
  }
  void TearDown() override {
    for (pid_t pid : processes_) kill(pid, SIGTERM);
    for (pid_t pid : processes_) testing::WaitProcess(pid);
    // Debian's chromium-headless-shell is a script whose browser is a child with helpers of its
    // own: the whole process group goes.
    if (browser_group_ > 0) {
      kill(-browser_group_, SIGKILL);
      testing::WaitProcess(browser_group_);
    }
  }
  // Starts the browser in a process group of its own.
  void SpawnBrowser(std::vector<std::string> args) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
    posix_spawnattr_setpgroup(&attributes, 0);
    ASSERT_EQ(posix_spawn(&browser_group_, argv[0], nullptr, &attributes, argv.data(), environ), 0);
    posix_spawnattr_destroy(&attributes);
  }
  pid_t Spawn(std::vector<std::string> args) {
    const pid_t pid = testing::SpawnProcess(std::move(args));
    EXPECT_GT(pid, 0);
    processes_.push_back(pid);
    return pid;
  }
  // Pumps our LCM node while waiting for `done` (up to `seconds`).
  template <typename F>
  bool WaitFor(double seconds, F done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      node_->HandleFor(50);
      if (done()) return true;
    }
    return false;
  }

  testing::ScopedTempDir temp_{"msact_viewer_browser"};
  std::string url_ = testing::UniqueUdpmUrl(56000, 4000);
  std::unique_ptr<LcmNode> node_;
  std::vector<pid_t> processes_;
  pid_t browser_group_ = -1;
};

TEST_F(ViewerBrowserTest, TheLivePageDrawsWhatTheStackPublishesAndRecordsFromTheBrowser) {
  const fs::path checkpoint =
      testing::TinyCheckpoint(temp_.path(), "msact", MSACT_SIM_BINARY, MSACT_POLICY_BINARY);
  ASSERT_TRUE(fs::exists(checkpoint / "config.json"));
  const fs::path recordings = temp_.path() / "recordings";
  node_ = std::make_unique<LcmNode>(url_, "viewer-browser-test");
  std::map<int64_t, attention_points_t> attention_by_frame;
  node_->Subscribe<attention_points_t>(
      kAttentionChannel,
      [&](const attention_points_t& m, const ReceiveInfo&) {
        attention_by_frame[m.frame_utime[0]] = m;
      },
      200);

  Spawn({MSACT_SIM_BINARY, "run", "--task", "transfer_cube", "--mode", "realtime", "--cameras",
         "top", "--image", "48x64", "--lcm-url", url_, "--log-level", "warn"});
  Spawn({MSACT_POLICY_BINARY, "serve", "--checkpoint", checkpoint.string(), "--threads", "1",
         "--lcm-url", url_, "--log-level", "warn"});
  Spawn({MSACT_RECORDER_BINARY, "run", "--out", recordings.string(), "--cameras", "top", "--image",
         "48x64", "--sim", "--lcm-url", url_, "--log-level", "warn"});
  const int viewer_port = FreePort();
  Spawn({MSACT_VIEWER_BINARY, "--listen", "127.0.0.1:" + std::to_string(viewer_port),
         "--allow-control", "--cameras", "top", "--dataset", recordings.string(), "--lcm-url", url_,
         "--log-level", "warn"});
  const int devtools_port = FreePort();
  SpawnBrowser({kChromium, "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--log-level=3",
                "--remote-debugging-port=" + std::to_string(devtools_port),
                "--user-data-dir=" + (temp_.path() / "chromium").string(),
                "--window-size=1400,1400", "about:blank"});

  std::string page_ws;
  ASSERT_TRUE(WaitFor(30, [&] {
    const testing::HttpResult list = testing::HttpRequest(devtools_port, "GET", "/json/list");
    const json targets = json::parse(list.body, nullptr, false);
    if (!targets.is_array()) return false;
    for (const json& target : targets) {
      if (target.value("type", "") == "page") {
        const std::string ws = target.value("webSocketDebuggerUrl", "");
        page_ws = ws.substr(ws.find("/devtools/"));
        return true;
      }
    }
    return false;
  })) << "chromium did not start";
  DevTools browser(page_ws, devtools_port);
  ASSERT_TRUE(browser.connected());
  browser.Call("Page.navigate", {{"url", "http://127.0.0.1:" + std::to_string(viewer_port) + "/"}});

  // Frames are drawn with the points of the frame they belong to.
  const std::string view = "window.msactViewer && window.msactViewer.state.cameras.top";
  ASSERT_TRUE(WaitFor(60, [&] {
    const json drawn = browser.Evaluate("(" + view + ") ? {f: " + view +
                                        ".frames_drawn, p: " + view + ".points.length} : null");
    return drawn.is_object() && drawn["f"].get<int>() >= 2 && drawn["p"].get<int>() == 3;
  })) << "no frame with attention points drawn";
  const json first = browser.Evaluate("({f: " + view + ".frames_drawn, s: " + view +
                                      ".displayed_seq, polls: window.msactViewer.state.polls, "
                                      "newest: window.msactViewer.state.joint_newest_utime})");
  WaitFor(2, [] { return false; });
  const json second = browser.Evaluate("({f: " + view + ".frames_drawn, s: " + view +
                                       ".displayed_seq, polls: window.msactViewer.state.polls, "
                                       "joints: window.msactViewer.state.joint_samples, "
                                       "newest: window.msactViewer.state.joint_newest_utime})");
  EXPECT_GT(second["f"].get<int>(), first["f"].get<int>() + 5) << "frames do not advance";
  EXPECT_GT(second["s"].get<int64_t>(), first["s"].get<int64_t>());
  EXPECT_GT(second["joints"].get<int>(), 50) << "the joint plot has no samples";
  EXPECT_GT(second["polls"].get<int>(), first["polls"].get<int>() + 5)
      << "the page stopped polling";
  EXPECT_GT(second["newest"].get<double>(), first["newest"].get<double>() + 1e6)
      << "the joint plot did not move";

  // Freeze the page, then compare what it drew with what the policy published.
  browser.Evaluate("document.getElementById('pause').click()");
  WaitFor(0.5, [] { return false; });
  const json drawn = browser.Evaluate(
      "(() => { const v = " + view +
      "; return {frame_utime: v.overlay_frame_utime, points_px: v.points_px, points: v.points}; "
      "})()");
  const auto published = attention_by_frame.find(drawn["frame_utime"].get<int64_t>());
  ASSERT_NE(published, attention_by_frame.end())
      << "the page drew points of a frame POLICY_ATTENTION never named";
  const attention_points_t& a = published->second;
  ASSERT_EQ(drawn["points_px"].size(), static_cast<size_t>(a.num_points));
  for (int n = 0; n < a.num_points; ++n) {
    EXPECT_NEAR(drawn["points_px"][n][0].get<double>(), a.points_px[0][n][0], 1e-3);
    EXPECT_NEAR(drawn["points_px"][n][1].get<double>(), a.points_px[0][n][1], 1e-3);
  }
  // The paused canvas still moves on the page when a banner above it comes or goes (a service
  // late under load): the screenshot counts only once the canvas was in the same place before
  // and after it.
  const std::string rect_js = "(() => { const r = " + view +
                              ".canvas.getBoundingClientRect(); return [r.left, r.top]; })()";
  cv::Mat screenshot;
  json rect;
  for (int attempt = 0; attempt < 5; ++attempt) {
    rect = browser.Evaluate(rect_js);
    screenshot = browser.Screenshot(fs::path(MSACT_TEST_ARTIFACTS_DIR) / "viewer_live.png");
    if (browser.Evaluate(rect_js) == rect) break;
  }
  ASSERT_FALSE(screenshot.empty());
  const json& points = drawn["points"];
  for (size_t n = 0; n < points.size(); ++n) {
    const double x = rect[0].get<double>() + points[n]["x"].get<double>();
    const double y = rect[1].get<double>() + points[n]["y"].get<double>();
    // A point drawn later on top of this one hides it.
    bool covered = false;
    for (size_t m = n + 1; m < points.size(); ++m) {
      covered |= std::hypot(points[m]["x"].get<double>() - points[n]["x"].get<double>(),
                            points[m]["y"].get<double>() - points[n]["y"].get<double>()) < 9;
    }
    if (covered) continue;
    const cv::Vec3b bgr = screenshot.at<cv::Vec3b>(static_cast<int>(std::lround(y)),
                                                   static_cast<int>(std::lround(x)));
    const cv::Vec3i want = HexColour(points[n]["colour"].get<std::string>());
    EXPECT_NEAR(bgr[2], want[0], 40) << "point " << n << " at " << x << "," << y;
    EXPECT_NEAR(bgr[1], want[1], 40) << "point " << n;
    EXPECT_NEAR(bgr[0], want[2], 40) << "point " << n;
  }
  browser.Evaluate("document.getElementById('pause').click()");

  // A two-second episode started from the page's button.
  browser.Evaluate(
      "document.getElementById('rec-countdown-s').value = '0';"
      "document.getElementById('rec-duration-s').value = '2';"
      "document.getElementById('rec-start').click()");
  ASSERT_TRUE(WaitFor(20, [&] {
    return browser.Evaluate("window.msactViewer.state.live.recorder.state") == "RECORDING";
  })) << browser.Evaluate("document.getElementById('rec-message').textContent");
  const fs::path episode = recordings / "episode_0.hdf5";
  ASSERT_TRUE(WaitFor(30, [&] {
    return fs::exists(episode) &&
           browser.Evaluate("window.msactViewer.state.live.recorder.state") == "IDLE";
  }));
  // The recording panel shows the kept episode's quality report.
  EXPECT_TRUE(WaitFor(10, [&] {
    const json text = browser.Evaluate("document.getElementById('rec-quality').textContent");
    return text.is_string() && text.get<std::string>().find("episode_0.hdf5") != std::string::npos;
  })) << browser.Evaluate("document.getElementById('rec-quality').textContent");
  EXPECT_EQ(testing::WaitProcess(
                testing::SpawnProcess({MSACT_DATASET_BINARY, "verify", recordings.string()})),
            0);

  // The dataset browser shows it, scrubbed to a later tick.
  browser.Evaluate("document.getElementById('tab-dataset').click()");
  ASSERT_TRUE(WaitFor(10, [&] {
    const json names = browser.Evaluate(
        "window.msactViewer.dataset ? window.msactViewer.dataset.episodes.map(e => e.name) : []");
    return names == json::array({"episode_0.hdf5"});
  }));
  browser.Evaluate("window.msactViewer.openEpisode('episode_0.hdf5')");
  browser.Evaluate(
      "const s = document.getElementById('scrub'); s.value = '40';"
      "s.dispatchEvent(new Event('input'))");
  ASSERT_TRUE(
      WaitFor(10, [&] { return browser.Evaluate("window.msactViewer.state.dataset_tick") == 40; }));
  WaitFor(0.5, [] { return false; });
  EXPECT_FALSE(
      browser.Screenshot(fs::path(MSACT_TEST_ARTIFACTS_DIR) / "viewer_dataset.png").empty());
}

}  // namespace
}  // namespace msact
