#include "services/policy/model/model_config.h"

#include <algorithm>
#include <set>

#include <nlohmann/json.hpp>

namespace msact::policy {
namespace {

using nlohmann::json;

void Require(bool condition, const std::string& what) {
  if (!condition) throw PolicyConfigError("invalid model config: " + what);
}

// Reads a JSON object's keys and remembers which it read, so that a key no field has (a typo
// such as "attention_target_strid") is an error rather than a setting silently left at its
// default.
class FieldReader {
 public:
  explicit FieldReader(const json& j) : j_(j) {
    if (!j.is_object()) throw PolicyConfigError("model config JSON must be an object");
  }
  bool Has(const char* key) {
    read_.insert(key);
    return j_.contains(key);
  }
  template <typename T>
  void ReadIfPresent(const char* key, T* value) {
    if (Has(key)) *value = j_.at(key).get<T>();
  }
  void RejectUnknownKeys() const {
    for (const auto& item : j_.items()) {
      if (read_.count(item.key()) == 0) {
        throw PolicyConfigError("model config: unknown key '" + item.key() + "'");
      }
    }
  }

 private:
  const json& j_;
  std::set<std::string> read_;
};

}  // namespace

std::string ToString(Variant variant) {
  switch (variant) {
    case Variant::kAct:
      return "act";
    case Variant::kSa:
      return "sa";
    case Variant::kMsact:
      return "msact";
  }
  throw PolicyConfigError("unknown variant");
}

Variant ParseVariant(const std::string& name) {
  for (Variant v : {Variant::kAct, Variant::kSa, Variant::kMsact}) {
    if (ToString(v) == name) return v;
  }
  throw PolicyConfigError("unknown variant '" + name + "' (expected act, sa or msact)");
}

std::string ToString(QueryResize mode) {
  return mode == QueryResize::kBilinear ? "bilinear" : "nearest";
}

QueryResize ParseQueryResize(const std::string& name) {
  if (name == "bilinear") return QueryResize::kBilinear;
  if (name == "nearest") return QueryResize::kNearest;
  throw PolicyConfigError("unknown query resize mode '" + name + "' (bilinear or nearest)");
}

void Validate(const ModelConfig& c) {
  Require(!c.camera_names.empty(), "camera_names is empty");
  for (const auto& name : c.camera_names) {
    Require(!name.empty(), "empty camera name");
    Require(std::count(c.camera_names.begin(), c.camera_names.end(), name) == 1,
            "camera '" + name + "' listed twice");
  }
  if (c.variant != Variant::kAct) {
    Require(!c.attention_camera_names.empty(),
            "variant " + ToString(c.variant) + " needs at least one attention camera");
  }
  for (const auto& name : c.attention_camera_names) {
    Require(std::count(c.camera_names.begin(), c.camera_names.end(), name) == 1,
            "attention camera '" + name + "' is not among camera_names");
    Require(std::count(c.attention_camera_names.begin(), c.attention_camera_names.end(), name) == 1,
            "attention camera '" + name + "' listed twice");
  }
  Require(c.image_height_px >= 32 && c.image_width_px >= 32, "image size below 32x32 px");
  Require(c.num_joints > 0, "num_joints must be positive");
  Require(c.backbone_base_channels > 0, "backbone_base_channels must be positive");
  Require(c.hidden_dim > 0 && c.hidden_dim % 4 == 0,
          "hidden_dim must be a positive multiple of 4 (2D sine embedding)");
  Require(c.num_heads > 0 && c.hidden_dim % c.num_heads == 0,
          "hidden_dim must be a multiple of num_heads");
  Require(c.feedforward_dim > 0, "feedforward_dim must be positive");
  Require(c.num_encoder_layers > 0 && c.num_decoder_layers > 0, "layer counts must be positive");
  Require(c.dropout >= 0.0 && c.dropout < 1.0, "dropout must be in [0, 1)");
  Require(c.chunk_size > 0, "chunk_size must be positive");
  Require(c.latent_dim > 0, "latent_dim must be positive");
  Require(c.num_points > 0, "num_points must be positive");
  Require(c.attention_image_height_px >= 2 && c.attention_image_width_px >= 2,
          "attention image must be at least 2x2 px");
  Require(c.attention_stage_channels.size() == 3, "attention_stage_channels needs 3 entries");
  for (int ch : c.attention_stage_channels) Require(ch > 0, "attention stage channels <= 0");
  Require(c.attention_stage_stride == 1 || c.attention_stage_stride == 2,
          "attention_stage_stride must be 1 or 2");
  const int shrink = c.attention_stage_stride * c.attention_stage_stride * c.attention_stage_stride;
  Require(c.attention_image_height_px >= 2 * shrink && c.attention_image_width_px >= 2 * shrink,
          "attention image too small for three stages of stride " +
              std::to_string(c.attention_stage_stride));
  Require(c.softmax_temperature > 0.0, "softmax_temperature must be positive");
  Require(c.kl_weight >= 0.0 && c.attention_loss_weight >= 0.0, "loss weights must be >= 0");
  Require(c.attention_target_stride >= 1 && c.attention_target_stride <= c.chunk_size,
          "attention_target_stride must be in [1, chunk_size]");
}

std::string ToJson(const ModelConfig& c) {
  json j;
  j["variant"] = ToString(c.variant);
  j["camera_names"] = c.camera_names;
  j["attention_camera_names"] = c.attention_camera_names;
  j["image_height_px"] = c.image_height_px;
  j["image_width_px"] = c.image_width_px;
  j["num_joints"] = c.num_joints;
  j["backbone_base_channels"] = c.backbone_base_channels;
  j["hidden_dim"] = c.hidden_dim;
  j["num_heads"] = c.num_heads;
  j["feedforward_dim"] = c.feedforward_dim;
  j["num_encoder_layers"] = c.num_encoder_layers;
  j["num_decoder_layers"] = c.num_decoder_layers;
  j["dropout"] = c.dropout;
  j["chunk_size"] = c.chunk_size;
  j["latent_dim"] = c.latent_dim;
  j["num_points"] = c.num_points;
  j["attention_image_height_px"] = c.attention_image_height_px;
  j["attention_image_width_px"] = c.attention_image_width_px;
  j["attention_stage_channels"] = c.attention_stage_channels;
  j["attention_stage_stride"] = c.attention_stage_stride;
  j["query_resize"] = ToString(c.query_resize);
  j["softmax_temperature"] = c.softmax_temperature;
  j["kl_weight"] = c.kl_weight;
  j["attention_loss_weight"] = c.attention_loss_weight;
  j["detach_attention_targets"] = c.detach_attention_targets;
  j["attention_target_stride"] = c.attention_target_stride;
  j["recompute_attention_targets"] = c.recompute_attention_targets;
  return j.dump(2);
}

ModelConfig ModelConfigFromJson(const std::string& json_text) {
  ModelConfig c;
  try {
    const json j = json::parse(json_text);
    FieldReader r(j);
    if (r.Has("variant")) c.variant = ParseVariant(j.at("variant").get<std::string>());
    r.ReadIfPresent("camera_names", &c.camera_names);
    r.ReadIfPresent("attention_camera_names", &c.attention_camera_names);
    r.ReadIfPresent("image_height_px", &c.image_height_px);
    r.ReadIfPresent("image_width_px", &c.image_width_px);
    r.ReadIfPresent("num_joints", &c.num_joints);
    r.ReadIfPresent("backbone_base_channels", &c.backbone_base_channels);
    r.ReadIfPresent("hidden_dim", &c.hidden_dim);
    r.ReadIfPresent("num_heads", &c.num_heads);
    r.ReadIfPresent("feedforward_dim", &c.feedforward_dim);
    r.ReadIfPresent("num_encoder_layers", &c.num_encoder_layers);
    r.ReadIfPresent("num_decoder_layers", &c.num_decoder_layers);
    r.ReadIfPresent("dropout", &c.dropout);
    r.ReadIfPresent("chunk_size", &c.chunk_size);
    r.ReadIfPresent("latent_dim", &c.latent_dim);
    r.ReadIfPresent("num_points", &c.num_points);
    r.ReadIfPresent("attention_image_height_px", &c.attention_image_height_px);
    r.ReadIfPresent("attention_image_width_px", &c.attention_image_width_px);
    r.ReadIfPresent("attention_stage_channels", &c.attention_stage_channels);
    r.ReadIfPresent("attention_stage_stride", &c.attention_stage_stride);
    if (r.Has("query_resize")) {
      c.query_resize = ParseQueryResize(j.at("query_resize").get<std::string>());
    }
    r.ReadIfPresent("softmax_temperature", &c.softmax_temperature);
    r.ReadIfPresent("kl_weight", &c.kl_weight);
    r.ReadIfPresent("attention_loss_weight", &c.attention_loss_weight);
    r.ReadIfPresent("detach_attention_targets", &c.detach_attention_targets);
    r.ReadIfPresent("attention_target_stride", &c.attention_target_stride);
    r.ReadIfPresent("recompute_attention_targets", &c.recompute_attention_targets);
    r.RejectUnknownKeys();
  } catch (const json::exception& e) {
    throw PolicyConfigError(std::string("malformed model config JSON: ") + e.what());
  }
  Validate(c);
  return c;
}

std::string ToJson(const NormStats& s) {
  json j;
  j["qpos_mean"] = s.qpos_mean;
  j["qpos_std"] = s.qpos_std;
  j["action_mean"] = s.action_mean;
  j["action_std"] = s.action_std;
  return j.dump(2);
}

NormStats NormStatsFromJson(const std::string& json_text, int num_joints) {
  NormStats s;
  try {
    const json j = json::parse(json_text);
    s.qpos_mean = j.at("qpos_mean").get<std::vector<float>>();
    s.qpos_std = j.at("qpos_std").get<std::vector<float>>();
    s.action_mean = j.at("action_mean").get<std::vector<float>>();
    s.action_std = j.at("action_std").get<std::vector<float>>();
  } catch (const json::exception& e) {
    throw PolicyConfigError(std::string("malformed normalisation statistics: ") + e.what());
  }
  for (const auto* v : {&s.qpos_mean, &s.qpos_std, &s.action_mean, &s.action_std}) {
    if (static_cast<int>(v->size()) != num_joints) {
      throw PolicyConfigError("normalisation statistics have " + std::to_string(v->size()) +
                              " entries, the model has " + std::to_string(num_joints) + " joints");
    }
  }
  return s;
}

std::vector<std::string> DefaultAttentionCameras(const std::vector<std::string>& camera_names) {
  std::vector<std::string> out;
  for (const char* preferred : {"top", "front"}) {
    if (std::find(camera_names.begin(), camera_names.end(), preferred) != camera_names.end()) {
      out.emplace_back(preferred);
    }
  }
  if (out.empty() && !camera_names.empty()) out.push_back(camera_names.front());
  return out;
}

}  // namespace msact::policy
