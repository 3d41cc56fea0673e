#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "services/common/lcm_node.h"
#include "services/viewer/dataset_browser.h"
#include "services/viewer/http_server.h"
#include "services/viewer/live_view.h"

namespace msact::viewer {

/// How the viewer runs; main fills it from flags.
struct ViewerConfig {
  std::string listen = "127.0.0.1:8080";  ///< HOST:PORT the page is served on
  int http_threads = 4;
  std::vector<std::string> cameras;  ///< subscribed as CAMERA_<NAME>
  std::string dataset_dir;           ///< the dataset browser's directory; empty: none
  LiveView::Config live;
};

/// msact-viewer: LCM in, HTTP out. Subscribes to the stack's channels on the node's thread and
/// keeps what the page shows in a LiveView; answers the page's requests on the HTTP threads
/// (under one mutex with the LCM thread); publishes the page's recording requests as
/// RECORDER_CONTROL from the node's thread, only when `live.allow_control` is set.
///
/// Routes: `/` (the page), `/api/live`, `/api/frame?camera=&seq=`, `POST /api/recorder`,
/// `/api/dataset`, `/api/dataset/episode?name=`, `/api/dataset/frame?name=&camera=&tick=`.
class ViewerService {
 public:
  /// Borrows `node` (must outlive this); starts the HTTP server. @throws HttpError.
  ViewerService(const ViewerConfig& config, LcmNode* node);
  ~ViewerService();

  /// Handles LCM for up to `timeout_ms`, then publishes due recorder commands and the
  /// heartbeat's metrics. Call from the node's thread.
  void Poll(int timeout_ms);

  int port() const { return server_->port(); }
  /// The URL to open, for the log line.
  std::string url() const;

  /// Route handlers, public for tests that call them without a socket.
  HttpResponse HandleLive(const HttpRequest& request);
  HttpResponse HandleFrame(const HttpRequest& request);
  HttpResponse HandleRecorder(const HttpRequest& request);
  HttpResponse HandleDataset(const HttpRequest& request);
  HttpResponse HandleDatasetEpisode(const HttpRequest& request);
  HttpResponse HandleDatasetFrame(const HttpRequest& request);

 private:
  void Subscribe();
  int64_t NowUtime() const { return node_->clock().NowUtime(); }

  ViewerConfig config_;
  LcmNode* node_;
  mutable std::mutex mutex_;  // guards live_
  LiveView live_;
  std::unique_ptr<DatasetBrowser> dataset_;
  std::atomic<int64_t> http_requests_{0};
  std::unique_ptr<HttpServer> server_;  // last: its threads stop before the rest goes
};

}  // namespace msact::viewer
