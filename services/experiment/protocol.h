#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace msact::experiment {

/// Thrown for a protocol file that cannot be used; the message names the file, the line and the
/// key, e.g. "sim_cpu.toml:12: training.steps: must be positive".
class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How the scripted demonstrations of every task are recorded (`msact-sim record-scripted`).
struct DemonstrationSettings {
  int episodes = 50;  ///< per task, the paper's count
  uint64_t seed = 0;  ///< episode i uses seed + i
  int episode_ticks = 400;
  std::vector<std::string> cameras{"top"};
  std::string image = "480x640";  ///< HEIGHTxWIDTH [px], rendered and stored
};

/// Training of one variant (`msact-policy train` flags). `[training]` gives every variant's
/// defaults; a `[[variant]]` table overrides any of them.
struct TrainingSettings {
  std::string model_config;  ///< ModelConfig JSON, absolute after loading; empty: the paper's
  int64_t steps = 100000;
  int batch = 8;
  double lr = 1e-5;
  double backbone_lr = 1e-5;
  double attention_lr = 1e-5;
  double weight_decay = 1e-4;
  double kl_weight = 10;
  double attention_loss_weight = 1;
  uint64_t seed = 0;
  std::string precision = "fp32";
  std::string device = "cpu";
  int threads = 2;
  int64_t checkpoint_interval = 1000;
  int64_t validation_interval = 1000;
  std::string resnet18_weights;  ///< empty: the backbone starts from random weights
};

/// One row of the result tables: a name, the model it trains and how.
struct VariantSpec {
  std::string name;   ///< unique; names its directories, e.g. "msact_no_latt"
  std::string model;  ///< act | sa | msact
  TrainingSettings training;
  /// Disturbance conditions this variant is evaluated under besides "clean" (default: all of
  /// the evaluation's).
  std::vector<std::string> conditions;
};

/// How trained policies are evaluated: `msact-policy serve` + `msact-sim eval` over LCM.
struct EvaluationSettings {
  int episodes = 50;     ///< clean episodes per task and variant
  uint64_t seed = 1000;  ///< episode i uses seed + i (away from the demonstrations' seeds)
  int episode_ticks = 400;
  std::string mode = "lockstep";
  std::string precision = "fp32";  ///< of the served policy
  std::string device = "cpu";
  int threads = 2;
  /// Disturbance condition -> episodes under it (`msact-sim eval --disturbance`).
  std::map<std::string, int> conditions;
  /// Training steps whose checkpoints (checkpoints/step_N) are evaluated clean for the
  /// success-vs-step curve, with series_episodes episodes each. The final model is always
  /// evaluated.
  std::vector<int64_t> series_steps;
  int series_episodes = 10;
  /// Clean episodes per variant recorded for the attention analyses (msact-sim eval
  /// --trace-dir: drift, modality intensity, the attention montage); 0: none.
  int analysis_episodes = 0;
};

/// An experiment: which tasks, demonstrations, variants and evaluations, and where results go.
/// Loaded from a TOML protocol file (config/experiments/*.toml documents every key).
struct Protocol {
  std::string name;         ///< the file's stem
  std::string source_path;  ///< the protocol file
  std::string output_dir;   ///< absolute after loading (relative paths: to the protocol file)
  std::string lcm_url;      ///< the evaluations' private LCM network
  std::vector<std::string> tasks;
  DemonstrationSettings demonstrations;
  std::vector<VariantSpec> variants;
  EvaluationSettings evaluation;
  /// SHA-256 (hex) of every stage's identity (see TrainingIdentity): equal for two protocol
  /// files exactly when every result would be the same.
  std::string hash;
};

/// Parses and checks a protocol file. @throws ProtocolError.
Protocol LoadProtocol(const std::string& path);
/// As LoadProtocol, from text; relative paths resolve against `base_dir`.
Protocol ParseProtocol(const std::string& text, const std::string& source_name,
                       const std::string& base_dir);

/// The settings a stage's results depend on, as text whose SHA-256 the stage stores beside its
/// outputs: a stage whose identity changed cannot reuse them. Each includes the identity of the
/// stage it builds on (evaluation -> training -> demonstrations). The output directory, LCM
/// network and thread counts change no result and are left out; a model_config file counts by
/// its contents.
std::string DemonstrationsIdentity(const Protocol& protocol, const std::string& task);
std::string TrainingIdentity(const Protocol& protocol, const std::string& task,
                             const VariantSpec& variant);
/// checkpoint_step < 0: the final model.
std::string EvaluationIdentity(const Protocol& protocol, const std::string& task,
                               const VariantSpec& variant, const std::string& condition,
                               int episodes, int64_t checkpoint_step);

/// Protocol::hash of a protocol (after changing one in code).
std::string ProtocolHash(const Protocol& protocol);

/// Starts every variant's backbone from torchvision's ImageNet ResNet18 file (the paper's
/// setting; results then go to stages of their own, as the identity changes).
void UsePretrainedBackbone(Protocol* protocol, const std::string& resnet18_weights);

/// Lower-case hex SHA-256 of `data`.
std::string Sha256Hex(const std::string& data);

/// The variant named `name`. @throws ProtocolError when there is none.
const VariantSpec& FindVariant(const Protocol& protocol, const std::string& name);

}  // namespace msact::experiment
