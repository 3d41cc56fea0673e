#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace msact::policy {

/// Thrown when a model or training configuration is inconsistent (unknown variant, attention
/// camera not among the cameras, non-positive sizes, ...). what() names the offending field.
class PolicyConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The three models one implementation builds (see MsactModel):
/// - kAct: ACT (ResNet18 + CVAE transformer), no attention points, no L_att.
/// - kSa: the paper's ablation: single-stage spatial softmax over the last stage of a plain CNN
///   (Ichiwara et al.) in place of MSA; everything else as kMsact.
/// - kMsact: ACT + multistage spatial attention points, point-sequence heads and L_att.
enum class Variant { kAct, kSa, kMsact };

/// "act", "sa" or "msact".
std::string ToString(Variant variant);
/// Inverse of ToString. @throws PolicyConfigError for any other name.
Variant ParseVariant(const std::string& name);

/// How the Query of a coarser MSA stage (stride > 1) is brought to the Key's resolution before
/// the per-channel product. The paper leaves this open. Bilinear interpolation uses
/// align_corners = true, so that a query pixel keeps its normalised (x, y) grid coordinate.
enum class QueryResize { kBilinear, kNearest };
std::string ToString(QueryResize mode);
/// "bilinear" or "nearest". @throws PolicyConfigError otherwise.
QueryResize ParseQueryResize(const std::string& name);

/// Everything that fixes the shape and the loss of an MSACT/ACT/SA model. Serialised into every
/// checkpoint (config.json), so that loading needs no flag that repeats the training setup.
/// Defaults are the paper's / ACT's. Sizes in pixels carry `_px`; images are RGB.
struct ModelConfig {
  Variant variant = Variant::kMsact;
  /// Cameras whose full-resolution image goes through the (shared) ResNet18, in input order.
  std::vector<std::string> camera_names{"top"};
  /// Subset of camera_names that get their own (independent) attention module; ignored (must be
  /// empty or is cleared) for kAct.
  std::vector<std::string> attention_camera_names{"top"};
  int image_height_px = 480;  ///< full-resolution input of every camera
  int image_width_px = 640;
  int num_joints = 14;  ///< length J of the state and action vectors (ACT layout)

  /// Channels of ResNet18's stem; 64 is torchvision's ResNet18 (needed for pretrained weights).
  /// Smaller values give the same architecture, narrower (used by tests).
  int backbone_base_channels = 64;

  int hidden_dim = 512;  ///< transformer width D
  int num_heads = 8;
  int feedforward_dim = 3200;
  int num_encoder_layers = 4;  ///< also the CVAE encoder's depth, as in ACT
  int num_decoder_layers = 7;  ///< output taken from the LAST layer (ACT's code used the first)
  double dropout = 0.1;
  int chunk_size = 100;  ///< K: predicted steps (actions and points)
  int latent_dim = 32;   ///< CVAE latent z

  int num_points = 6;                   ///< N attention points per attention camera
  int attention_image_height_px = 120;  ///< attention modules see the image resized to this
  int attention_image_width_px = 160;
  /// Output channels of the three 3x3 Conv+BN+ReLU stages.
  std::vector<int> attention_stage_channels{32, 64, 128};
  /// Stride of each stage's conv. 2 (default) gives the coarse-to-fine pyramid the paper cites
  /// (FPN); 1 keeps every stage at the key's resolution (as Ichiwara et al.).
  int attention_stage_stride = 2;
  QueryResize query_resize = QueryResize::kBilinear;
  double softmax_temperature = 0.001;  ///< T of the spatial softmax

  double kl_weight = 10.0;  ///< beta
  /// Weight of L_att. 0 trains "without L_att": the future frames' points are then not
  /// computed (and L_att is reported as 0).
  double attention_loss_weight = 1.0;
  /// Whether the points the (weight-shared) MSA extracts from the ground-truth future frames are
  /// a stop-gradient target. The paper leaves this open. false (default): L_att also trains the
  /// MSA through the targets, pulling it towards points whose motion the decoder can predict
  /// from the current frame. On the synthetic scene at the attention learning rate the learning
  /// test uses, both settings track the object (`msact-policy bench --tracking`: correlation
  /// 0.998 with the gradient, 0.993 detached). At a 10x higher attention learning rate the
  /// gradient kept the points on the object in 5 of the 6 seeds tried, while with detached
  /// targets (one seed tried) they lost it by step ~175 (correlation ~0.1); hence the default.
  bool detach_attention_targets = false;
  /// L_att compares the predicted and the re-extracted points at every s-th future step
  /// (0, s, 2s, ... < K), s = attention_target_stride. 1 (default) is the paper's L_att over all
  /// K steps. s > 1 is a cheaper approximation: the attention modules see K / s future frames
  /// per sample (`msact-policy bench` measures the step, `bench --tracking` the points; its
  /// effect on task success: config/experiments/sim_cpu_target_stride.toml).
  int attention_target_stride = 1;
  /// Whether a training step holds the attention modules' activations over the B x K' future
  /// frames of L_att from the forward to the backward (false, default), or extracts the targets
  /// first without them and recomputes them in the backward, after the backbone's and the
  /// transformer's activations are freed (MsactModelImpl::Backward). Exact: the same loss,
  /// gradients and running statistics. Costs one more forward of the attention modules over the
  /// future frames; saves their activations at the step's memory peak. Where the targets carry
  /// no gradient (detach_attention_targets) there is nothing to recompute and it has no effect.
  bool recompute_attention_targets = false;

  int num_attention_cameras() const {
    return variant == Variant::kAct ? 0 : static_cast<int>(attention_camera_names.size());
  }
};

/// Checks every field. @throws PolicyConfigError naming the first bad field.
void Validate(const ModelConfig& config);

/// JSON text of the config (all fields, variant and modes as names).
std::string ToJson(const ModelConfig& config);
/// Parses ToJson's output. Missing fields keep their defaults. @throws PolicyConfigError on
/// malformed JSON, a key no field has, unknown names or an invalid result (Validate).
ModelConfig ModelConfigFromJson(const std::string& json_text);

/// Per-joint normalisation statistics of the training data (ACT: std clipped below at 0.01).
/// Each vector has ModelConfig::num_joints entries; units those of qpos/action.
struct NormStats {
  std::vector<float> qpos_mean, qpos_std, action_mean, action_std;
};
std::string ToJson(const NormStats& stats);
/// @throws PolicyConfigError on malformed JSON or when the four vectors are not all
/// `num_joints` long.
NormStats NormStatsFromJson(const std::string& json_text, int num_joints);

/// The attention cameras a run uses when none are named: "top" and "front" where present
/// (the paper's real rig; the sim has top only), else the first camera.
std::vector<std::string> DefaultAttentionCameras(const std::vector<std::string>& camera_names);

}  // namespace msact::policy
