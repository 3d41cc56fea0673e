#include "services/policy/model/checkpoint.h"

#include <fcntl.h>
#include <stdio.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "services/common/atomic_file.h"

namespace msact::policy {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr char kConfigFile[] = "config.json";
constexpr char kWeightsFile[] = "weights.pt";
constexpr char kNormStatsFile[] = "norm_stats.json";
constexpr char kOptimizerFile[] = "optimizer.pt";
constexpr char kTrainingStateFile[] = "training_state.json";
constexpr char kFormatName[] = "msact-policy-checkpoint";
constexpr int kFormatVersion = 1;

// JSON has no NaN or infinity, which a diverged loss is: those are written as "nan", "inf",
// "-inf" (and null, as earlier checkpoints wrote them, reads back as NaN).
json LossJson(double value) {
  if (std::isfinite(value)) return value;
  return std::isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf");
}

double LossFromJson(const json& value) {
  if (value.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!value.is_string()) return value.get<double>();
  const std::string text = value.get<std::string>();
  if (text == "nan") return std::numeric_limits<double>::quiet_NaN();
  if (text == "inf") return std::numeric_limits<double>::infinity();
  if (text == "-inf") return -std::numeric_limits<double>::infinity();
  throw json::type_error::create(302, "loss '" + text + "' is not a number", &value);
}

std::string ShapeOf(const torch::Tensor& t) {
  std::ostringstream s;
  s << t.sizes();
  return s.str();
}

std::string ReadTextFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError("cannot read " + path.string() + " (missing?)");
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteTextFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw CheckpointError("cannot write " + path.string());
}

void RequireFile(const fs::path& dir, const char* name) {
  if (!fs::is_regular_file(dir / name)) {
    throw CheckpointError("checkpoint " + dir.string() + " lacks " + name);
  }
}

torch::Tensor StatTensor(const std::vector<float>& values, const torch::Tensor& like) {
  return torch::tensor(values, torch::TensorOptions().dtype(torch::kFloat32)).to(like.device());
}

}  // namespace

TensorMap NamedState(torch::nn::Module& module) {
  TensorMap out;
  for (const auto& item : module.named_parameters()) {
    out[item.key()] = item.value().detach().to(torch::kCPU).clone();
  }
  for (const auto& item : module.named_buffers()) {
    out[item.key()] = item.value().detach().to(torch::kCPU).clone();
  }
  return out;
}

void SaveTensorFile(const std::string& path, const TensorMap& tensors) {
  c10::Dict<std::string, torch::Tensor> dict;
  for (const auto& [name, tensor] : tensors) dict.insert(name, tensor);
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw CheckpointError("cannot write " + path);
}

TensorMap LoadTensorFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError("cannot read tensor file " + path + " (missing?)");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  c10::IValue value;
  try {
    value = torch::pickle_load(bytes);
  } catch (const std::exception& e) {
    throw CheckpointError(path + " is not a torch state dict (pickle, zip format): " +
                          std::string(e.what()).substr(0, 300));
  }
  if (!value.isGenericDict()) throw CheckpointError(path + " does not hold a {name: tensor} dict");
  TensorMap out;
  for (const auto& entry : value.toGenericDict()) {
    if (!entry.key().isString() || !entry.value().isTensor()) {
      throw CheckpointError(path + " holds an entry that is not name -> tensor");
    }
    out[entry.key().toStringRef()] = entry.value().toTensor();
  }
  return out;
}

void AssignState(torch::nn::Module& module, const TensorMap& tensors, const std::string& source,
                 const std::function<bool(const std::string&)>& ignore) {
  std::map<std::string, torch::Tensor> targets;
  for (const auto& item : module.named_parameters()) targets[item.key()] = item.value();
  for (const auto& item : module.named_buffers()) targets[item.key()] = item.value();
  for (const auto& [name, tensor] : tensors) {
    if (ignore && ignore(name)) continue;
    if (targets.count(name) == 0) {
      throw CheckpointError(source + ": unexpected tensor '" + name + "' (shape " +
                            ShapeOf(tensor) + ") that the model does not have");
    }
  }
  torch::NoGradGuard no_grad;
  for (auto& [name, target] : targets) {
    const auto it = tensors.find(name);
    if (it == tensors.end()) {
      throw CheckpointError(source + ": lacks tensor '" + name + "' (shape " + ShapeOf(target) +
                            ")");
    }
    if (it->second.sizes() != target.sizes()) {
      throw CheckpointError(source + ": tensor '" + name + "' has shape " + ShapeOf(it->second) +
                            ", the model needs " + ShapeOf(target));
    }
    target.copy_(it->second);
  }
}

void LoadResnet18Weights(const std::string& path, ResNet18Backbone& backbone) {
  const TensorMap tensors = LoadTensorFile(path);
  AssignState(*backbone, tensors, "ResNet18 weights " + path, [](const std::string& name) {
    const std::string suffix = "num_batches_tracked";
    return name.rfind("fc.", 0) == 0 ||
           (name.size() >= suffix.size() &&
            name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0);
  });
}

void SaveCheckpoint(const std::string& dir, MsactModel& model, const NormStats& stats,
                    torch::optim::Optimizer* optimizer, const TrainingState* state) {
  const fs::path final_dir(dir);
  const fs::path partial = final_dir.string() + ".partial";
  std::error_code ec;
  fs::remove_all(partial, ec);
  fs::create_directories(partial, ec);
  if (ec) throw CheckpointError("cannot create " + partial.string() + ": " + ec.message());

  json config;
  config["format"] = kFormatName;
  config["format_version"] = kFormatVersion;
  config["model"] = json::parse(ToJson(model->config()));
  WriteTextFile(partial / kConfigFile, config.dump(2));
  SaveTensorFile((partial / kWeightsFile).string(), NamedState(*model));
  WriteTextFile(partial / kNormStatsFile, ToJson(stats));
  if (optimizer != nullptr) {
    torch::serialize::OutputArchive archive;
    optimizer->save(archive);
    archive.save_to((partial / kOptimizerFile).string());
  }
  if (state != nullptr) {
    json s;
    s["step"] = state->step;
    s["seed"] = state->seed;
    s["run"] = state->run_json.empty() ? json::object() : json::parse(state->run_json);
    if (state->pending_log_steps > 0) {
      const LossValues& sum = state->pending_log_sum;
      s["pending_log"] = {{"steps", state->pending_log_steps},
                          {"total", LossJson(sum.total)},
                          {"reconstruction", LossJson(sum.reconstruction)},
                          {"kl", LossJson(sum.kl)},
                          {"attention", LossJson(sum.attention)}};
    }
    WriteTextFile(partial / kTrainingStateFile, s.dump(2));
  }
  // On disk before it takes the name: a power cut must not leave a checkpoint of empty files.
  for (const auto& file : fs::directory_iterator(partial, ec)) SyncToDisk(file.path());
  SyncToDisk(partial);
  // An existing checkpoint (final/ written again by a resumed run) is swapped with the new one
  // in one step: a kill at any moment leaves a whole checkpoint under the name.
  if (fs::exists(final_dir) &&
      renameat2(AT_FDCWD, partial.c_str(), AT_FDCWD, final_dir.c_str(), RENAME_EXCHANGE) == 0) {
    fs::remove_all(partial, ec);  // now the old one
  } else {
    fs::remove_all(final_dir, ec);  // none there yet, or a file system without RENAME_EXCHANGE
    fs::rename(partial, final_dir, ec);
    if (ec) throw CheckpointError("cannot rename " + partial.string() + ": " + ec.message());
  }
  SyncParentDirectory(final_dir);
}

LoadedCheckpoint LoadCheckpoint(const std::string& dir, torch::Device device,
                                std::optional<Variant> expected_variant) {
  const fs::path root(dir);
  if (!fs::is_directory(root)) throw CheckpointError("checkpoint " + dir + " is not a directory");
  for (const char* name : {kConfigFile, kWeightsFile, kNormStatsFile}) RequireFile(root, name);
  LoadedCheckpoint out;
  try {
    const json config = json::parse(ReadTextFile(root / kConfigFile));
    if (config.value("format", "") != kFormatName) {
      throw CheckpointError(dir + "/config.json is not an msact policy checkpoint");
    }
    if (config.value("format_version", 0) != kFormatVersion) {
      throw CheckpointError(dir + "/config.json has format version " +
                            std::to_string(config.value("format_version", 0)) + ", expected " +
                            std::to_string(kFormatVersion));
    }
    out.config = ModelConfigFromJson(config.at("model").dump());
    out.stats = NormStatsFromJson(ReadTextFile(root / kNormStatsFile), out.config.num_joints);
  } catch (const json::exception& e) {
    throw CheckpointError(dir + "/config.json is malformed: " + e.what());
  } catch (const PolicyConfigError& e) {
    throw CheckpointError("checkpoint " + dir + ": " + e.what());
  }
  if (expected_variant && *expected_variant != out.config.variant) {
    throw CheckpointError("checkpoint " + dir + " holds variant " + ToString(out.config.variant) +
                          ", expected " + ToString(*expected_variant));
  }
  out.model = MsactModel(out.config);
  AssignState(
      *out.model, LoadTensorFile((root / kWeightsFile).string()),
      "checkpoint " + dir + "/" + kWeightsFile + " (variant " + ToString(out.config.variant) + ")");
  out.model->to(device);
  out.model->eval();
  return out;
}

TrainingState LoadTrainingState(const std::string& dir, torch::optim::Optimizer* optimizer) {
  const fs::path root(dir);
  for (const char* name : {kOptimizerFile, kTrainingStateFile}) RequireFile(root, name);
  TrainingState state;
  try {
    const json s = json::parse(ReadTextFile(root / kTrainingStateFile));
    state.step = s.at("step").get<int64_t>();
    state.seed = s.at("seed").get<uint64_t>();
    state.run_json = s.at("run").dump();
    if (s.contains("pending_log")) {  // absent: written on a --log-interval row
      const json& pending = s.at("pending_log");
      state.pending_log_steps = pending.at("steps").get<int64_t>();
      auto value = [&](const char* key) { return LossFromJson(pending.at(key)); };
      state.pending_log_sum = {value("total"), value("reconstruction"), value("kl"),
                               value("attention")};
    }
  } catch (const json::exception& e) {
    throw CheckpointError(dir + "/" + kTrainingStateFile + " is malformed: " + e.what());
  }
  try {
    torch::serialize::InputArchive archive;
    archive.load_from((root / kOptimizerFile).string());
    optimizer->load(archive);
  } catch (const c10::Error& e) {
    throw CheckpointError(dir + "/" + kOptimizerFile + " does not match the optimizer: " +
                          std::string(e.what_without_backtrace()).substr(0, 300));
  }
  return state;
}

torch::Tensor NormaliseQpos(const NormStats& stats, const torch::Tensor& qpos) {
  return (qpos - StatTensor(stats.qpos_mean, qpos)) / StatTensor(stats.qpos_std, qpos);
}

torch::Tensor DenormaliseActions(const NormStats& stats, const torch::Tensor& actions) {
  return actions * StatTensor(stats.action_std, actions) + StatTensor(stats.action_mean, actions);
}

}  // namespace msact::policy
