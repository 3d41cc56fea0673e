#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "msact/sim_task_status_t.hpp"
#include "services/viewer/camera_feed.h"
#include "services/viewer/health_board.h"
#include "services/viewer/joint_history.h"
#include "services/viewer/recording_control.h"

namespace msact::viewer {

/// Everything the live page shows, built from LCM messages: the camera feeds with their
/// attention overlays, the joint plot, the health table, the policy's latency, the sim's task
/// stage and the recorder, plus the banners that say what is wrong. `Snapshot()` is the JSON the
/// page polls (`GET /api/live`); its field names are the page's contract.
///
/// Not thread-safe; ViewerService guards it.
class LiveView {
 public:
  struct Config {
    CameraFeeds::Config cameras;
    JointHistory::Config joints;
    HealthBoard::Config health;
    bool allow_control = false;  ///< the page may drive the recorder
  };
  explicit LiveView(const Config& config);

  CameraFeeds& cameras() { return cameras_; }
  const CameraFeeds& cameras() const { return cameras_; }
  JointHistory& joints() { return joints_; }
  HealthBoard& health() { return health_; }
  RecordingControl& recording() { return recording_; }

  void OnHeartbeat(const service_heartbeat_t& heartbeat, int64_t recv_utime);
  void OnTaskStatus(const sim_task_status_t& status, int64_t recv_utime);

  /// Banners: stale cameras, arms holding or faulted, silent or failing services, recorder
  /// errors.
  std::vector<Banner> Banners(int64_t now_utime) const;
  nlohmann::json Snapshot(int64_t now_utime) const;

 private:
  Config config_;
  CameraFeeds cameras_;
  JointHistory joints_;
  HealthBoard health_;
  RecordingControl recording_;
  std::optional<sim_task_status_t> task_;
  int64_t task_recv_utime_ = 0;
};

}  // namespace msact::viewer
