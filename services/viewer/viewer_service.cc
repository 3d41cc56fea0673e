#include "services/viewer/viewer_service.h"

#include <nlohmann/json.hpp>

#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "msact/policy_status_t.hpp"
#include "msact/recorder_control_t.hpp"
#include "msact/recorder_status_t.hpp"
#include "msact/sim_task_status_t.hpp"
#include "services/common/channels.h"
#include "services/common/image_codec.h"
#include "services/viewer/web_assets.h"

namespace msact::viewer {
namespace {

using nlohmann::json;

constexpr int kLiveJpegQuality = 85;
// Raw frames are large: a short queue keeps the newest instead of a backlog.
constexpr int kFrameQueueCapacity = 4;

int64_t ParseInt(const HttpRequest& request, const std::string& name, int64_t fallback) {
  const auto it = request.query.find(name);
  if (it == request.query.end() || it->second.empty()) return fallback;
  size_t used = 0;
  int64_t value = 0;
  try {
    value = std::stoll(it->second, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != it->second.size()) throw BrowseError(400, name + " must be a whole number");
  return value;
}

std::string Param(const HttpRequest& request, const std::string& name) {
  const auto it = request.query.find(name);
  if (it == request.query.end() || it->second.empty()) {
    throw BrowseError(400, "missing parameter " + name);
  }
  return it->second;
}

LiveView::Config WithCameras(LiveView::Config live, const std::vector<std::string>& cameras) {
  live.cameras.cameras = cameras;
  return live;
}

HttpResponse Jpeg(std::vector<uint8_t> bytes) {
  return {200, "image/jpeg", std::string(bytes.begin(), bytes.end())};
}

// Turns a BrowseError into its status; the server turns anything else into a 500.
template <typename F>
HttpResponse Answer(F&& body) {
  try {
    return body();
  } catch (const BrowseError& error) {
    return HttpResponse::Error(error.http_status(), error.what());
  }
}

std::vector<uint8_t> FrameAsJpeg(const image_t& frame) {
  if (frame.pixel_format == image_t::PIXEL_FORMAT_JPEG) return frame.data;
  thread_local ImageCodec codec;
  const ImageView view{frame.width, frame.height, static_cast<PixelFormat>(frame.pixel_format),
                       frame.row_stride, frame.data.data()};
  return codec.EncodeJpeg(view, kLiveJpegQuality);
}

}  // namespace

ViewerService::ViewerService(const ViewerConfig& config, LcmNode* node)
    : config_(config), node_(node), live_(WithCameras(config.live, config.cameras)) {
  if (!config_.dataset_dir.empty())
    dataset_ = std::make_unique<DatasetBrowser>(config_.dataset_dir);
  Subscribe();
  std::vector<std::pair<std::string, HttpHandler>> routes;
  for (const WebAsset& asset : WebAssets()) {
    routes.emplace_back(std::string(asset.path), [asset](const HttpRequest&) {
      return HttpResponse{200, std::string(asset.content_type) + "; charset=utf-8",
                          std::string(asset.body)};
    });
  }
  const auto bind = [this](HttpResponse (ViewerService::*handler)(const HttpRequest&)) {
    return [this, handler](const HttpRequest& request) {
      ++http_requests_;
      return (this->*handler)(request);
    };
  };
  routes.emplace_back("/api/live", bind(&ViewerService::HandleLive));
  routes.emplace_back("/api/frame", bind(&ViewerService::HandleFrame));
  routes.emplace_back("/api/recorder", bind(&ViewerService::HandleRecorder));
  routes.emplace_back("/api/dataset", bind(&ViewerService::HandleDataset));
  routes.emplace_back("/api/dataset/episode", bind(&ViewerService::HandleDatasetEpisode));
  routes.emplace_back("/api/dataset/frame", bind(&ViewerService::HandleDatasetFrame));
  server_ = std::make_unique<HttpServer>(config_.listen, config_.http_threads, std::move(routes));
  node_->SetState(service_heartbeat_t::STATE_RUNNING);
}

ViewerService::~ViewerService() { server_.reset(); }

std::string ViewerService::url() const {
  const size_t colon = config_.listen.rfind(':');
  std::string host = colon == std::string::npos ? "127.0.0.1" : config_.listen.substr(0, colon);
  if (host.empty() || host == "0.0.0.0") host = "<this host>";
  return "http://" + host + ":" + std::to_string(port()) + "/";
}

void ViewerService::Subscribe() {
  for (const std::string& camera : config_.cameras) {
    node_->Subscribe<image_t>(
        CameraChannel(camera),
        [this, camera](const image_t& m, const ReceiveInfo& info) {
          std::lock_guard<std::mutex> lock(mutex_);
          live_.cameras().OnFrame(camera, m, info.recv_utime);
        },
        kFrameQueueCapacity);
  }
  node_->Subscribe<attention_points_t>(kAttentionChannel,
                                       [this](const attention_points_t& m, const ReceiveInfo&) {
                                         std::lock_guard<std::mutex> lock(mutex_);
                                         live_.cameras().OnAttention(m);
                                       });
  node_->Subscribe<arm_state_t>(kStateChannel, [this](const arm_state_t& m, const ReceiveInfo& i) {
    std::lock_guard<std::mutex> lock(mutex_);
    live_.joints().OnState(m, i.recv_utime);
  });
  node_->Subscribe<arm_state_t>(kLeaderStateChannel,
                                [this](const arm_state_t& m, const ReceiveInfo& i) {
                                  std::lock_guard<std::mutex> lock(mutex_);
                                  live_.joints().OnLeader(m, i.recv_utime);
                                });
  node_->Subscribe<arm_command_t>(kCommandChannel,
                                  [this](const arm_command_t& m, const ReceiveInfo& i) {
                                    std::lock_guard<std::mutex> lock(mutex_);
                                    live_.joints().OnCommand(m, i.recv_utime);
                                  });
  node_->Subscribe<service_heartbeat_t>(kHeartbeatChannel,
                                        [this](const service_heartbeat_t& m, const ReceiveInfo& i) {
                                          std::lock_guard<std::mutex> lock(mutex_);
                                          live_.OnHeartbeat(m, i.recv_utime);
                                        });
  node_->Subscribe<policy_status_t>(kPolicyStatusChannel,
                                    [this](const policy_status_t& m, const ReceiveInfo& i) {
                                      std::lock_guard<std::mutex> lock(mutex_);
                                      live_.health().OnPolicyStatus(m, i.recv_utime);
                                    });
  node_->Subscribe<sim_task_status_t>(kSimTaskStatusChannel,
                                      [this](const sim_task_status_t& m, const ReceiveInfo& i) {
                                        std::lock_guard<std::mutex> lock(mutex_);
                                        live_.OnTaskStatus(m, i.recv_utime);
                                      });
  node_->Subscribe<recorder_status_t>(kRecorderStatusChannel,
                                      [this](const recorder_status_t& m, const ReceiveInfo&) {
                                        std::lock_guard<std::mutex> lock(mutex_);
                                        live_.recording().OnStatus(m);
                                      });
}

void ViewerService::Poll(int timeout_ms) {
  node_->HandleFor(timeout_ms);
  std::vector<recorder_control_t> due;
  int64_t ignored_cameras = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    due = live_.recording().TakeDue(NowUtime());
    ignored_cameras = live_.cameras().ignored();
  }
  for (recorder_control_t& control : due) {
    control.utime = NowUtime();
    node_->Publish(kRecorderControlChannel, &control);
  }
  node_->SetMetric("http_requests", static_cast<double>(http_requests_.load()));
  node_->SetMetric("ignored_cameras", static_cast<double>(ignored_cameras));
}

HttpResponse ViewerService::HandleLive(const HttpRequest&) {
  std::lock_guard<std::mutex> lock(mutex_);
  json snapshot = live_.Snapshot(NowUtime());
  snapshot["dataset_dir"] = dataset_ ? dataset_->dir() : "";
  return HttpResponse::Json(snapshot);
}

HttpResponse ViewerService::HandleFrame(const HttpRequest& request) {
  return Answer([&] {
    const std::string camera = Param(request, "camera");
    const int64_t seq = ParseInt(request, "seq", -1);
    std::shared_ptr<const image_t> frame;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      frame = live_.cameras().Frame(camera, seq);
    }
    if (!frame)
      throw BrowseError(404, "frame " + std::to_string(seq) + " of " + camera + " is gone");
    // Encoding a raw frame happens outside the lock, on the HTTP thread.
    return Jpeg(FrameAsJpeg(*frame));
  });
}

HttpResponse ViewerService::HandleRecorder(const HttpRequest& request) {
  if (request.method != "POST") return HttpResponse::Error(405, "POST only");
  if (!config_.live.allow_control) {
    return HttpResponse::Error(403, "read-only viewer: start msact-viewer with --allow-control");
  }
  // A custom header cannot be sent cross-site without a CORS preflight, which this server never
  // grants: another site open in the operator's browser cannot start a recording.
  if (request.headers.count("x-msact-control") == 0) {
    return HttpResponse::Error(403, "missing X-Msact-Control header");
  }
  json body = json::parse(request.body, nullptr, /*allow_exceptions=*/false);
  if (!body.is_object() || !body.contains("action") || !body["action"].is_string()) {
    return HttpResponse::Error(400, "body must be JSON {\"action\": ...}");
  }
  const auto number = [&](const char* key, double fallback) {
    return body.contains(key) && body[key].is_number() ? body[key].get<double>() : fallback;
  };
  const std::string task =
      body.contains("task") && body["task"].is_string() ? body["task"].get<std::string>() : "";
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string error =
      live_.recording().Request(body["action"].get<std::string>(), number("countdown_s", 3),
                                number("duration_s", 0), task, NowUtime());
  if (!error.empty()) return HttpResponse::Error(409, error);
  return HttpResponse::Json(json{{"accepted", body["action"]}}, 202);
}

HttpResponse ViewerService::HandleDataset(const HttpRequest&) {
  if (!dataset_)
    return HttpResponse::Error(404, "no dataset: start msact-viewer with --dataset DIR");
  return HttpResponse::Json(dataset_->ListEpisodes());
}

HttpResponse ViewerService::HandleDatasetEpisode(const HttpRequest& request) {
  if (!dataset_)
    return HttpResponse::Error(404, "no dataset: start msact-viewer with --dataset DIR");
  return Answer([&] { return HttpResponse::Json(dataset_->Episode(Param(request, "name"))); });
}

HttpResponse ViewerService::HandleDatasetFrame(const HttpRequest& request) {
  if (!dataset_)
    return HttpResponse::Error(404, "no dataset: start msact-viewer with --dataset DIR");
  return Answer([&] {
    return Jpeg(dataset_->FrameJpeg(Param(request, "name"), Param(request, "camera"),
                                    ParseInt(request, "tick", 0)));
  });
}

}  // namespace msact::viewer
