#include "services/experiment/protocol.h"

#include <openssl/evp.h>
#include <toml++/toml.h>

#include "services/common/image_size.h"

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace msact::experiment {
namespace {

namespace fs = std::filesystem;

const std::set<std::string> kModels = {"act", "sa", "msact"};
const std::set<std::string> kTasks = {"transfer_cube", "insertion"};
const std::set<std::string> kPrecisions = {"fp32", "bf16", "fp16"};

/// Reads the keys of one TOML table, checking types and that no unknown key is left over.
class Table {
 public:
  Table(const toml::table& table, std::string context, std::string source)
      : table_(table), context_(std::move(context)), source_(std::move(source)) {}

  template <typename T>
  void Read(const std::string& key, T* value) {
    const toml::node* node = Take(key);
    if (node == nullptr) return;
    if constexpr (std::is_same_v<T, std::string>) {
      if (!node->is_string()) Fail(*node, key, "must be a string");
      *value = *node->value<std::string>();
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!node->is_number()) Fail(*node, key, "must be a number");
      *value = *node->value<double>();
    } else {
      if (!node->is_integer()) Fail(*node, key, "must be an integer");
      const int64_t v = *node->value<int64_t>();
      if (v < 0) Fail(*node, key, "must not be negative");
      *value = static_cast<T>(v);
    }
  }

  void ReadStrings(const std::string& key, std::vector<std::string>* values) {
    const toml::node* node = Take(key);
    if (node == nullptr) return;
    const toml::array* array = node->as_array();
    if (array == nullptr) Fail(*node, key, "must be an array of strings");
    values->clear();
    for (const toml::node& element : *array) {
      if (!element.is_string()) Fail(element, key, "must be an array of strings");
      values->push_back(*element.value<std::string>());
    }
  }

  void ReadIntegers(const std::string& key, std::vector<int64_t>* values) {
    const toml::node* node = Take(key);
    if (node == nullptr) return;
    const toml::array* array = node->as_array();
    if (array == nullptr) Fail(*node, key, "must be an array of integers");
    values->clear();
    for (const toml::node& element : *array) {
      if (!element.is_integer() || *element.value<int64_t>() <= 0) {
        Fail(element, key, "must be an array of positive integers");
      }
      values->push_back(*element.value<int64_t>());
    }
  }

  /// The sub-table `key`, or nullptr.
  const toml::table* Subtable(const std::string& key) {
    const toml::node* node = Take(key);
    if (node == nullptr) return nullptr;
    if (!node->is_table()) Fail(*node, key, "must be a table");
    return node->as_table();
  }

  const toml::array* TableArray(const std::string& key) {
    const toml::node* node = Take(key);
    if (node == nullptr) return nullptr;
    if (!node->is_array_of_tables())
      Fail(*node, key, "must be an array of tables ([[" + key + "]])");
    return node->as_array();
  }

  /// Fails on the first key nobody read (a typo would otherwise be silently ignored).
  void RejectUnknownKeys() const {
    for (const auto& [key, node] : table_) {
      if (taken_.count(std::string(key.str())) == 0)
        Fail(node, std::string(key.str()), "unknown key");
    }
  }

  [[noreturn]] void Fail(const toml::node& node, const std::string& key,
                         const std::string& what) const {
    std::ostringstream message;
    message << source_ << ":" << node.source().begin.line << ": "
            << (context_.empty() ? "" : context_ + ".") << key << ": " << what;
    throw ProtocolError(message.str());
  }

  void Check(bool ok, const std::string& key, const std::string& what) const {
    if (ok) return;
    const toml::node* node = table_.get(key);
    if (node != nullptr) Fail(*node, key, what);
    throw ProtocolError(source_ + ": " + (context_.empty() ? "" : context_ + ".") + key + ": " +
                        what);
  }

 private:
  const toml::node* Take(const std::string& key) {
    taken_.insert(key);
    return table_.get(key);
  }

  const toml::table& table_;
  std::string context_;
  std::string source_;
  std::set<std::string> taken_;
};

bool ValidImage(const std::string& text) {
  int height = 0, width = 0;
  try {
    ParseImageSize(text, &height, &width);
    return true;
  } catch (const std::invalid_argument&) {
    return false;
  }
}

void ReadTraining(Table* t, TrainingSettings* s) {
  t->Read("model_config", &s->model_config);
  t->Read("steps", &s->steps);
  t->Read("batch", &s->batch);
  t->Read("lr", &s->lr);
  t->Read("backbone_lr", &s->backbone_lr);
  t->Read("attention_lr", &s->attention_lr);
  t->Read("weight_decay", &s->weight_decay);
  t->Read("kl_weight", &s->kl_weight);
  t->Read("attention_loss_weight", &s->attention_loss_weight);
  t->Read("seed", &s->seed);
  t->Read("precision", &s->precision);
  t->Read("device", &s->device);
  t->Read("threads", &s->threads);
  t->Read("checkpoint_interval", &s->checkpoint_interval);
  t->Read("validation_interval", &s->validation_interval);
  t->Read("resnet18_weights", &s->resnet18_weights);
}

void CheckTraining(const Table& t, const TrainingSettings& s) {
  t.Check(s.steps > 0, "steps", "must be positive");
  t.Check(s.batch > 0, "batch", "must be positive");
  t.Check(s.threads > 0, "threads", "must be positive");
  t.Check(s.checkpoint_interval > 0, "checkpoint_interval", "must be positive");
  t.Check(s.validation_interval > 0, "validation_interval", "must be positive");
  t.Check(s.lr > 0 && s.backbone_lr >= 0 && s.attention_lr >= 0, "lr",
          "learning rates must be positive");
  t.Check(kPrecisions.count(s.precision) > 0, "precision", "must be fp32, bf16 or fp16");
}

std::string Resolve(const std::string& path, const std::string& base_dir) {
  if (path.empty()) return path;
  const fs::path p(path);
  return (p.is_absolute() ? p : fs::path(base_dir) / p).lexically_normal().string();
}

std::string ReadFileOrThrow(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ProtocolError(what + ": cannot read " + path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

std::string Sha256Hex(const std::string& data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(data.data(), data.size(), digest, &length, EVP_sha256(), nullptr);
  static const char* kHex = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  return hex;
}

Protocol ParseProtocol(const std::string& text, const std::string& source_name,
                       const std::string& base_dir) {
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& error) {
    std::ostringstream message;
    message << source_name << ":" << error.source().begin.line << ": " << error.description();
    throw ProtocolError(message.str());
  }
  Protocol p;
  p.source_path = source_name;
  p.name = fs::path(source_name).stem().string();
  p.lcm_url = "udpm://239.255.76.67:7681?ttl=0";
  Table top(root, "", source_name);
  top.Read("name", &p.name);
  top.Read("output_dir", &p.output_dir);
  top.Read("lcm_url", &p.lcm_url);
  top.ReadStrings("tasks", &p.tasks);
  top.Check(!p.output_dir.empty(), "output_dir", "is required");
  top.Check(!p.tasks.empty(), "tasks", "needs at least one task");
  for (const std::string& task : p.tasks) {
    top.Check(kTasks.count(task) > 0, "tasks", "unknown task '" + task + "'");
  }
  p.output_dir = Resolve(p.output_dir, base_dir);

  if (const toml::table* demos = top.Subtable("demonstrations")) {
    Table t(*demos, "demonstrations", source_name);
    DemonstrationSettings& d = p.demonstrations;
    t.Read("episodes", &d.episodes);
    t.Read("seed", &d.seed);
    t.Read("episode_ticks", &d.episode_ticks);
    t.ReadStrings("cameras", &d.cameras);
    t.Read("image", &d.image);
    t.Check(d.episodes >= 2, "episodes", "needs at least 2 (training holds one out)");
    t.Check(d.episode_ticks > 0, "episode_ticks", "must be positive");
    t.Check(!d.cameras.empty(), "cameras", "needs at least one camera");
    t.Check(ValidImage(d.image), "image", "must be HEIGHTxWIDTH, e.g. 120x160");
    t.RejectUnknownKeys();
  }

  TrainingSettings defaults;
  if (const toml::table* training = top.Subtable("training")) {
    Table t(*training, "training", source_name);
    ReadTraining(&t, &defaults);
    CheckTraining(t, defaults);
    t.RejectUnknownKeys();
  }

  EvaluationSettings& e = p.evaluation;
  if (const toml::table* evaluation = top.Subtable("evaluation")) {
    Table t(*evaluation, "evaluation", source_name);
    t.Read("episodes", &e.episodes);
    t.Read("seed", &e.seed);
    t.Read("episode_ticks", &e.episode_ticks);
    t.Read("mode", &e.mode);
    t.Read("precision", &e.precision);
    t.Read("device", &e.device);
    t.Read("threads", &e.threads);
    t.ReadIntegers("series_steps", &e.series_steps);
    t.Read("series_episodes", &e.series_episodes);
    t.Read("analysis_episodes", &e.analysis_episodes);
    if (const toml::table* conditions = t.Subtable("conditions")) {
      Table c(*conditions, "evaluation.conditions", source_name);
      for (const auto& [key, node] : *conditions) {
        int episodes = 0;
        c.Read(std::string(key.str()), &episodes);
        c.Check(episodes > 0, std::string(key.str()), "episodes must be positive");
        c.Check(key.str() != "clean", "clean", "is the evaluation itself (evaluation.episodes)");
        c.Check(key.str() != "analysis", "analysis",
                "names the traced episodes (analysis_episodes)");
        e.conditions[std::string(key.str())] = episodes;
      }
    }
    t.Check(e.episodes > 0, "episodes", "must be positive");
    t.Check(e.episode_ticks > 0, "episode_ticks", "must be positive");
    t.Check(e.mode == "lockstep" || e.mode == "realtime", "mode", "must be lockstep or realtime");
    t.Check(kPrecisions.count(e.precision) > 0, "precision", "must be fp32, bf16 or fp16");
    t.Check(e.series_episodes > 0, "series_episodes", "must be positive");
    t.Check(e.analysis_episodes <= e.episodes, "analysis_episodes",
            "traces the first clean episodes again: at most evaluation.episodes");
    t.RejectUnknownKeys();
  }

  const toml::array* variants = top.TableArray("variant");
  top.Check(variants != nullptr && !variants->empty(), "variant", "needs at least one [[variant]]");
  std::set<std::string> names;
  for (const toml::node& node : *variants) {
    const toml::table& table = *node.as_table();
    VariantSpec v;
    v.training = defaults;
    Table t(table, "variant", source_name);
    t.Read("name", &v.name);
    t.Check(!v.name.empty(), "name", "every [[variant]] needs a name");
    v.model = v.name;
    t.Read("model", &v.model);
    ReadTraining(&t, &v.training);
    for (const auto& [condition, episodes] : e.conditions) v.conditions.push_back(condition);
    t.ReadStrings("conditions", &v.conditions);
    t.Check(kModels.count(v.model) > 0, "model", "'" + v.model + "' is not act, sa or msact");
    t.Check(names.insert(v.name).second, "name", "'" + v.name + "' is used twice");
    for (const std::string& condition : v.conditions) {
      t.Check(e.conditions.count(condition) > 0, "conditions",
              "'" + condition + "' is not in evaluation.conditions");
    }
    CheckTraining(t, v.training);
    t.RejectUnknownKeys();
    v.training.model_config = Resolve(v.training.model_config, base_dir);
    v.training.resnet18_weights = Resolve(v.training.resnet18_weights, base_dir);
    p.variants.push_back(v);
  }
  top.RejectUnknownKeys();

  p.hash = ProtocolHash(p);
  return p;
}

std::string ProtocolHash(const Protocol& p) {
  std::string all;
  for (const std::string& task : p.tasks) {
    for (const VariantSpec& v : p.variants) {
      all += TrainingIdentity(p, task, v) + "\n";
      for (const auto& [condition, episodes] : p.evaluation.conditions) {
        all += EvaluationIdentity(p, task, v, condition, episodes, -1) + "\n";
      }
      all += EvaluationIdentity(p, task, v, "clean", p.evaluation.episodes, -1) + "\n";
      if (p.evaluation.analysis_episodes > 0) {
        all +=
            EvaluationIdentity(p, task, v, "analysis", p.evaluation.analysis_episodes, -1) + "\n";
      }
      for (int64_t step : p.evaluation.series_steps) {
        all += EvaluationIdentity(p, task, v, "clean", p.evaluation.series_episodes, step) + "\n";
      }
    }
  }
  return Sha256Hex(all);
}

void UsePretrainedBackbone(Protocol* protocol, const std::string& resnet18_weights) {
  for (VariantSpec& v : protocol->variants) {
    v.training.resnet18_weights = fs::absolute(resnet18_weights).lexically_normal().string();
  }
  protocol->hash = ProtocolHash(*protocol);
}

std::string DemonstrationsIdentity(const Protocol& p, const std::string& task) {
  const DemonstrationSettings& d = p.demonstrations;
  std::ostringstream text;
  text << "demonstrations " << task << " episodes " << d.episodes << " seed " << d.seed << " ticks "
       << d.episode_ticks << " image " << d.image << " cameras";
  for (const auto& camera : d.cameras) text << " " << camera;
  return text.str();
}

std::string TrainingIdentity(const Protocol& p, const std::string& task, const VariantSpec& v) {
  const TrainingSettings& s = v.training;
  std::ostringstream text;
  text.precision(17);
  text << DemonstrationsIdentity(p, task) << "; training " << v.name << " model " << v.model
       << " steps " << s.steps << " batch " << s.batch << " lr " << s.lr << " " << s.backbone_lr
       << " " << s.attention_lr << " wd " << s.weight_decay << " kl " << s.kl_weight << " latt "
       << s.attention_loss_weight << " seed " << s.seed << " " << s.precision << " " << s.device
       << " checkpoint " << s.checkpoint_interval << " validation " << s.validation_interval;
  if (!s.model_config.empty()) {
    text << " model_config "
         << Sha256Hex(ReadFileOrThrow(s.model_config, v.name + " model_config"));
  }
  if (!s.resnet18_weights.empty()) text << " resnet18 " << s.resnet18_weights;
  return text.str();
}

std::string EvaluationIdentity(const Protocol& p, const std::string& task, const VariantSpec& v,
                               const std::string& condition, int episodes,
                               int64_t checkpoint_step) {
  const EvaluationSettings& e = p.evaluation;
  std::ostringstream text;
  text << TrainingIdentity(p, task, v) << "; evaluation " << condition << " episodes " << episodes
       << " seed " << e.seed << " ticks " << e.episode_ticks << " " << e.mode << " " << e.precision
       << " " << e.device << " checkpoint "
       << (checkpoint_step < 0 ? std::string("final") : std::to_string(checkpoint_step));
  return text.str();
}

Protocol LoadProtocol(const std::string& path) {
  const std::string text = ReadFileOrThrow(path, "protocol");
  return ParseProtocol(text, path, fs::absolute(path).parent_path().string());
}

const VariantSpec& FindVariant(const Protocol& protocol, const std::string& name) {
  for (const VariantSpec& v : protocol.variants) {
    if (v.name == name) return v;
  }
  throw ProtocolError(protocol.source_path + ": no variant named '" + name + "'");
}

}  // namespace msact::experiment
