#include "services/recorder/dataset_tools.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <memory>
#include <sstream>

#include "services/common/episode_files.h"
#include "services/common/robot_spec.h"
#include "services/recorder/repair.h"

namespace msact::recorder {
namespace {

const char* StorageName(ImageStorage storage) {
  return storage == ImageStorage::kJpeg ? "jpeg" : "raw";
}

std::string JointName(size_t j, size_t num_joints) {
  if (num_joints == static_cast<size_t>(aloha::kNumJoints)) return aloha::JointNames()[j];
  return "joint_" + std::to_string(j);
}

// Welford's running mean and variance per joint.
class JointAccumulator {
 public:
  void Add(const std::vector<float>& rows, size_t joints) {
    if (count_ == 0) {
      mean_.assign(joints, 0);
      m2_.assign(joints, 0);
      min_.assign(joints, INFINITY);
      max_.assign(joints, -INFINITY);
    }
    if (joints != mean_.size()) {
      throw EpisodeFormatError("episodes disagree on the number of joints");
    }
    for (size_t row = 0; row * joints < rows.size(); ++row) {
      ++count_;
      for (size_t j = 0; j < joints; ++j) {
        const double value = rows[row * joints + j];
        const double delta = value - mean_[j];
        mean_[j] += delta / count_;
        m2_[j] += delta * (value - mean_[j]);
        min_[j] = std::min(min_[j], value);
        max_[j] = std::max(max_[j], value);
      }
    }
  }
  JointStatistics Result() const {
    JointStatistics stats{mean_, {}, min_, max_};
    for (double m2 : m2_) {
      const double variance = count_ > 1 ? m2 / (count_ - 1) : 0;
      stats.std.push_back(std::max(std::sqrt(variance), DatasetStatistics::kMinStd));
    }
    return stats;
  }

 private:
  int64_t count_ = 0;
  std::vector<double> mean_, m2_, min_, max_;
};

}  // namespace

std::vector<EpisodeSummary> SummarizeDataset(const std::string& dir) {
  std::vector<EpisodeSummary> episodes;
  for (const EpisodeFileEntry& entry : ListEpisodeFiles(dir)) {
    EpisodeSummary summary;
    summary.index = entry.index;
    summary.path = entry.path;
    summary.partial = entry.partial;
    summary.being_written = entry.being_written;
    try {
      EpisodeReader reader(entry.path);
      summary.num_ticks = reader.num_ticks();
      summary.layout = reader.layout();
      summary.sim = reader.metadata().sim;
      summary.task = reader.metadata().task;
      summary.complete = reader.complete();
      summary.quality = QualityFromEpisode(reader);
    } catch (const EpisodeFormatError& error) {
      summary.open_error = error.what();
    }
    const auto attributes = ReadNumericRootAttributes(entry.path);
    const auto repaired = attributes.find("msact_repaired");
    summary.repaired = repaired != attributes.end() && repaired->second != 0;
    episodes.push_back(summary);
  }
  return episodes;
}

std::string FormatDatasetInfo(const std::vector<EpisodeSummary>& episodes) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1);
  int64_t total_ticks = 0;
  int usable = 0;
  out << std::left << std::setw(24) << "file" << std::right << std::setw(7) << "ticks"
      << std::setw(8) << "sec" << std::setw(8) << "Hz" << std::setw(10) << "gap_ms" << std::setw(9)
      << "dropped"
      << "  images  cameras / notes\n";
  for (const EpisodeSummary& e : episodes) {
    const std::string name = e.path.substr(e.path.find_last_of('/') + 1);
    out << std::left << std::setw(24) << name << std::right;
    if (!e.open_error.empty()) {
      out << "  UNREADABLE: " << e.open_error << "\n";
      continue;
    }
    const QualityReport& q = e.quality;
    int64_t dropped = 0;
    for (const auto& [camera, count] : q.dropped_frames) dropped += count;
    out << std::setw(7) << e.num_ticks << std::setw(8) << q.duration_s << std::setw(8)
        << q.mean_rate_hz << std::setw(10) << (q.worst_gaps_ms.empty() ? 0.0 : q.worst_gaps_ms[0])
        << std::setw(9) << dropped << "  " << StorageName(e.layout.storage) << " "
        << e.layout.image_width << "x" << e.layout.image_height << "  ";
    for (size_t c = 0; c < e.layout.camera_names.size(); ++c) {
      const std::string& camera = e.layout.camera_names[c];
      out << (c ? "," : "") << camera;
      const auto it = q.dropped_frames.find(camera);
      if (it != q.dropped_frames.end() && it->second > 0) out << "(" << it->second << " dropped)";
    }
    if (e.sim) out << "  sim";
    if (!e.task.empty()) out << "  task=" << e.task;
    if (e.being_written) {
      out << "  BEING RECORDED";
    } else if (e.partial) {
      out << "  UNFINISHED: run msact-recorder repair";
    }
    if (!e.partial && !e.complete) out << "  NOT MARKED COMPLETE";
    if (e.repaired) out << "  repaired (truncated)";
    if (!q.rate_ok()) out << "  LOW RATE (<" << kMinEpisodeRateHz << " Hz)";
    out << "\n";
    if (!e.partial) {
      total_ticks += e.num_ticks;
      ++usable;
    }
  }
  out << usable << " episodes, " << total_ticks << " ticks ("
      << total_ticks * aloha::kControlPeriodUs / 1e6 << " s at 50 Hz)";
  const int partials = static_cast<int>(
      std::count_if(episodes.begin(), episodes.end(), [](const auto& e) { return e.partial; }));
  if (partials > 0) out << ", " << partials << " unfinished";
  out << "\n";
  return out.str();
}

std::vector<VerifyIssue> VerifyDataset(const std::string& dir) {
  std::vector<VerifyIssue> issues;
  const std::vector<EpisodeFileEntry> entries = ListEpisodeFiles(dir);
  if (entries.empty()) {
    issues.push_back({dir, "no episode_<N>.hdf5 files", true});
    return issues;
  }
  std::unique_ptr<EpisodeLayout> reference;
  std::string reference_path;
  std::vector<int64_t> indices;
  for (const EpisodeFileEntry& entry : entries) {
    const std::string& path = entry.path;
    if (entry.being_written) {
      issues.push_back({path, "being recorded now (a recorder has it open)", false});
      continue;
    }
    if (entry.partial) {
      issues.push_back(
          {path,
           FlushedTicks(path) > 0
               ? "unfinished episode (the recorder never closed it): run `msact-recorder repair " +
                     path + "`"
               : "unfinished episode with no complete tick (the recorder stopped within its "
                 "first flush interval): `msact-recorder repair --discard-empty " +
                     path + "` deletes it",
           true});
      continue;
    }
    indices.push_back(entry.index);
    auto fail = [&](const std::string& problem, bool fatal = true) {
      issues.push_back({path, problem, fatal});
    };
    try {
      EpisodeReader reader(path);
      const EpisodeLayout& layout = reader.layout();
      const int64_t ticks = reader.num_ticks();
      const size_t joints = layout.num_joints;
      if (!reader.complete()) fail("not marked complete (msact_complete is false)");
      if (ticks == 0) fail("has no ticks");
      const auto attributes = ReadNumericRootAttributes(path);
      if (const auto it = attributes.find("num_ticks");
          it != attributes.end() && static_cast<int64_t>(it->second) != ticks) {
        fail("num_ticks attribute says " + std::to_string(static_cast<int64_t>(it->second)) +
             " but the datasets hold " + std::to_string(ticks));
      }
      if (const auto it = attributes.find("msact_repaired");
          it != attributes.end() && it->second != 0) {
        fail("repaired: truncated after a recorder crash", false);
      }
      if (joints != static_cast<size_t>(aloha::kNumJoints)) {
        fail("has " + std::to_string(joints) + " joints, ALOHA has " +
             std::to_string(aloha::kNumJoints));
      }
      for (const char* name : {"qpos", "qvel", "effort", "action"}) {
        const std::vector<float> values = reader.ReadJointArray(name);
        for (size_t i = 0; i < values.size(); ++i) {
          if (!std::isfinite(values[i]) || std::abs(values[i]) > aloha::kMaxPlausibleJointValue) {
            fail(std::string(name) +
                 (std::isfinite(values[i])
                      ? " holds an absurd value (" + std::to_string(values[i]) + ")"
                      : " is not finite") +
                 " at tick " + std::to_string(i / joints) + ", joint " +
                 JointName(i % joints, joints));
            break;
          }
        }
      }
      const std::vector<int64_t> utime = reader.ReadTickUtime();
      for (size_t t = 1; t < utime.size(); ++t) {
        if (utime[t] <= utime[t - 1]) {
          fail("tick utime does not increase at tick " + std::to_string(t));
          break;
        }
      }
      Image frame;
      for (const auto& camera : layout.camera_names) {
        reader.ReadImageUtime(camera);
        const std::vector<uint8_t> dropped = reader.ReadFrameDropped(camera);
        const int64_t num_dropped = std::count(dropped.begin(), dropped.end(), uint8_t{1});
        if (ticks > 0 && num_dropped == ticks) {
          fail("every frame of camera " + camera +
               " is marked dropped: the episode holds no image of it");
        } else if (2 * num_dropped > ticks) {
          fail(std::to_string(num_dropped) + " of " + std::to_string(ticks) + " frames of camera " +
                   camera + " are marked dropped",
               false);
        }
        for (int64_t t = 0; t < ticks; ++t) reader.ReadFrame(camera, t, &frame);
      }
      const QualityReport quality = QualityFromEpisode(reader);
      if (!quality.rate_ok()) {
        std::ostringstream rate;
        rate << std::fixed << std::setprecision(1) << "mean control rate " << quality.mean_rate_hz
             << " Hz is below " << kMinEpisodeRateHz << " Hz (ACT re-collects such episodes)";
        fail(rate.str(), false);
      }
      if (!reference) {
        reference = std::make_unique<EpisodeLayout>(layout);
        reference_path = path;
      } else if (layout.camera_names != reference->camera_names ||
                 layout.image_width != reference->image_width ||
                 layout.image_height != reference->image_height ||
                 layout.num_joints != reference->num_joints) {
        fail("cameras, image size or joint count differ from " + reference_path);
      }
    } catch (const std::exception& error) {
      fail(error.what());
    }
  }
  std::sort(indices.begin(), indices.end());
  for (int64_t expected = 0, i = 0; i < static_cast<int64_t>(indices.size()); ++expected, ++i) {
    if (indices[i] != expected) {
      issues.push_back({EpisodePath(dir, expected),
                        "missing: ACT loads episode_0 .. episode_" +
                            std::to_string(indices.size() - 1) + " and expects no gaps",
                        true});
      break;
    }
  }
  return issues;
}

DatasetStatistics ComputeDatasetStatistics(const std::string& dir) {
  DatasetStatistics stats;
  JointAccumulator qpos, action;
  for (const EpisodeFileEntry& entry : ListEpisodeFiles(dir)) {
    if (entry.partial) continue;
    EpisodeReader reader(entry.path);
    const size_t joints = reader.layout().num_joints;
    qpos.Add(reader.ReadJointArray("qpos"), joints);
    action.Add(reader.ReadJointArray("action"), joints);
    const int64_t ticks = reader.num_ticks();
    stats.min_episode_ticks =
        stats.episodes == 0 ? ticks : std::min(stats.min_episode_ticks, ticks);
    stats.max_episode_ticks = std::max(stats.max_episode_ticks, ticks);
    stats.ticks += ticks;
    ++stats.episodes;
  }
  if (stats.episodes > 0) {
    stats.qpos = qpos.Result();
    stats.action = action.Result();
  }
  return stats;
}

std::string FormatDatasetStatistics(const DatasetStatistics& stats) {
  std::ostringstream out;
  out << stats.episodes << " episodes, " << stats.ticks << " ticks (episode length "
      << stats.min_episode_ticks << ".." << stats.max_episode_ticks << ")\n";
  if (stats.episodes == 0) return out.str();
  out << std::fixed << std::setprecision(4);
  out << std::left << std::setw(20) << "joint" << std::right;
  for (const char* h : {"qpos_mean", "qpos_std", "qpos_min", "qpos_max", "act_mean", "act_std",
                        "act_min", "act_max"}) {
    out << std::setw(11) << h;
  }
  out << "\n";
  const size_t joints = stats.qpos.mean.size();
  for (size_t j = 0; j < joints; ++j) {
    out << std::left << std::setw(20) << JointName(j, joints) << std::right;
    for (const JointStatistics* s : {&stats.qpos, &stats.action}) {
      out << std::setw(11) << s->mean[j] << std::setw(11) << s->std[j] << std::setw(11) << s->min[j]
          << std::setw(11) << s->max[j];
    }
    out << "\n";
  }
  out << "(std with Bessel's correction, clipped at " << DatasetStatistics::kMinStd
      << " as ACT's get_norm_stats does)\n";
  return out.str();
}

std::string DatasetStatisticsJson(const DatasetStatistics& stats) {
  nlohmann::json json;
  json["episodes"] = stats.episodes;
  json["ticks"] = stats.ticks;
  json["qpos_mean"] = stats.qpos.mean;
  json["qpos_std"] = stats.qpos.std;
  json["qpos_min"] = stats.qpos.min;
  json["qpos_max"] = stats.qpos.max;
  json["action_mean"] = stats.action.mean;
  json["action_std"] = stats.action.std;
  json["action_min"] = stats.action.min;
  json["action_max"] = stats.action.max;
  return json.dump(2);
}

std::vector<VerifyIssue> ActLoaderWarnings(const std::string& dir,
                                           const std::vector<EpisodeSummary>& episodes) {
  std::vector<VerifyIssue> warnings;
  const auto warn = [&](const std::string& path, const std::string& problem) {
    warnings.push_back({path, problem, false});
  };
  // Names ACT's constants.py gives its sim and real tasks' cameras.
  static const std::vector<std::string> kActCameraNames = {
      "top",        "angle",          "vis",
      "left_wrist", "right_wrist",    "cam_high",
      "cam_low",    "cam_left_wrist", "cam_right_wrist"};
  int64_t shortest = -1, longest = -1;
  std::vector<std::string> unknown_cameras;
  for (const EpisodeSummary& e : episodes) {
    if (e.partial || !e.open_error.empty()) continue;
    shortest = shortest < 0 ? e.num_ticks : std::min(shortest, e.num_ticks);
    longest = std::max(longest, e.num_ticks);
    if (e.layout.storage == ImageStorage::kJpeg) {
      warn(e.path, e.layout.jpeg_colour == JpegColour::kAloha
                       ? "JPEG storage: ACT's act/utils.py reads raw images only; act-plus-plus "
                         "and ALOHA's loaders decode it (compress = True, ALOHA's colours)"
                       : "JPEG storage in standard colours: ACT's act/utils.py cannot read it, "
                         "and act-plus-plus (cv2.imdecode) gets red and blue swapped; record "
                         "with --jpeg-colour aloha");
    }
    for (const std::string& camera : e.layout.camera_names) {
      if (std::find(kActCameraNames.begin(), kActCameraNames.end(), camera) ==
              kActCameraNames.end() &&
          std::find(unknown_cameras.begin(), unknown_cameras.end(), camera) ==
              unknown_cameras.end()) {
        unknown_cameras.push_back(camera);
      }
    }
  }
  if (shortest >= 0 && shortest != longest) {
    warn(dir, "episodes have " + std::to_string(shortest) + " to " + std::to_string(longest) +
                  " ticks: ACT's act/utils.py stacks every episode (get_norm_stats) and needs "
                  "one length; msact-policy train takes any");
  }
  for (const std::string& camera : unknown_cameras) {
    warn(dir, "camera '" + camera +
                  "' is not a name ACT's task configurations use: list it in "
                  "the task's camera_names (act/constants.py)");
  }
  return warnings;
}

}  // namespace msact::recorder
