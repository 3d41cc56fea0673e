#include "services/policy/train/episode_dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <spdlog/spdlog.h>

#include "services/common/episode_files.h"
#include "services/common/episode_io.h"
#include "services/common/image_codec.h"
#include "services/common/progress.h"
#include "services/common/robot_spec.h"

namespace msact::policy {
namespace {

namespace fs = std::filesystem;

constexpr float kMinStd = 0.01f;  // ACT clips the normalisation std below at this
constexpr int64_t kResizeSliceFrames = 64;

// [MiB] MemAvailable of /proc/meminfo (what can be allocated without swapping); 0 if unknown.
double AvailableMemoryMb() {
  std::ifstream meminfo("/proc/meminfo");
  for (std::string line; std::getline(meminfo, line);) {
    if (line.rfind("MemAvailable:", 0) == 0) return std::stod(line.substr(13)) / 1024;
  }
  return 0;
}

torch::Tensor ToTensor(const std::vector<float>& values, int64_t ticks, int64_t joints) {
  return torch::tensor(values, torch::kFloat32).view({ticks, joints});
}

std::vector<float> ToVector(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous().to(torch::kFloat32);
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

// (3, H, W) uint8 tensor owning a copy of an RGB8 image.
torch::Tensor ImageToTensor(const Image& image) {
  return torch::from_blob(const_cast<uint8_t*>(image.data.data()), {image.height, image.width, 3},
                          torch::kUInt8)
      .permute({2, 0, 1})
      .clone();
}

}  // namespace

struct EpisodeDataset::Episode {
  std::string path;
  std::unique_ptr<EpisodeReader> reader;  // used under hdf5_mutex_ only
  int64_t num_ticks = 0;
  bool sim = false;
  bool jpeg = false;
  torch::Tensor qpos, action;                   // (T, J) raw
  std::vector<torch::Tensor> frames;            // per camera (T, 3, H, W) uint8, when cached
  std::vector<torch::Tensor> attention_frames;  // per attention camera (T, 3, h, w) uint8
};

uint64_t StepSeed(uint64_t seed, int64_t step) {
  uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (static_cast<uint64_t>(step) + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

EpisodeDataset::EpisodeDataset(const std::string& episode_dir, const ModelConfig& model,
                               double validation_fraction, uint64_t split_seed,
                               double frame_cache_budget_mb)
    : model_(model) {
  if (!fs::is_directory(episode_dir)) {
    throw DatasetError("episode directory " + episode_dir + " does not exist");
  }
  // Finished files only: a partial is not training data until repaired.
  std::vector<std::string> files;
  for (const EpisodeFileEntry& entry : ListEpisodeFiles(episode_dir)) {
    if (!entry.partial) files.push_back(entry.path);
  }
  if (files.empty()) throw DatasetError("no episode_*.hdf5 files in " + episode_dir);

  const int64_t joints = model_.num_joints;
  for (const std::string& path : files) {
    auto episode = std::make_unique<Episode>();
    episode->path = path;
    episode->reader = std::make_unique<EpisodeReader>(path);
    const EpisodeLayout& layout = episode->reader->layout();
    for (const auto& camera : model_.camera_names) {
      if (std::find(layout.camera_names.begin(), layout.camera_names.end(), camera) ==
          layout.camera_names.end()) {
        throw DatasetError(path + " has no camera '" + camera + "'");
      }
    }
    if (layout.num_joints != joints) {
      throw DatasetError(path + " has " + std::to_string(layout.num_joints) +
                         " joints, the model " + std::to_string(joints));
    }
    const std::pair<int, int> size{layout.image_height, layout.image_width};
    if (stored_size_.first == 0) stored_size_ = size;
    if (size != stored_size_) throw DatasetError(path + " has another image size than the rest");
    episode->num_ticks = episode->reader->num_ticks();
    if (episode->num_ticks < 1) throw DatasetError(path + " has no ticks");
    if (!episode->reader->complete()) {
      throw DatasetError(path +
                         " is unfinished (its writer never closed it): repair it with "
                         "msact-recorder repair, or move it away");
    }
    episode->sim = episode->reader->metadata().sim;
    episode->jpeg = layout.storage == ImageStorage::kJpeg;
    for (const char* name : {"qpos", "action"}) {
      const std::vector<float> values = episode->reader->ReadJointArray(name);
      for (size_t i = 0; i < values.size(); ++i) {
        if (!std::isfinite(values[i]) || std::abs(values[i]) > aloha::kMaxPlausibleJointValue) {
          throw DatasetError(path + ": /" + (std::string(name) == "qpos" ? "observations/" : "") +
                             name + " holds " + std::to_string(values[i]) + " at tick " +
                             std::to_string(i / joints) + ", joint " + std::to_string(i % joints) +
                             ": not a joint value (msact-dataset verify lists every such file)");
        }
      }
      (std::string(name) == "qpos" ? episode->qpos : episode->action) =
          ToTensor(values, episode->num_ticks, joints);
    }
    episodes_.push_back(std::move(episode));
  }

  // Every frame is decoded once here either way (the attention cameras' for the L_att cache);
  // holding all cameras' decoded frames makes a batch a copy instead of one decode per sample.
  const double frame_mb = 3.0 * model_.image_height_px * model_.image_width_px / (1 << 20);
  const double needed_mb = frame_mb * static_cast<double>(num_ticks() * model_.camera_names.size());
  const double budget_mb =
      frame_cache_budget_mb >= 0 ? frame_cache_budget_mb : AvailableMemoryMb() / 2;
  frames_cached_ = needed_mb <= budget_mb && budget_mb > 0;
  if (frames_cached_) {
    frame_cache_mb_ = needed_mb;
    spdlog::info(
        "holding {} camera(s) x {} frames decoded in RAM at {}x{} ({:.0f} MiB of a "
        "{:.0f} MiB budget)",
        model_.camera_names.size(), num_ticks(), model_.image_height_px, model_.image_width_px,
        needed_mb, budget_mb);
  } else {
    spdlog::warn(
        "the decoded frames would take {:.0f} MiB, more than the {:.0f} MiB frame "
        "cache budget (--frame-cache-mb; default half the available memory): frames "
        "are read and decoded from the files for every sample",
        needed_mb, budget_mb);
  }
  ProgressBar progress("decode frames", static_cast<int64_t>(episodes_.size()));
  for (size_t i = 0; i < episodes_.size(); ++i) {
    Episode& e = *episodes_[i];
    e.attention_frames.resize(model_.num_attention_cameras());
    for (size_t c = 0; c < model_.camera_names.size(); ++c) {
      const std::string& camera = model_.camera_names[c];
      const int a = AttentionIndex(camera);
      if (!frames_cached_ && a < 0) continue;
      std::vector<torch::Tensor> frames;
      for (int64_t t = 0; t < e.num_ticks; ++t) frames.push_back(ReadModelFrame(e, camera, t));
      const torch::Tensor stacked = torch::stack(frames);
      if (frames_cached_) e.frames.push_back(stacked);
      if (a < 0) continue;
      // In slices: resizing converts to float, 4x the bytes of the episode's frames.
      std::vector<torch::Tensor> resized;
      for (int64_t t = 0; t < e.num_ticks; t += kResizeSliceFrames) {
        resized.push_back(ResizeForAttention(
            stacked.slice(0, t, std::min(e.num_ticks, t + kResizeSliceFrames)), model_));
      }
      e.attention_frames[a] = torch::cat(resized);
    }
    progress.Update(static_cast<int64_t>(i + 1));
  }
  progress.Finish();

  std::vector<torch::Tensor> qpos, action;
  for (const auto& e : episodes_) {
    qpos.push_back(e->qpos);
    action.push_back(e->action);
  }
  const torch::Tensor all_qpos = torch::cat(qpos), all_action = torch::cat(action);
  stats_.qpos_mean = ToVector(all_qpos.mean(0));
  stats_.qpos_std = ToVector(all_qpos.std(0).nan_to_num(0.0).clamp_min(kMinStd));
  stats_.action_mean = ToVector(all_action.mean(0));
  stats_.action_std = ToVector(all_action.std(0).nan_to_num(0.0).clamp_min(kMinStd));

  std::vector<size_t> order(episodes_.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::mt19937_64 rng(split_seed);
  std::shuffle(order.begin(), order.end(), rng);
  const size_t num_train = std::max<size_t>(
      1, static_cast<size_t>(std::floor((1.0 - validation_fraction) * order.size())));
  train_.assign(order.begin(), order.begin() + num_train);
  validation_.assign(order.begin() + num_train, order.end());
}

EpisodeDataset::~EpisodeDataset() = default;

int EpisodeDataset::AttentionIndex(const std::string& camera) const {
  for (int a = 0; a < model_.num_attention_cameras(); ++a) {
    if (model_.attention_camera_names[a] == camera) return a;
  }
  return -1;
}

void EpisodeDataset::UseNormStats(const NormStats& stats) {
  for (const auto* v : {&stats.qpos_mean, &stats.qpos_std, &stats.action_mean, &stats.action_std}) {
    if (static_cast<int>(v->size()) != model_.num_joints) {
      throw DatasetError("normalisation statistics do not have one entry per joint");
    }
  }
  stats_ = stats;
}

size_t EpisodeDataset::num_episodes(Split split) const {
  return split == Split::kTrain ? train_.size() : validation_.size();
}

int64_t EpisodeDataset::num_ticks() const {
  int64_t n = 0;
  for (const auto& e : episodes_) n += e->num_ticks;
  return n;
}

torch::Tensor EpisodeDataset::ReadModelFrame(const Episode& episode, const std::string& camera,
                                             int64_t tick) const {
  Image image;
  if (episode.jpeg) {
    std::vector<uint8_t> jpeg;
    {
      std::lock_guard<std::mutex> lock(hdf5_mutex_);
      jpeg = episode.reader->ReadStoredFrame(camera, tick);
    }
    thread_local ImageCodec codec;
    DecodeStoredFrame(episode.reader->layout(), jpeg, &codec, &image);
  } else {
    std::lock_guard<std::mutex> lock(hdf5_mutex_);
    episode.reader->ReadFrame(camera, tick, &image);
  }
  return ResizeImages(ImageToTensor(image), model_.image_height_px, model_.image_width_px);
}

TrainingBatch EpisodeDataset::MakeBatch(Split split, int batch_size, uint64_t sample_seed) const {
  const std::vector<size_t>& pool = split == Split::kTrain ? train_ : validation_;
  if (pool.empty()) throw DatasetError("no episodes in this split");
  std::mt19937_64 rng(sample_seed);
  const int64_t k = model_.chunk_size;
  const torch::Tensor qpos_mean = torch::tensor(stats_.qpos_mean);
  const torch::Tensor qpos_std = torch::tensor(stats_.qpos_std);
  const torch::Tensor action_mean = torch::tensor(stats_.action_mean);
  const torch::Tensor action_std = torch::tensor(stats_.action_std);

  std::vector<torch::Tensor> qpos, actions, is_pad;
  std::vector<std::vector<torch::Tensor>> images(model_.camera_names.size());
  std::vector<std::vector<torch::Tensor>> future(model_.num_attention_cameras());
  for (int b = 0; b < batch_size; ++b) {
    const Episode& e =
        *episodes_[pool[std::uniform_int_distribution<size_t>(0, pool.size() - 1)(rng)]];
    const int64_t t = std::uniform_int_distribution<int64_t>(0, e.num_ticks - 1)(rng);
    for (size_t c = 0; c < model_.camera_names.size(); ++c) {
      images[c].push_back(frames_cached_ ? e.frames[c][t]
                                         : ReadModelFrame(e, model_.camera_names[c], t));
    }
    qpos.push_back((e.qpos[t] - qpos_mean) / qpos_std);
    const int64_t start = e.sim ? t : std::max<int64_t>(0, t - 1);
    const torch::Tensor steps = torch::arange(start, start + k, torch::kLong);
    const torch::Tensor pad = steps >= e.num_ticks;
    const torch::Tensor chunk =
        (e.action.index_select(0, steps.clamp_max(e.num_ticks - 1)) - action_mean) / action_std;
    actions.push_back(torch::where(pad.unsqueeze(1), torch::zeros_like(chunk), chunk));
    is_pad.push_back(pad);
    const torch::Tensor frame_index =
        torch::arange(t, t + k, torch::kLong).clamp_max(e.num_ticks - 1);
    for (int a = 0; a < model_.num_attention_cameras(); ++a) {
      future[a].push_back(e.attention_frames[a].index_select(0, frame_index));
    }
  }
  TrainingBatch batch;
  batch.input.qpos = torch::stack(qpos);
  for (auto& per_camera : images) batch.input.images.push_back(torch::stack(per_camera));
  batch.targets.actions = torch::stack(actions);
  batch.targets.is_pad = torch::stack(is_pad);
  for (auto& frames : future) batch.targets.future_frames.push_back(torch::stack(frames));
  return batch;
}

BatchPrefetcher::BatchPrefetcher(const EpisodeDataset* dataset, int batch_size, uint64_t seed,
                                 int64_t first_step, int num_threads, int queue_depth)
    : dataset_(dataset),
      batch_size_(batch_size),
      seed_(seed),
      queue_depth_(std::max(1, queue_depth)),
      next_to_build_(first_step),
      next_to_take_(first_step) {
  for (int i = 0; i < std::max(1, num_threads); ++i) threads_.emplace_back([this] { Work(); });
}

BatchPrefetcher::~BatchPrefetcher() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  for (auto& thread : threads_) thread.join();
}

void BatchPrefetcher::Work() {
  while (true) {
    int64_t step = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock,
                    [&] { return stopping_ || next_to_build_ < next_to_take_ + queue_depth_; });
      if (stopping_) return;
      step = next_to_build_++;
    }
    try {
      TrainingBatch batch = dataset_->MakeBatch(Split::kTrain, batch_size_, StepSeed(seed_, step));
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(step, std::move(batch));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
    }
    changed_.notify_all();
  }
}

TrainingBatch BatchPrefetcher::Next() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return error_ != nullptr || ready_.count(next_to_take_) > 0; });
  if (error_) std::rethrow_exception(error_);
  auto node = ready_.extract(next_to_take_++);
  lock.unlock();
  changed_.notify_all();
  return std::move(node.mapped());
}

}  // namespace msact::policy
