#include "services/policy/model/attention_map.h"

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include <algorithm>
#include <cmath>

#include "services/policy/model/spatial_attention.h"

namespace msact::policy {
namespace {

namespace F = torch::nn::functional;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// The key's input channels the kernel handles (RGB: 3).
constexpr int64_t kMaxKeyInputs = 4;

void CheckFactors(const AttentionMapFactors& f) {
  TORCH_CHECK(!f.queries.empty() && f.queries.size() <= 3, "1 to 3 queries, got ",
              f.queries.size());
  TORCH_CHECK(f.has_key() || f.queries.size() == 1, "without a key, one query");
  const torch::Tensor& full = f.has_key() ? f.key_input : f.queries[0];
  TORCH_CHECK(full.dim() == 4 && full.size(2) >= 2 && full.size(3) >= 2,
              "attention map factors must be (N, C, H, W) with H, W >= 2, got ", full.sizes());
  const int64_t channels = f.queries[0].size(1);
  if (f.has_key()) {
    TORCH_CHECK(f.key_weight.defined() && f.key_bias.defined() &&
                    f.key_weight.sizes() == torch::IntArrayRef({channels, full.size(1), 1, 1}) &&
                    f.key_bias.sizes() == torch::IntArrayRef({channels}),
                "the key's 1x1 convolution must be (", channels, ", ", full.size(1), ", 1, 1) + (",
                channels, ")");
    TORCH_CHECK(full.size(1) <= kMaxKeyInputs, "at most ", kMaxKeyInputs, " key input channels");
  }
  for (const auto& q : f.queries) {
    TORCH_CHECK(q.dim() == 4 && q.size(0) == full.size(0) && q.size(1) == channels &&
                    q.size(2) <= full.size(2) && q.size(3) <= full.size(3),
                "query ", q.sizes(), " does not fit the map ", full.sizes());
  }
}

// One output axis of a resampling, as F::interpolate computes it: output index o reads input
// indices i0[o] and i1[o] with weights 1 - w1[o] and w1[o] (bilinear with align_corners, or
// nearest: one input, w1 = 0).
struct AxisTaps {
  std::vector<int64_t> i0, i1;
  std::vector<float> w1;
};

AxisTaps Taps(int64_t in, int64_t out, QueryResize resize) {
  AxisTaps t{std::vector<int64_t>(out), std::vector<int64_t>(out), std::vector<float>(out, 0.f)};
  for (int64_t o = 0; o < out; ++o) {
    if (resize == QueryResize::kBilinear) {
      const float src = static_cast<float>(in - 1) / static_cast<float>(out - 1) * o;
      const int64_t i = std::min(static_cast<int64_t>(src), in - 1);
      t.i0[o] = i;
      t.i1[o] = i + (i < in - 1 ? 1 : 0);
      t.w1[o] = std::clamp(src - static_cast<float>(i), 0.f, 1.f);
    } else {
      const float step = static_cast<float>(in) / static_cast<float>(out);
      t.i0[o] = t.i1[o] = std::min(static_cast<int64_t>(std::floor(o * step)), in - 1);
    }
  }
  return t;
}

// Per-item (frame, channel) access to the factors, and the resampling both ways. Holds raw
// pointers into float32 tensors that outlive it: contiguous queries, and a key input whose
// pixels are evenly strided (channels-first or channels-last).
class MapGeometry {
 public:
  MapGeometry(const torch::Tensor& key_input, const torch::Tensor& key_weight,
              const torch::Tensor& key_bias, const std::vector<torch::Tensor>& queries,
              QueryResize resize, double scale)
      : scale_(static_cast<float>(scale)) {
    const torch::Tensor& full = key_input.defined() ? key_input : queries[0];
    frames_ = full.size(0);
    channels_ = queries[0].size(1);
    height_ = full.size(2);
    width_ = full.size(3);
    if (key_input.defined()) {
      input_ = key_input.data_ptr<float>();
      inputs_ = key_input.size(1);
      frame_stride_ = key_input.stride(0);
      input_stride_ = key_input.stride(1);
      pixel_stride_ = key_input.stride(3);
      TORCH_CHECK(key_input.stride(2) == width_ * pixel_stride_,
                  "the key input's pixels must be evenly strided");
      const torch::Tensor w = key_weight.to(torch::kFloat32).contiguous();
      const torch::Tensor b = key_bias.to(torch::kFloat32).contiguous();
      key_weight_.assign(w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
      key_bias_.assign(b.data_ptr<float>(), b.data_ptr<float>() + b.numel());
    }
    for (const auto& q : queries) {
      AxisTaps cols = Taps(q.size(3), width_, resize);
      Readers readers = ReadersOf(cols, q.size(3));
      stages_.push_back({q.data_ptr<float>(), q.size(2), q.size(3),
                         Taps(q.size(2), height_, resize), std::move(cols), std::move(readers)});
    }
  }

  bool has_key() const { return input_ != nullptr; }
  int64_t inputs() const { return inputs_; }
  int64_t items() const { return frames_ * channels_; }
  int64_t channels() const { return channels_; }
  int64_t height() const { return height_; }
  int64_t width() const { return width_; }
  int64_t pixels() const { return height_ * width_; }
  // Floats of the resampling buffer Map and Backward take: every query's rows at full width.
  int64_t resample_floats() const {
    int64_t n = 0;
    for (const auto& s : stages_) n += s.height * width_;
    return n;
  }

  // qsum = sum_s Resize(query_s), key (with one) and map = scale * key * qsum of one item, each
  // pixels() long. Each query's rows are resampled to full width first (h_s * W gathers), then
  // every output row is a blend of two of them (contiguous, vectorised): 7/8 of a gather a
  // pixel for the three stages, not three.
  void Map(int64_t item, float* __restrict qsum, float* __restrict key, float* __restrict map,
           float* __restrict rows) const {
    for (size_t si = 0; si < stages_.size(); ++si) {
      const Stage& s = stages_[si];
      const float* q = s.data + item * s.height * s.width;
      for (int64_t r = 0; r < s.height; ++r) {
        const float* src = q + r * s.width;
        float* dst = rows + r * width_;
        for (int64_t x = 0; x < width_; ++x) {
          const float left = src[s.cols.i0[x]];
          dst[x] = left + s.cols.w1[x] * (src[s.cols.i1[x]] - left);
        }
      }
      for (int64_t y = 0; y < height_; ++y) {
        const float* top = rows + s.rows.i0[y] * width_;
        const float* bottom = rows + s.rows.i1[y] * width_;
        const float wy = s.rows.w1[y];
        float* out = qsum + y * width_;
        if (si == 0) {
          for (int64_t x = 0; x < width_; ++x) out[x] = top[x] + wy * (bottom[x] - top[x]);
        } else {
          for (int64_t x = 0; x < width_; ++x) out[x] += top[x] + wy * (bottom[x] - top[x]);
        }
      }
      rows += s.height * width_;
    }
    if (has_key()) {
      const int64_t c = item % channels_;
      std::fill(key, key + pixels(), key_bias_[c]);
      for (int64_t j = 0; j < inputs_; ++j) {
        const float* x = input_ + (item / channels_) * frame_stride_ + j * input_stride_;
        const float w = key_weight_[c * inputs_ + j];
        for (int64_t i = 0; i < pixels(); ++i) key[i] += w * x[i * pixel_stride_];
      }
      for (int64_t i = 0; i < pixels(); ++i) map[i] = scale_ * qsum[i] * key[i];
    } else {
      for (int64_t i = 0; i < pixels(); ++i) map[i] = scale_ * qsum[i];
    }
  }

  // The transpose of Map, given d map of one item (overwritten) and the qsum and key Map made:
  // with a key, writes the item's key convolution gradients to key_sums (d bias, then d weight
  // of each input channel) and, with `dkey`, the item's key gradient there; adds to the item's
  // slice of every query gradient (`dqueries`, zero-initialised like the queries).
  void Backward(int64_t item, const float* __restrict qsum, const float* __restrict key,
                float* __restrict dmap, double* __restrict key_sums, float* __restrict dkey,
                const std::vector<float*>& dqueries, float* __restrict rows) const {
    if (has_key()) {
      float* dk = dkey != nullptr ? dkey + item * pixels() : nullptr;
      const float* x = input_ + (item / channels_) * frame_stride_;
      std::fill(key_sums, key_sums + 1 + inputs_, 0.0);
      // In float within a row, in double across rows.
      for (int64_t r = 0; r < height_; ++r) {
        float row_sums[1 + kMaxKeyInputs] = {};
        for (int64_t i = r * width_; i < (r + 1) * width_; ++i) {
          const float d = scale_ * dmap[i];
          const float d_key = d * qsum[i];
          dmap[i] = d * key[i];  // now d qsum
          if (dk != nullptr) dk[i] = d_key;
          row_sums[0] += d_key;
          for (int64_t j = 0; j < inputs_; ++j) {
            row_sums[1 + j] += d_key * x[j * input_stride_ + i * pixel_stride_];
          }
        }
        for (int64_t j = 0; j <= inputs_; ++j) key_sums[j] += row_sums[j];
      }
    } else {
      for (int64_t i = 0; i < pixels(); ++i) dmap[i] *= scale_;
    }
    for (size_t si = 0; si < stages_.size(); ++si) {
      const Stage& s = stages_[si];
      std::fill(rows, rows + s.height * width_, 0.f);
      for (int64_t y = 0; y < height_; ++y) {
        float* top = rows + s.rows.i0[y] * width_;
        float* bottom = rows + s.rows.i1[y] * width_;
        const float wy = s.rows.w1[y];
        const float* d = dmap + y * width_;
        for (int64_t x = 0; x < width_; ++x) top[x] += (1.f - wy) * d[x];
        for (int64_t x = 0; x < width_; ++x) bottom[x] += wy * d[x];
      }
      float* dq = dqueries[si] + item * s.height * s.width;
      for (int64_t r = 0; r < s.height; ++r) {
        const float* src = rows + r * width_;
        float* dst = dq + r * s.width;
        // As a gather over the columns that read each query column: a scatter would chain
        // stores to the same few addresses.
        for (int64_t j = 0; j < s.width; ++j) {
          float sum = 0.f;
          for (int64_t t = s.readers.first[j]; t < s.readers.first[j + 1]; ++t) {
            sum += s.readers.weight[t] * src[s.readers.column[t]];
          }
          dst[j] += sum;
        }
      }
      rows += s.height * width_;
    }
  }

 private:
  // The transpose of a column AxisTaps: query column j is read by output columns
  // column[t] with weight[t], t in [first[j], first[j + 1]).
  struct Readers {
    std::vector<int64_t> first, column;
    std::vector<float> weight;
  };
  static Readers ReadersOf(const AxisTaps& taps, int64_t in) {
    Readers r{std::vector<int64_t>(in + 1, 0), {}, {}};
    std::vector<std::vector<std::pair<int64_t, float>>> per_input(in);
    for (size_t o = 0; o < taps.i0.size(); ++o) {
      per_input[taps.i0[o]].emplace_back(o, 1.f - taps.w1[o]);
      if (taps.w1[o] != 0.f) per_input[taps.i1[o]].emplace_back(o, taps.w1[o]);
    }
    for (int64_t j = 0; j < in; ++j) {
      for (const auto& [column, weight] : per_input[j]) {
        r.column.push_back(column);
        r.weight.push_back(weight);
      }
      r.first[j + 1] = static_cast<int64_t>(r.column.size());
    }
    return r;
  }
  struct Stage {
    const float* data;
    int64_t height, width;
    AxisTaps rows, cols;
    Readers readers;
  };
  const float* input_ = nullptr;
  int64_t inputs_ = 0, frame_stride_ = 0, input_stride_ = 0, pixel_stride_ = 0;
  std::vector<float> key_weight_, key_bias_;  // (C, I), (C)
  float scale_;
  int64_t frames_ = 0, channels_ = 0, height_ = 0, width_ = 0;
  std::vector<Stage> stages_;
};

// One item's buffers: the query sum, the key, the map, the logits (then gradients), the
// resampling.
struct Scratch {
  explicit Scratch(const MapGeometry& g)
      : qsum(g.pixels()),
        key(g.has_key() ? g.pixels() : 0),
        map(g.pixels()),
        logits(g.pixels()),
        rows(g.resample_floats()) {}
  std::vector<float> qsum, key, map, logits, rows;
};

// The settings of one fused pass that are not autograd inputs (norm's weight and bias are).
struct FusedSettings {
  QueryResize resize;
  double scale;
  AttentionMapNorm norm;
};

// The normalisation and 1/T of each channel as one affine map, logits = a * map + b:
// a = weight * invstd / T, b = (bias - mean * weight * invstd) / T.
struct ChannelAffine {
  torch::Tensor mean, invstd, a, b;  // (C) float32
};

ChannelAffine Normalisation(const MapGeometry& g, const AttentionMapNorm& norm,
                            const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t channels = g.channels();
  ChannelAffine affine;
  if (norm.training) {
    // Batch statistics: per item sums (millions of pixels a channel), then per channel.
    std::vector<double> sums(2 * g.items());
    at::parallel_for(0, g.items(), 1, [&](int64_t begin, int64_t end) {
      Scratch s(g);
      for (int64_t item = begin; item < end; ++item) {
        g.Map(item, s.qsum.data(), s.key.data(), s.map.data(), s.rows.data());
        // In float within a row (vectorised), in double across rows and items.
        double sum = 0, sum_sq = 0;
        for (int64_t r = 0; r < g.height(); ++r) {
          const float* m = s.map.data() + r * g.width();
          float row = 0.f, row_sq = 0.f;
          for (int64_t c = 0; c < g.width(); ++c) {
            row += m[c];
            row_sq += m[c] * m[c];
          }
          sum += row;
          sum_sq += row_sq;
        }
        sums[2 * item] = sum;
        sums[2 * item + 1] = sum_sq;
      }
    });
    const double count = static_cast<double>(g.items() / channels * g.pixels());
    std::vector<double> mean(channels), var(channels);
    for (int64_t c = 0; c < channels; ++c) {
      double sum = 0, sum_sq = 0;
      for (int64_t item = c; item < g.items(); item += channels) {
        sum += sums[2 * item];
        sum_sq += sums[2 * item + 1];
      }
      mean[c] = sum / count;
      var[c] = std::max(0.0, sum_sq / count - mean[c] * mean[c]);
    }
    const auto f64 = torch::TensorOptions().dtype(torch::kFloat64);
    const torch::Tensor mean_t = torch::tensor(mean, f64), var_t = torch::tensor(var, f64);
    affine.mean = mean_t.to(torch::kFloat32);
    affine.invstd = (var_t + norm.eps).rsqrt().to(torch::kFloat32);
    // As BatchNorm2d: the running variance is the unbiased one.
    const double m = norm.momentum;
    norm.running_mean.mul_(1 - m).add_(mean_t.to(norm.running_mean.dtype()), m);
    norm.running_var.mul_(1 - m).add_(
        (var_t * (count / std::max(1.0, count - 1))).to(norm.running_var.dtype()), m);
  } else {
    affine.mean = norm.running_mean.to(torch::kFloat32).contiguous();
    affine.invstd = (norm.running_var.to(torch::kFloat32) + norm.eps).rsqrt();
  }
  const double inverse_t = 1.0 / norm.temperature;
  const torch::Tensor scaled = weight.to(torch::kFloat32) * affine.invstd;
  affine.a = (scaled * inverse_t).contiguous();
  affine.b = ((bias.to(torch::kFloat32) - affine.mean * scaled) * inverse_t).contiguous();
  affine.mean = affine.mean.contiguous();
  affine.invstd = affine.invstd.contiguous();
  return affine;
}

// The largest of v[0..n), n > 0, in eight independent lanes (one serial max chain is
// latency-bound).
float MaxOf(const float* v, int64_t n) {
  float lane[8];
  std::fill(lane, lane + 8, v[0]);
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int k = 0; k < 8; ++k) lane[k] = v[i + k] > lane[k] ? v[i + k] : lane[k];
  }
  for (; i < n; ++i) lane[0] = v[i] > lane[0] ? v[i] : lane[0];
  return *std::max_element(lane, lane + 8);
}

// exp(d) for d <= 0, and exactly 0 where float's exp is 0 (d < -103.97): at T = 0.001 almost
// every pixel of a map lies thousands below its maximum, and the branch skips their exp.
constexpr float kExpUnderflow = -104.f;
inline float ExpOrZero(float d) { return d > kExpUnderflow ? std::exp(d) : 0.f; }

// The soft-argmax of one item and what its backward pass needs: with p the softmax of the
// logits over the pixels and m the map, the expected grid coordinate (x, y) in [0, 1] and the
// covariances Cov_p(x, m), Cov_p(y, m).
struct ItemPoint {
  float x, y, cov_x, cov_y;
};

ItemPoint SoftArgmax(const MapGeometry& g, const float* logits, const float* map) {
  const int64_t w = g.width();
  const float top = MaxOf(logits, g.pixels());
  const float to_x = 1.f / static_cast<float>(w - 1);
  const float to_y = 1.f / static_cast<float>(g.height() - 1);
  double sum = 0, sum_x = 0, sum_y = 0, sum_m = 0, sum_xm = 0, sum_ym = 0;
  for (int64_t r = 0; r < g.height(); ++r) {
    const float* l = logits + r * w;
    const float* m = map + r * w;
    float row = 0.f, row_x = 0.f, row_m = 0.f, row_xm = 0.f;
    for (int64_t c = 0; c < w; ++c) {
      const float d = l[c] - top;
      if (!(d > kExpUnderflow)) continue;  // exp(d) = 0: adds nothing (most pixels at T = 0.001)
      const float e = std::exp(d);
      const float x = static_cast<float>(c) * to_x;
      row += e;
      row_x += e * x;
      row_m += e * m[c];
      row_xm += e * x * m[c];
    }
    const double y = static_cast<double>(r) * to_y;
    sum += row;
    sum_x += row_x;
    sum_y += row * y;
    sum_m += row_m;
    sum_xm += row_xm;
    sum_ym += row_m * y;
  }
  const double x = sum_x / sum, y = sum_y / sum, mean_m = sum_m / sum;
  return {static_cast<float>(x), static_cast<float>(y),
          static_cast<float>(sum_xm / sum - x * mean_m),
          static_cast<float>(sum_ym / sum - y * mean_m)};
}

// One item's map (in s.map) and logits (in s.logits) as the forward pass made them.
void ItemLogits(const MapGeometry& g, const ChannelAffine& affine, int64_t item, Scratch& s) {
  g.Map(item, s.qsum.data(), s.key.data(), s.map.data(), s.rows.data());
  const int64_t c = item % g.channels();
  const float a = affine.a.data_ptr<float>()[c], b = affine.b.data_ptr<float>()[c];
  for (int64_t i = 0; i < g.pixels(); ++i) s.logits[i] = a * s.map[i] + b;
}

// Where the queries start among the saved factors: after the key's input, weight and bias.
constexpr size_t kFirstQuery = 3;

class FusedAttentionPointsFunction
    : public torch::autograd::Function<FusedAttentionPointsFunction> {
 public:
  // The key's input, its weight and bias are nullopt for SA.
  static torch::Tensor forward(AutogradContext* ctx,
                               const c10::optional<torch::Tensor>& key_input_arg,
                               const c10::optional<torch::Tensor>& key_weight_arg,
                               const c10::optional<torch::Tensor>& key_bias_arg,
                               torch::TensorList queries_in, const torch::Tensor& weight,
                               const torch::Tensor& bias, const FusedSettings& settings) {
    const torch::Tensor key_input_in = key_input_arg.value_or(torch::Tensor());
    const torch::Tensor key_weight = key_weight_arg.value_or(torch::Tensor());
    const torch::Tensor key_bias = key_bias_arg.value_or(torch::Tensor());
    // Named in profiles (the backward is named after the class).
    RECORD_FUNCTION("msact::FusedAttentionPoints", std::vector<c10::IValue>());
    // Channels-last as it comes (the first stage's convolution keeps that copy anyway).
    const bool evenly_strided =
        key_input_in.defined() &&
        key_input_in.stride(2) == key_input_in.size(3) * key_input_in.stride(3);
    std::vector<torch::Tensor> factors{
        evenly_strided || !key_input_in.defined() ? key_input_in : key_input_in.contiguous(),
        key_weight, key_bias};
    for (const auto& q : queries_in) factors.push_back(q.contiguous());
    const std::vector<torch::Tensor> queries(factors.begin() + kFirstQuery, factors.end());
    const MapGeometry g(factors[0], key_weight, key_bias, queries, settings.resize, settings.scale);
    const ChannelAffine affine = Normalisation(g, settings.norm, weight, bias);

    const auto options = queries[0].options();
    torch::Tensor points = torch::empty({g.items() / g.channels(), g.channels(), 2}, options);
    torch::Tensor covariances = torch::empty({g.items(), 2}, options);
    float* out = points.data_ptr<float>();
    float* cov = covariances.data_ptr<float>();
    at::parallel_for(0, g.items(), 1, [&](int64_t begin, int64_t end) {
      Scratch s(g);
      for (int64_t item = begin; item < end; ++item) {
        ItemLogits(g, affine, item, s);
        const ItemPoint p = SoftArgmax(g, s.logits.data(), s.map.data());
        out[2 * item] = p.x;
        out[2 * item + 1] = p.y;
        cov[2 * item] = p.cov_x;
        cov[2 * item + 1] = p.cov_y;
      }
    });

    ctx->save_for_backward(factors);
    ctx->saved_data["points"] = points.clone();
    ctx->saved_data["covariances"] = covariances;
    ctx->saved_data["mean"] = affine.mean;
    ctx->saved_data["invstd"] = affine.invstd;
    ctx->saved_data["a"] = affine.a;
    ctx->saved_data["b"] = affine.b;
    ctx->saved_data["training"] = settings.norm.training;
    ctx->saved_data["inverse_t"] = 1.0 / settings.norm.temperature;
    ctx->saved_data["scale"] = settings.scale;
    ctx->saved_data["bilinear"] = settings.resize == QueryResize::kBilinear;
    return points;
  }

  // With g = d loss / d logits of an item: x = sum_i p_i x_i gives d x / d logit_i =
  // p_i (x_i - x), so g_i = p_i ((x_i - x) gx + (y_i - y) gy), whose sum over the item is 0
  // and whose sum with the map is gx Cov_p(x, m) + gy Cov_p(y, m) (saved by the forward). These
  // are the two sums BatchNorm's backward needs (with xhat = (m - mean) invstd,
  // sum g xhat = invstd sum g m), so one pass over the items does the whole backward.
  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const std::vector<torch::Tensor> factors = ctx->get_saved_variables();
    const torch::Tensor &key_input = factors[0], &key_weight = factors[1];
    const std::vector<torch::Tensor> queries(factors.begin() + kFirstQuery, factors.end());
    const ChannelAffine affine{ctx->saved_data["mean"].toTensor(),
                               ctx->saved_data["invstd"].toTensor(),
                               ctx->saved_data["a"].toTensor(), ctx->saved_data["b"].toTensor()};
    const bool training = ctx->saved_data["training"].toBool();
    const MapGeometry g(
        key_input, key_weight, factors[2], queries,
        ctx->saved_data["bilinear"].toBool() ? QueryResize::kBilinear : QueryResize::kNearest,
        ctx->saved_data["scale"].toDouble());
    const torch::Tensor points = ctx->saved_data["points"].toTensor();
    const torch::Tensor covariances = ctx->saved_data["covariances"].toTensor();
    const torch::Tensor grad = grad_outputs[0].to(torch::kFloat32).contiguous();
    const float* grad_xy = grad.data_ptr<float>();
    const float* xy = points.data_ptr<float>();
    const float* cov = covariances.data_ptr<float>();
    const float* mean = affine.mean.data_ptr<float>();
    const float* invstd = affine.invstd.data_ptr<float>();
    const float* a = affine.a.data_ptr<float>();
    const int64_t channels = g.channels();

    std::vector<double> grad_xhat_sum(channels, 0.0);
    for (int64_t item = 0; item < g.items(); ++item) {
      const int64_t c = item % channels;
      grad_xhat_sum[c] +=
          static_cast<double>(invstd[c]) *
          (grad_xy[2 * item] * cov[2 * item] + grad_xy[2 * item + 1] * cov[2 * item + 1]);
    }
    const double inverse_t = ctx->saved_data["inverse_t"].toDouble();
    const torch::Tensor grad_weight =
        (torch::tensor(grad_xhat_sum, torch::TensorOptions().dtype(torch::kFloat64)) * inverse_t)
            .to(torch::kFloat32);

    // d loss / d map through the normalisation (batch statistics: through their mean and
    // variance too, of which only the variance's term remains as sum g = 0), then the product
    // and the resampling.
    const double count = static_cast<double>(g.items() / channels * g.pixels());
    // The key itself only where its input needs a gradient (the images the module sees do not).
    const bool grad_input = g.has_key() && ctx->needs_input_grad(0);
    const torch::Tensor grad_key =
        grad_input ? torch::empty({g.items() / channels, channels, g.height(), g.width()},
                                  queries[0].options())
                   : torch::Tensor();
    float* grad_key_data = grad_input ? grad_key.data_ptr<float>() : nullptr;
    const int64_t key_sums_per_item = 1 + g.inputs();
    std::vector<double> key_sums(g.has_key() ? g.items() * key_sums_per_item : 0);
    std::vector<torch::Tensor> grad_queries;
    std::vector<float*> grad_query_data;
    for (const auto& q : queries) {
      grad_queries.push_back(torch::zeros_like(q));
      grad_query_data.push_back(grad_queries.back().data_ptr<float>());
    }
    at::parallel_for(0, g.items(), 1, [&](int64_t begin, int64_t end) {
      Scratch s(g);
      const int64_t w = g.width();
      const float to_x = 1.f / static_cast<float>(w - 1);
      const float to_y = 1.f / static_cast<float>(g.height() - 1);
      for (int64_t item = begin; item < end; ++item) {
        ItemLogits(g, affine, item, s);
        const int64_t c = item % channels;
        float* l = s.logits.data();
        const float top = MaxOf(l, g.pixels());
        float sum = 0.f;
        for (int64_t i = 0; i < g.pixels(); ++i) {
          l[i] = ExpOrZero(l[i] - top);
          sum += l[i];
        }
        const float ac = a[c], mc = mean[c];
        const float x = xy[2 * item], y = xy[2 * item + 1];
        const float gx = grad_xy[2 * item] / sum, gy = grad_xy[2 * item + 1] / sum;
        // d map = a (g - xhat mean(g xhat)), xhat = (m - mean) invstd; eval: a g.
        const float variance_term =
            training ? static_cast<float>(grad_xhat_sum[c] / count) * invstd[c] : 0.f;
        for (int64_t r = 0; r < g.height(); ++r) {
          float* p = l + r * w;
          const float* m = s.map.data() + r * w;
          const float along_y = (static_cast<float>(r) * to_y - y) * gy;
          for (int64_t col = 0; col < w; ++col) {
            const float grad_logit = p[col] * ((static_cast<float>(col) * to_x - x) * gx + along_y);
            p[col] = ac * (grad_logit - (m[col] - mc) * variance_term);
          }
        }
        g.Backward(item, s.qsum.data(), s.key.data(), l,
                   g.has_key() ? key_sums.data() + item * key_sums_per_item : nullptr,
                   grad_key_data, grad_query_data, s.rows.data());
      }
    });

    variable_list grads{torch::Tensor(), torch::Tensor(), torch::Tensor()};
    if (g.has_key()) {
      // d bias and d weight of the key's convolution: per item, then per channel.
      std::vector<double> per_channel(channels * key_sums_per_item, 0.0);
      for (int64_t item = 0; item < g.items(); ++item) {
        for (int64_t j = 0; j < key_sums_per_item; ++j) {
          per_channel[(item % channels) * key_sums_per_item + j] +=
              key_sums[item * key_sums_per_item + j];
        }
      }
      const torch::Tensor sums =
          torch::tensor(per_channel, torch::TensorOptions().dtype(torch::kFloat64))
              .view({channels, key_sums_per_item})
              .to(key_weight.scalar_type());
      grads[1] = sums.slice(1, 1).reshape(key_weight.sizes());
      grads[2] = sums.select(1, 0).contiguous();
      if (grad_input) {
        // d input = key_weight^T d key, channel by channel of each pixel.
        grads[0] = F::conv2d(grad_key, key_weight.to(torch::kFloat32).permute({1, 0, 2, 3}));
      }
    }
    for (auto& gq : grad_queries) grads.push_back(gq);
    grads.push_back(grad_weight);
    grads.push_back(torch::zeros_like(grad_weight));  // bias: sum g = 0
    grads.emplace_back();                             // settings
    return grads;
  }
};

}  // namespace

torch::Tensor ComposeAttentionKey(const AttentionMapFactors& factors) {
  CheckFactors(factors);
  TORCH_CHECK(factors.has_key(), "SA's map has no key");
  return F::conv2d(factors.key_input, factors.key_weight,
                   F::Conv2dFuncOptions().bias(factors.key_bias));
}

torch::Tensor ComposeAttentionMap(const AttentionMapFactors& factors) {
  CheckFactors(factors);
  const torch::Tensor& full = factors.has_key() ? factors.key_input : factors.queries[0];
  const int64_t h = full.size(2), w = full.size(3);
  torch::Tensor query_sum;
  for (const auto& q : factors.queries) {
    torch::Tensor query = q;
    if (q.size(2) != h || q.size(3) != w) {
      auto options = F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w});
      if (factors.resize == QueryResize::kBilinear) {
        options.mode(torch::kBilinear).align_corners(true);
      } else {
        options.mode(torch::kNearest);
      }
      query = F::interpolate(q, options);
    }
    query_sum = query_sum.defined() ? query_sum + query : query;
  }
  // mean_s(Query_s * Key) = Key * (sum_s Query_s) / S: one full-resolution product, not three.
  if (!factors.has_key()) return factors.scale == 1.0 ? query_sum : query_sum * factors.scale;
  return ComposeAttentionKey(factors) * query_sum.mul(factors.scale);
}

torch::Tensor FusedAttentionPoints(const AttentionMapFactors& factors,
                                   const AttentionMapNorm& norm) {
  CheckFactors(factors);
  for (const auto& t : factors.queries) {
    TORCH_CHECK(t.is_cpu() && t.scalar_type() == torch::kFloat32, "CPU float32 queries only");
  }
  TORCH_CHECK(!factors.has_key() || (factors.key_input.is_cpu() &&
                                     factors.key_input.scalar_type() == torch::kFloat32),
              "CPU float32 key input only");
  const auto optional = [](const torch::Tensor& t) {
    return t.defined() ? c10::optional<torch::Tensor>(t) : c10::nullopt;
  };
  return FusedAttentionPointsFunction::apply(
      optional(factors.key_input), optional(factors.key_weight), optional(factors.key_bias),
      torch::TensorList(factors.queries), norm.weight, norm.bias,
      FusedSettings{factors.resize, factors.scale, norm});
}

torch::Tensor ComposedAttentionPoints(const AttentionMapFactors& factors,
                                      const AttentionMapNorm& norm) {
  // BatchNorm2d then the soft-argmax's division by T, with 1/T folded into the normalisation's
  // affine weight and bias: the same values and gradients, one full-resolution pass less.
  const double inverse_t = 1.0 / norm.temperature;
  return ExpectedPixelCoordinates(F::batch_norm(ComposeAttentionMap(factors), norm.running_mean,
                                                norm.running_var,
                                                F::BatchNormFuncOptions()
                                                    .weight(norm.weight * inverse_t)
                                                    .bias(norm.bias * inverse_t)
                                                    .training(norm.training)
                                                    .momentum(norm.momentum)
                                                    .eps(norm.eps)));
}

}  // namespace msact::policy
