#include "services/sim/episode_trace.h"

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "services/common/atomic_file.h"
#include "services/common/channels.h"
#include "services/sim/camera_projection.h"

namespace msact::sim {
namespace {

namespace fs = std::filesystem;

const char* const kFingers[2][2] = {
    {"vx300s_left/10_left_gripper_finger", "vx300s_left/10_right_gripper_finger"},
    {"vx300s_right/10_left_gripper_finger", "vx300s_right/10_right_gripper_finger"}};

void WritePpm(const fs::path& path, const Image& frame) {
  std::ofstream out(path, std::ios::binary);
  out << "P6\n" << frame.width << " " << frame.height << "\n255\n";
  out.write(reinterpret_cast<const char*>(frame.data.data()),
            static_cast<std::streamsize>(frame.data.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

nlohmann::json Pixels(const std::vector<std::array<double, 2>>& points) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& p : points) list.push_back({p[0], p[1]});
  return list;
}

}  // namespace

EpisodeTracer::EpisodeTracer(LcmNode* node, std::string camera) : camera_(std::move(camera)) {
  node->Subscribe<attention_points_t>(kAttentionChannel,
                                      [this](const attention_points_t& m, const ReceiveInfo&) {
                                        points_[m.observation_utime] = m;
                                      });
  node->Subscribe<modality_attention_t>(kModalityAttentionChannel,
                                        [this](const modality_attention_t& m, const ReceiveInfo&) {
                                          modality_[m.observation_utime] = m;
                                        });
}

void EpisodeTracer::BeginEpisode() {
  ticks_.clear();
  frames_.clear();
  points_.clear();
  modality_.clear();
  last_stage_ = 0;
  last_tick_ = -1;
}

void EpisodeTracer::OnObservation(const AlohaSim& sim, int camera_id, int64_t observation_utime,
                                  const Image& frame) {
  width_ = frame.width;
  height_ = frame.height;
  TracedTick t;
  t.tick = sim.tick();
  t.observation_utime = observation_utime;
  t.stage = sim.reward_stage();
  const mjModel* m = sim.model();
  const mjData* d = sim.data();
  if (m != finger_geoms_model_) {  // looked up once per scene, not per tick
    finger_geoms_model_ = m;
    finger_geoms_.clear();
    for (const auto& fingers : kFingers) {
      finger_geoms_.push_back(
          {mj_name2id(m, mjOBJ_GEOM, fingers[0]), mj_name2id(m, mjOBJ_GEOM, fingers[1])});
    }
  }
  auto project = [&](const double* world) {
    const auto px = ProjectToImage(m, d, camera_id, frame.width, frame.height, world);
    return px ? *px : std::array<double, 2>{-1, -1};
  };
  for (const ObjectPose& pose : sim.ObjectPoses()) t.objects_px.push_back(project(pose.data()));
  for (const auto& [a, b] : finger_geoms_) {
    if (a < 0 || b < 0) continue;
    double middle[3];
    for (int i = 0; i < 3; ++i)
      middle[i] = 0.5 * (d->geom_xpos[3 * a + i] + d->geom_xpos[3 * b + i]);
    t.grippers_px.push_back(project(middle));
  }
  if (ticks_.empty() || sim.max_reward_stage() > last_stage_) frames_[t.tick] = frame;
  last_stage_ = std::max(last_stage_, sim.max_reward_stage());
  last_frame_ = frame;
  last_tick_ = t.tick;
  ticks_.push_back(std::move(t));
}

void EpisodeTracer::WriteEpisode(const std::string& dir) {
  fs::create_directories(dir);
  if (last_tick_ >= 0) frames_[last_tick_] = last_frame_;
  nlohmann::json root;
  root["camera"] = camera_;
  root["width"] = width_;
  root["height"] = height_;
  root["ticks"] = nlohmann::json::array();
  for (size_t i = 0; i < ticks_.size(); ++i) {
    TracedTick& t = ticks_[i];
    nlohmann::json j = {{"tick", t.tick},
                        {"stage", t.stage},
                        {"objects_px", Pixels(t.objects_px)},
                        {"grippers_px", Pixels(t.grippers_px)}};
    const auto points = points_.find(t.observation_utime);
    if (points != points_.end()) {
      const attention_points_t& a = points->second;
      for (int c = 0; c < a.num_cameras; ++c) {
        if (a.camera_names[c] != camera_) continue;
        for (const auto& p : a.points_px[c]) t.points_px.push_back({p[0], p[1]});
        j["points_px"] = Pixels(t.points_px);
        if (frames_.count(t.tick) > 0) {
          nlohmann::json future = nlohmann::json::array();  // per step, per point, normalised
          for (const auto& step : a.future_xy[c]) {
            nlohmann::json row = nlohmann::json::array();
            for (const auto& p : step) row.push_back({p[0] * (width_ - 1), p[1] * (height_ - 1)});
            future.push_back(row);
          }
          j["future_px"] = future;
        }
      }
    }
    const auto modality = modality_.find(t.observation_utime);
    if (modality != modality_.end()) {
      j["intensity"] = modality->second.intensity;
      root["modality_names"] = modality->second.modality_names;
      root["modality_token_counts"] = modality->second.token_counts;
    }
    if (frames_.count(t.tick) > 0) {
      const std::string file = "frame_" + std::to_string(t.tick) + ".ppm";
      WritePpm(fs::path(dir) / file, frames_[t.tick]);
      j["frame"] = file;
    }
    root["ticks"].push_back(j);
  }
  WriteFileAtomically(fs::path(dir) / "trace.json", root.dump() + "\n");
}

}  // namespace msact::sim
