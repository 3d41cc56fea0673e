#include "services/viewer/camera_feed.h"

#include <algorithm>

namespace msact::viewer {

CameraFeeds::CameraFeeds(const Config& config) : config_(config) {}

void CameraFeeds::OnFrame(const std::string& camera, const image_t& frame, int64_t recv_utime) {
  if (!Configured(camera)) {
    ++ignored_;
    return;
  }
  Feed& feed = feeds_[camera];
  if (!feed.frames.empty()) {
    const int64_t previous_seq = feed.frames.back()->seq;
    if (frame.seq > previous_seq + 1) feed.dropped += frame.seq - previous_seq - 1;
  }
  feed.frames.push_back(std::make_shared<const image_t>(frame));
  while (static_cast<int>(feed.frames.size()) > config_.frames_per_camera) feed.frames.pop_front();
  feed.recent_recv_utime.push_back(recv_utime);
  while (feed.recent_recv_utime.front() < recv_utime - 1'000'000)
    feed.recent_recv_utime.pop_front();
  feed.last_recv_utime = recv_utime;
  ++feed.frames_received;
  // Points can arrive before their frame when two publishers' packets cross on the network.
  if (feed.overlay && feed.overlay->frame_seq < 0) AttachOverlay(&feed);
  // An overlay whose frame left the ring must not be shown over a newer one.
  if (feed.overlay && feed.overlay->frame_seq >= 0 &&
      feed.overlay->frame_seq < feed.frames.front()->seq) {
    feed.overlay->frame_seq = -1;
  }
}

void CameraFeeds::OnAttention(const attention_points_t& attention) {
  for (int c = 0; c < attention.num_cameras; ++c) {
    FrameOverlay overlay;
    overlay.frame_utime = attention.frame_utime[c];
    overlay.attention_seq = attention.seq;
    const float width_px = static_cast<float>(std::max(attention.image_width[c] - 1, 0));
    const float height_px = static_cast<float>(std::max(attention.image_height[c] - 1, 0));
    for (int n = 0; n < attention.num_points; ++n) {
      overlay.points_px.push_back({attention.points_px[c][n][0], attention.points_px[c][n][1]});
    }
    for (int k = 0; k < attention.num_future_steps; ++k) {
      std::vector<std::array<float, 2>> step;
      for (int n = 0; n < attention.num_points; ++n) {
        step.push_back({attention.future_xy[c][k][n][0] * width_px,
                        attention.future_xy[c][k][n][1] * height_px});
      }
      overlay.future_px.push_back(std::move(step));
    }
    const std::string& camera = attention.camera_names[c];
    if (!Configured(camera)) {
      ++ignored_;
      continue;
    }
    Feed& feed = feeds_[camera];
    feed.overlay = std::move(overlay);
    AttachOverlay(&feed);
  }
}

bool CameraFeeds::Configured(const std::string& camera) const {
  return std::find(config_.cameras.begin(), config_.cameras.end(), camera) != config_.cameras.end();
}

void CameraFeeds::AttachOverlay(Feed* feed) const {
  for (const auto& frame : feed->frames) {
    if (frame->utime == feed->overlay->frame_utime) {
      feed->overlay->frame_seq = frame->seq;
      return;
    }
  }
  feed->overlay->frame_seq = -1;
}

std::vector<CameraSummary> CameraFeeds::Summaries(int64_t now_utime) const {
  std::vector<CameraSummary> out;
  for (const auto& [name, feed] : feeds_) {
    CameraSummary s;
    s.name = name;
    s.frames = feed.frames_received;
    s.dropped = feed.dropped;
    s.overlay = feed.overlay;
    if (!feed.frames.empty()) {
      const image_t& newest = *feed.frames.back();
      s.latest_seq = newest.seq;
      s.latest_utime = newest.utime;
      s.width = newest.width;
      s.height = newest.height;
      s.age_ms = static_cast<double>(now_utime - feed.last_recv_utime) / 1000.0;
      s.fps = static_cast<double>(
          std::count_if(feed.recent_recv_utime.begin(), feed.recent_recv_utime.end(),
                        [&](int64_t t) { return t >= now_utime - 1'000'000; }));
    }
    // A camera known only from attention points has never sent a frame: stale too.
    s.stale = feed.frames.empty() || now_utime - feed.last_recv_utime > config_.stale_after_us;
    out.push_back(std::move(s));
  }
  return out;
}

std::shared_ptr<const image_t> CameraFeeds::Frame(const std::string& camera, int64_t seq) const {
  const auto it = feeds_.find(camera);
  if (it == feeds_.end() || it->second.frames.empty()) return nullptr;
  if (seq < 0) return it->second.frames.back();
  for (const auto& frame : it->second.frames) {
    if (frame->seq == seq) return frame;
  }
  return nullptr;
}

}  // namespace msact::viewer
