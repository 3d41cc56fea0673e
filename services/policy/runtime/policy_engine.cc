#include "services/policy/runtime/policy_engine.h"

#include <torch/torch.h>

#include <chrono>
#include <future>
#include <opencv2/imgproc.hpp>

#include "services/common/image_codec.h"
#include "services/policy/model/checkpoint.h"
#include "services/policy/model/precision.h"

namespace msact::policy {
namespace {

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Decodes or converts one frame to packed RGB8 of exactly width x height.
void FrameToRgb(const image_t& frame, int width, int height, ImageCodec* codec, Image* decoded,
                Image* out) {
  const Image* source = decoded;
  if (frame.pixel_format == image_t::PIXEL_FORMAT_JPEG) {
    codec->DecodeJpeg(frame.data.data(), frame.data.size(), PixelFormat::kRgb8, decoded);
  } else {
    const ImageView view{frame.width, frame.height, static_cast<PixelFormat>(frame.pixel_format),
                         frame.row_stride, frame.data.data()};
    ConvertPixels(view, PixelFormat::kRgb8, decoded);
  }
  if (source->width == width && source->height == height) {
    std::swap(*out, *decoded);
    return;
  }
  if (out->width != width || out->height != height) *out = Image(width, height, PixelFormat::kRgb8);
  const cv::Mat in(source->height, source->width, CV_8UC3,
                   const_cast<uint8_t*>(source->data.data()));
  cv::Mat resized(height, width, CV_8UC3, out->data.data());
  cv::resize(in, resized, resized.size(), 0, 0, cv::INTER_AREA);
}

}  // namespace

struct PolicyEngine::Impl {
  LoadedCheckpoint checkpoint;
  torch::Device device{torch::kCPU};
  std::string device_name;
  Precision precision = Precision::kFloat32;
  std::vector<std::unique_ptr<ImageCodec>> codecs;  // one per camera thread
  std::vector<Image> decoded, resized;
  torch::Tensor host_images;  // (C, H, W, 3) uint8, pinned on CUDA hosts
};

PolicyEngine::PolicyEngine(const PolicyEngineConfig& config) : impl_(std::make_unique<Impl>()) {
  torch::set_num_threads(std::max(1, config.threads));
  impl_->device = torch::Device(config.device);
  impl_->device_name = config.device;
  impl_->precision = ParsePrecision(config.precision);
  impl_->checkpoint = LoadCheckpoint(config.checkpoint_dir, impl_->device);
  impl_->checkpoint.model->eval();
  const ModelConfig& model = impl_->checkpoint.config;
  const size_t cameras = model.camera_names.size();
  for (size_t c = 0; c < cameras; ++c) impl_->codecs.push_back(std::make_unique<ImageCodec>());
  impl_->decoded.resize(cameras);
  impl_->resized.resize(cameras);
  auto options = torch::TensorOptions().dtype(torch::kUInt8);
  impl_->host_images = torch::empty(
      {static_cast<int64_t>(cameras), model.image_height_px, model.image_width_px, 3}, options);
  if (impl_->device.is_cuda()) impl_->host_images = impl_->host_images.pin_memory();
}

PolicyEngine::~PolicyEngine() = default;

InferenceResult PolicyEngine::Infer(const Observation& observation) {
  Impl& impl = *impl_;
  const ModelConfig& config = impl.checkpoint.config;
  const int width = config.image_width_px;
  const int height = config.image_height_px;
  if (observation.frames.size() != config.camera_names.size() ||
      observation.qpos.size() != static_cast<size_t>(config.num_joints)) {
    throw std::invalid_argument("observation does not match the checkpoint's cameras or joints");
  }
  InferenceResult result;
  auto start = std::chrono::steady_clock::now();
  // Cameras decode in parallel; the first on this thread.
  std::vector<std::future<void>> jobs;
  auto decode = [&](size_t c) {
    FrameToRgb(observation.frames[c], width, height, impl.codecs[c].get(), &impl.decoded[c],
               &impl.resized[c]);
  };
  try {
    for (size_t c = 1; c < observation.frames.size(); ++c) {
      jobs.push_back(std::async(std::launch::async, decode, c));
    }
    if (!observation.frames.empty()) decode(0);
    for (auto& job : jobs) job.get();
  } catch (const ImageCodecError& error) {
    for (auto& job : jobs) {
      if (job.valid()) job.wait();
    }
    throw std::invalid_argument(std::string("undecodable frame: ") + error.what());
  }
  result.decode_ms = MsSince(start);

  start = std::chrono::steady_clock::now();
  const size_t frame_bytes = static_cast<size_t>(width) * height * 3;
  for (size_t c = 0; c < impl.resized.size(); ++c) {
    std::memcpy(impl.host_images.data_ptr<uint8_t>() + c * frame_bytes, impl.resized[c].data.data(),
                frame_bytes);
  }
  torch::InferenceMode inference_mode;
  // One copy of every camera to the device, then one to planar (C, 3, H, W) there, the layout
  // the model is trained and benchmarked on; a mere permute would carry the interleaved layout
  // into every convolution (4-camera ACT at 480x640 on CPU: 1.24-1.28 s planar, 1.29-1.44 s
  // interleaved, for a copy of under 1 ms).
  const torch::Tensor images =
      impl.host_images.to(impl.device, /*non_blocking=*/true).permute({0, 3, 1, 2}).contiguous();
  ModelInput input;
  for (int64_t c = 0; c < images.size(0); ++c) input.images.push_back(images[c].unsqueeze(0));
  std::vector<float> qpos(observation.qpos.begin(), observation.qpos.end());
  input.qpos = NormaliseQpos(impl.checkpoint.stats,
                             torch::from_blob(qpos.data(), {1, config.num_joints}).clone())
                   .to(impl.device);
  result.preprocess_ms = MsSince(start);

  start = std::chrono::steady_clock::now();
  ModelOutput output;
  {
    const AutocastScope autocast(impl.precision, impl.device);
    output = impl.checkpoint.model->Forward(input);
  }
  if (impl.device.is_cuda()) torch::cuda::synchronize();
  result.model_ms = MsSince(start);

  start = std::chrono::steady_clock::now();
  const torch::Tensor actions =
      DenormaliseActions(impl.checkpoint.stats, output.actions.to(torch::kFloat32))
          .to(torch::kCPU)
          .to(torch::kDouble)
          .contiguous();
  result.num_steps = static_cast<int>(actions.size(1));
  result.num_joints = static_cast<int>(actions.size(2));
  result.actions.assign(actions.data_ptr<double>(), actions.data_ptr<double>() + actions.numel());
  for (size_t a = 0; a < output.current_points.size(); ++a) {
    const torch::Tensor now =
        output.current_points[a].to(torch::kCPU).to(torch::kFloat32).contiguous();
    const torch::Tensor future =
        output.future_points[a].to(torch::kCPU).to(torch::kFloat32).contiguous();
    result.current_points.emplace_back(now.data_ptr<float>(), now.data_ptr<float>() + now.numel());
    result.future_points.emplace_back(future.data_ptr<float>(),
                                      future.data_ptr<float>() + future.numel());
  }
  if (output.modality_intensity.defined()) {
    const torch::Tensor intensity =
        output.modality_intensity[0].to(torch::kCPU).to(torch::kFloat32).contiguous();
    result.modality_names = ModalityNames(config);
    result.modality_token_counts.assign(output.modality_token_counts.begin(),
                                        output.modality_token_counts.end());
    result.modality_intensity.assign(intensity.data_ptr<float>(),
                                     intensity.data_ptr<float>() + intensity.numel());
  }
  result.post_ms = MsSince(start);
  return result;
}

const std::vector<std::string>& PolicyEngine::camera_names() const {
  return impl_->checkpoint.config.camera_names;
}
const std::vector<std::string>& PolicyEngine::attention_camera_names() const {
  static const std::vector<std::string> kNone;
  const ModelConfig& config = impl_->checkpoint.config;
  return config.num_attention_cameras() > 0 ? config.attention_camera_names : kNone;
}
std::string PolicyEngine::variant() const { return ToString(impl_->checkpoint.config.variant); }
std::string PolicyEngine::device() const { return impl_->device_name; }
int PolicyEngine::chunk_size() const { return impl_->checkpoint.config.chunk_size; }
int PolicyEngine::num_points() const { return impl_->checkpoint.config.num_points; }
int PolicyEngine::num_joints() const { return impl_->checkpoint.config.num_joints; }
int PolicyEngine::image_width_px() const { return impl_->checkpoint.config.image_width_px; }
int PolicyEngine::image_height_px() const { return impl_->checkpoint.config.image_height_px; }

}  // namespace msact::policy
