#include "services/policy/model/benchmark.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iterator>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <vector>

#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/cuda.h>
#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "services/common/percentile.h"
#include "services/policy/model/host_memory.h"
#include "services/policy/model/mac_counter.h"
#include "services/policy/model/msact_model.h"
#include "services/policy/model/synthetic_scene.h"
#include "services/policy/model/train_step.h"

namespace msact::policy {
namespace {

constexpr const char* kBenchCameras[] = {"top", "front", "left_wrist", "right_wrist"};
constexpr int kMaxBenchCameras = 4;

class Stopwatch {
 public:
  explicit Stopwatch(const torch::Device& device) : device_(device) {}
  void Start() {
    Sync();
    start_ = std::chrono::steady_clock::now();
  }
  double ElapsedMs() {
    Sync();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
        .count();
  }

 private:
  void Sync() {
    if (device_.is_cuda()) torch::cuda::synchronize();
  }
  torch::Device device_;
  std::chrono::steady_clock::time_point start_;
};

ModelInput RandomInput(const ModelConfig& c, int batch, const torch::Device& device) {
  ModelInput input;
  input.qpos = torch::randn({batch, c.num_joints}).to(device);
  for (size_t i = 0; i < c.camera_names.size(); ++i) {
    input.images.push_back(
        torch::randint(0, 256, {batch, 3, c.image_height_px, c.image_width_px}, torch::kUInt8)
            .to(device));
  }
  return input;
}

TrainingTargets RandomTargets(const ModelConfig& c, int batch, const torch::Device& device) {
  TrainingTargets targets;
  targets.actions = torch::randn({batch, c.chunk_size, c.num_joints}).to(device);
  // As in a batch drawn from ACT's 400-tick sim episodes: sample b starts at tick
  // (b + 1/2) * 400 / B, and the steps of its chunk past the episode's end are padding (13% of
  // the steps at K = 100, B = 8).
  constexpr int64_t kEpisodeTicks = 400;
  const torch::Tensor start =
      (torch::arange(batch, torch::kFloat64) + 0.5) * (static_cast<double>(kEpisodeTicks) / batch);
  targets.is_pad = (start.floor().to(torch::kLong).unsqueeze(1) +
                        torch::arange(c.chunk_size, torch::kLong).unsqueeze(0) >=
                    kEpisodeTicks)
                       .to(device);
  for (int a = 0; a < c.num_attention_cameras(); ++a) {
    targets.future_frames.push_back(
        torch::randint(
            0, 256,
            {batch, c.chunk_size, 3, c.attention_image_height_px, c.attention_image_width_px},
            torch::kUInt8)
            .to(device));
  }
  return targets;
}

// One model under test with its inputs. The subjects of a run are timed in alternation, pass by
// pass, so that a change in the machine's load (a build, another job) hits them alike and their
// ratio stays meaningful on a noisy machine.
struct Subject {
  Variant variant = Variant::kAct;
  MsactModel model{nullptr};
  ModelInput input;
  ModelInput train_input;
  TrainingTargets train_targets;
  std::unique_ptr<torch::optim::AdamW> optimizer;
  std::vector<double> forward_ms, train_step_ms;
  std::vector<StepTimings> phases;
  std::vector<double> attention_ms;  // the attention modules' share of a step, timed alone
  // [MiB] CPU tensors (TensorMemoryMeter). The subjects live side by side: a step's peak counts
  // this subject's own tensors only, those it holds between steps (held_mb: model, inputs,
  // gradients, optimizer state) and those the step allocates, as a training process would.
  double held_mb = 0, step_peak_mb = 0, tensors_before_step_mb = 0;
  double attention_peak_mb = 0;  // [MiB] what the attention modules' pass alone allocates
  std::vector<std::pair<std::string, double>> attention_op_ms;  // self time by op, one pass
  double step_gflop = 0, attention_gflop = 0;  // arithmetic of a step, of the attention pass
};

Subject MakeSubject(Variant variant, const BenchOptions& options, const torch::Device& device) {
  const ModelConfig config = BenchModelConfig(variant, options);
  torch::manual_seed(0);
  Subject s;
  s.variant = variant;
  s.model = MsactModel(config);
  s.model->to(device);
  s.input = RandomInput(config, 1, device);
  if (options.train_iterations > 0) {
    s.train_input = RandomInput(config, options.train_batch_size, device);
    s.train_targets = RandomTargets(config, options.train_batch_size, device);
    s.optimizer = MakeOptimizer(s.model, LearningRates{}, 1e-4);
  }
  return s;
}

double TimeForward(Subject& s, Stopwatch& watch, Precision precision) {
  s.model->eval();
  torch::NoGradGuard no_grad;
  const AutocastScope autocast(precision, s.input.qpos.device());
  watch.Start();
  s.model->Forward(s.input);
  return watch.ElapsedMs();
}

double TimeTrainStep(Subject& s, Stopwatch& watch, Precision precision) {
  s.model->train();
  const AutocastScope autocast(precision, s.input.qpos.device());
  s.tensors_before_step_mb = TensorMemoryMeter::CurrentMb();
  TensorMemoryMeter::ResetPeak();
  StepTimings phases;
  watch.Start();
  TrainStep(s.model, *s.optimizer, s.train_input, s.train_targets, &phases);
  const double ms = watch.ElapsedMs();
  s.step_peak_mb =
      std::max(s.step_peak_mb, TensorMemoryMeter::PeakMb() - s.tensors_before_step_mb + s.held_mb);
  s.phases.push_back(phases);
  return ms;
}

// What the attention modules add to a training step: their forward over the current frames and
// the B x K' future frames of L_att (through the targets unless they are detached; once more
// without their graph where they are recomputed) and the backward of that, timed alone on the
// step's inputs.
double TimeAttention(Subject& s, Stopwatch& watch, Precision precision) {
  const ModelConfig& c = s.model->config();
  s.model->train();
  const AutocastScope autocast(precision, s.input.qpos.device());
  const auto& names = c.camera_names;
  const double before_mb = TensorMemoryMeter::CurrentMb();
  TensorMemoryMeter::ResetPeak();
  watch.Start();
  torch::Tensor sum = torch::zeros({}, s.train_input.qpos.options());
  for (int a = 0; a < c.num_attention_cameras(); ++a) {
    const size_t camera = static_cast<size_t>(
        std::find(names.begin(), names.end(), c.attention_camera_names[a]) - names.begin());
    sum = sum + s.model->ExtractPoints(a, s.train_input.images[camera]).sum();
    const torch::Tensor& future = s.train_targets.future_frames[a];
    const torch::Tensor flat = AttentionTargetSteps(c, future).flatten(0, 1);
    if (c.detach_attention_targets || c.recompute_attention_targets) {
      torch::NoGradGuard no_grad;
      s.model->ExtractPoints(a, flat);
    }
    if (!c.detach_attention_targets) {
      sum = sum + s.model->ExtractPoints(a, flat).sum();
    }
  }
  sum.backward();
  s.model->zero_grad();
  const double ms = watch.ElapsedMs();
  s.attention_peak_mb = std::max(s.attention_peak_mb, TensorMemoryMeter::PeakMb() - before_mb);
  return ms;
}

// The class of a profiled op, for the breakdown of where the attention modules' time goes:
// convolutions are compute; the rest move every activation through memory once per op.
std::string OpClass(const std::string& name) {
  // FusedAttentionPoints (attention_map.h), forward and backward.
  if (name.find("FusedAttentionPoints") != std::string::npos) return "fused map + soft-argmax";
  if (name.find("conv") != std::string::npos) return "convolution";  // mkldnn, slow_conv2d, ...
  if (name.find("batch_norm") != std::string::npos) return "batch norm";
  if (name.find("upsample") != std::string::npos) return "resampling";
  if (name.find("softmax") != std::string::npos || name == "aten::mm" || name == "aten::bmm") {
    return "softmax + expectation";
  }
  if (name.rfind("autograd::", 0) == 0) return "autograd";
  return "elementwise + copies";
}

using OpTimes = std::vector<std::pair<std::string, double>>;  // [ms] by name, largest first

OpTimes SortedByTime(const std::map<std::string, double>& us_by_name) {
  OpTimes sorted;
  for (const auto& [name, us] : us_by_name) sorted.emplace_back(name, us / 1000.0);
  std::sort(sorted.begin(), sorted.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  return sorted;
}

// One profiled run of `work` (LibTorch's legacy profiler): the self time [ms] of each op
// (aten::native_batch_norm, ...), largest first. Self time: an op's duration less that of the
// ops it called.
OpTimes OpSelfTimes(const std::function<void()>& work) {
  std::stringstream trace;
  {
    torch::autograd::profiler::RecordProfile profile(trace);
    work();
  }
  struct Event {
    std::string name;
    int64_t tid;
    double start_us, duration_us;
  };
  std::vector<Event> events;
  for (const nlohmann::json& e : nlohmann::json::parse(trace.str())) {
    if (e.value("ph", "") != "X") continue;
    events.push_back(
        {e.value("name", ""), e.value("tid", int64_t{0}), e.value("ts", 0.0), e.value("dur", 0.0)});
  }
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return a.tid != b.tid             ? a.tid < b.tid
           : a.start_us != b.start_us ? a.start_us < b.start_us
                                      : a.duration_us > b.duration_us;
  });
  std::map<std::string, double> by_name_us;
  std::vector<const Event*> open;  // the enclosing ops of the current one, on one thread
  for (const Event& e : events) {
    while (!open.empty() && (open.back()->tid != e.tid ||
                             open.back()->start_us + open.back()->duration_us <= e.start_us)) {
      open.pop_back();
    }
    if (!open.empty()) by_name_us[open.back()->name] -= e.duration_us;
    by_name_us[e.name] += e.duration_us;
    open.push_back(&e);
  }
  return SortedByTime(by_name_us);
}

// `op_ms` summed by OpClass, largest first.
OpTimes ByOpClass(const OpTimes& op_ms) {
  std::map<std::string, double> by_class_us;
  for (const auto& [name, ms] : op_ms) by_class_us[OpClass(name)] += 1000.0 * ms;
  return SortedByTime(by_class_us);
}

// "1250 GFLOP", "237 GFLOP", "0.0234 GFLOP": at least three significant digits, no exponent.
std::string Gflop(double gflop) {
  std::ostringstream text;
  if (gflop >= 100) {
    text << std::fixed << std::setprecision(0) << gflop;
  } else {
    text << std::setprecision(3) << gflop;
  }
  text << " GFLOP";
  return text.str();
}

double Median(const std::vector<double>& values) {
  return values.empty() ? 0 : Percentile(values, 50);
}

double Mean(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  return values.empty() ? 0 : sum / static_cast<double>(values.size());
}

int RunTracking(const BenchOptions& options, std::ostream& out) {
  const Variant variant = options.variant == Variant::kAct ? Variant::kMsact : options.variant;
  const SyntheticSceneConfig scene;
  out << "tracking figure: " << ToString(variant) << ", synthetic scene " << scene.height_px << "x"
      << scene.width_px << ", " << options.tracking_steps << " steps, batch 8, "
      << ToString(options.precision) << "\n";
  const AutocastScope autocast(options.precision, torch::Device(options.device));
  struct Row {
    const char* label;
    double attention_loss_weight;
    bool detach_attention_targets;
    int attention_target_stride;
  };
  for (const Row& row :
       {Row{"with L_att:", 1.0, false, 1}, Row{"with L_att, detached targets:", 1.0, true, 1},
        Row{"with L_att every 4th step:", 1.0, false, 4}, Row{"without L_att:", 0.0, false, 1}}) {
    ModelConfig config = SmallSyntheticModelConfig(variant, scene);
    config.attention_loss_weight = row.attention_loss_weight;
    config.detach_attention_targets = row.detach_attention_targets;
    config.attention_target_stride = std::min(row.attention_target_stride, config.chunk_size);
    const SyntheticTrainingResult r =
        TrainOnSyntheticScene(config, scene, options.tracking_steps, 8, kSyntheticSceneRates, 7);
    out << "  " << std::left << std::setw(30) << row.label << std::fixed << std::setprecision(3)
        << "correlation " << r.tracking.correlation << ", mean error " << r.tracking.mean_error
        << " (point " << r.tracking.best_point << "), L_rec " << r.initial_reconstruction << " -> "
        << r.final_reconstruction << "\n"
        << std::flush;
  }
  return 0;
}

}  // namespace

ModelConfig BenchModelConfig(Variant variant, const BenchOptions& options) {
  ModelConfig c;
  if (!options.model_config_json.empty()) {
    std::ifstream in(options.model_config_json);
    if (!in) throw PolicyConfigError("bench: cannot read " + options.model_config_json);
    c = ModelConfigFromJson(
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()));
  }
  c.variant = variant;
  c.camera_names.assign(kBenchCameras, kBenchCameras + options.num_cameras);
  c.attention_camera_names = DefaultAttentionCameras(c.camera_names);
  c.image_height_px = options.image_height_px;
  c.image_width_px = options.image_width_px;
  Validate(c);
  return c;
}

double PairedRatio(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> ratios;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) ratios.push_back(b[i] / a[i]);
  return ratios.empty() ? 0 : Percentile(ratios, 50);
}

// The files mapped into this process whose names contain one of `name_parts`, or "none".
std::string LoadedLibraries(const std::vector<std::string>& name_parts) {
  std::ifstream maps("/proc/self/maps");
  std::set<std::string> found;
  std::string line;
  while (std::getline(maps, line)) {
    const size_t slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string path = line.substr(slash);
    const std::string file = path.substr(path.rfind('/') + 1);
    for (const std::string& part : name_parts) {
      if (file.find(part) != std::string::npos) found.insert(path);
    }
  }
  std::string out;
  for (const auto& path : found) out += (out.empty() ? "" : ", ") + path;
  return out.empty() ? "none" : out;
}

// The sum of OpSelfTimes' times [ms], of one class or of all (empty `op_class`).
double OpTimeMs(const OpTimes& op_ms, const std::string& op_class = "") {
  double total_ms = 0;
  for (const auto& [name, ms] : op_ms) {
    if (op_class.empty() || OpClass(name) == op_class) total_ms += ms;
  }
  return total_ms;
}

// The training targets of the throughput issue this bench checks: met, or short with the
// measured cause.
void PrintTargets(const std::vector<Subject>& subjects, std::ostream& out) {
  constexpr double kMaxStepRatio = 1.25;
  constexpr double kMaxStepMemoryMb = 4096;
  if (subjects.front().train_step_ms.empty()) return;
  out << std::setprecision(2) << "targets:\n";
  if (subjects.size() == 2) {
    const Subject &act = subjects[0], &variant = subjects[1];
    const double ratio = PairedRatio(act.train_step_ms, variant.train_step_ms);
    out << "  " << ToString(variant.variant) << "/act train step <= " << kMaxStepRatio << ": "
        << ratio;
    if (ratio <= kMaxStepRatio) {
      out << " met\n";
    } else {
      const double attention_share =
          Median(variant.attention_ms) / std::max(1e-9, Median(variant.train_step_ms));
      const double total_ms = OpTimeMs(variant.attention_op_ms);
      const double compute_ms = OpTimeMs(variant.attention_op_ms, "convolution");
      out << " short:";
      if (act.step_gflop > 0 && variant.step_gflop > 0) {
        // The ratio the variant's arithmetic alone sets, were it done at ACT's FLOP rate.
        out << " its step does " << std::setprecision(2) << variant.step_gflop / act.step_gflop
            << "x ACT's arithmetic (" << Gflop(variant.step_gflop) << " vs "
            << Gflop(act.step_gflop) << "), the ratio at ACT's FLOP rate;";
      }
      out << " the attention modules are " << std::setprecision(0) << 100 * attention_share
          << "% of the step";
      if (total_ms > 0) {
        out << ", " << 100 * compute_ms / total_ms << "% of their time in convolutions, "
            << 100 * (1 - compute_ms / total_ms)
            << "% in memory-bound passes over the future frames (fused map, batch norm, copies)";
      }
      out << std::setprecision(2) << "\n";
    }
  }
  out << std::setprecision(0);
  for (const Subject& s : subjects) {
    if (s.step_peak_mb <= 0) continue;
    out << "  " << ToString(s.variant) << " step tensor memory <= " << kMaxStepMemoryMb
        << " MiB: " << s.step_peak_mb << " MiB";
    if (s.step_peak_mb <= kMaxStepMemoryMb) {
      out << " met\n";
    } else if (s.attention_peak_mb > 0) {
      const ModelConfig& c = s.model->config();
      if (c.recompute_attention_targets && !c.detach_attention_targets) {
        // The rest of the step is out of the way: what remains is the pass itself.
        out << " short: the attention modules' recomputed pass over the future frames allocates "
            << s.attention_peak_mb << " MiB beside the " << s.held_mb << " MiB held between steps";
      } else {
        out << " short: the attention modules' pass alone allocates " << s.attention_peak_mb
            << " MiB (their activations over the future frames, kept for the backward)";
        if (subjects.front().step_peak_mb > 0 && &s != &subjects.front()) {
          out << ", beside ACT's step's " << subjects.front().step_peak_mb << " MiB";
        }
        if (!c.detach_attention_targets) {
          out << "; \"recompute_attention_targets\": true in --model-config keeps them out of "
                 "ACT's peak";
        }
      }
      out << "\n";
    } else {
      out << " short: activations of the backbone and transformer kept for the backward\n";
    }
  }
  out << std::setprecision(1);
}

int RunBench(const BenchOptions& options, std::ostream& out) {
  if (options.num_cameras < 1 || options.num_cameras > kMaxBenchCameras) {
    throw PolicyConfigError("bench: --cameras must be 1..4");
  }
  if (options.iterations < 1 || options.warmup_iterations < 0 || options.train_batch_size < 1 ||
      options.train_iterations < 0 || options.threads < 1) {
    throw PolicyConfigError("bench: iteration counts, batch and threads must be positive");
  }
  torch::set_num_threads(options.threads);
  const torch::Device device(options.device);
  if (device.is_cuda() && !torch::cuda::is_available()) {
    throw PolicyConfigError("bench: --device " + options.device + " but CUDA is not available");
  }
  const std::string allocator = LoadedLibraries({"tcmalloc", "jemalloc"});
  out << "BLAS: " << LoadedLibraries({"blas", "mkl", "lapack"}) << "\n"
      << "allocator: " << (allocator == "none" ? "glibc malloc" : allocator) << "\n"
      << "device " << options.device << ", threads " << torch::get_num_threads() << ", precision "
      << ToString(options.precision) << "\n";
  const std::string slow = PrecisionSlowdownWarning(options.precision, device);
  if (!slow.empty()) out << "warning: " << slow << "\n";
  if (options.tracking) return RunTracking(options, out);

  out << "cameras " << options.num_cameras << " at " << options.image_height_px << "x"
      << options.image_width_px << ", " << options.iterations << " forward passes after "
      << options.warmup_iterations << " warm-up, training step at batch "
      << options.train_batch_size << "\n";
  TensorMemoryMeter::Install();
  std::vector<Subject> subjects;
  std::vector<Variant> variants{Variant::kAct};
  if (options.variant != Variant::kAct) variants.push_back(options.variant);
  for (Variant variant : variants) {
    const double before_mb = TensorMemoryMeter::CurrentMb();
    subjects.push_back(MakeSubject(variant, options, device));
    subjects.back().held_mb = TensorMemoryMeter::CurrentMb() - before_mb;
  }
  Stopwatch watch(device);
  const Precision precision = options.precision;
  for (int i = 0; i < options.warmup_iterations; ++i) {
    for (Subject& s : subjects) TimeForward(s, watch, precision);
  }
  for (int i = 0; i < options.iterations; ++i) {
    for (Subject& s : subjects) s.forward_ms.push_back(TimeForward(s, watch, precision));
  }
  std::vector<double> batch_ms;
  if (options.train_iterations > 0) {
    for (Subject& s : subjects) {  // warm-up, which allocates the gradients and optimizer state
      const double before_mb = TensorMemoryMeter::CurrentMb();
      TimeTrainStep(s, watch, precision);
      s.held_mb += TensorMemoryMeter::CurrentMb() - before_mb;
    }
    for (Subject& s : subjects) s.phases.clear();
    for (int i = 0; i < options.train_iterations; ++i) {
      for (Subject& s : subjects) {
        s.train_step_ms.push_back(TimeTrainStep(s, watch, precision));
        if (s.variant != Variant::kAct)
          s.attention_ms.push_back(TimeAttention(s, watch, precision));
      }
      if (options.time_batch_ms) batch_ms.push_back(options.time_batch_ms());
    }
    // The arithmetic of a step and of the attention modules' pass, counted in one more pass
    // each (not timed: the counter observes every op).
    for (Subject& s : subjects) {
      {
        const MacCounter counter;
        TimeTrainStep(s, watch, precision);
        s.step_gflop = 2e-9 * static_cast<double>(counter.macs());
      }
      s.phases.pop_back();
      if (s.variant != Variant::kAct) {
        const MacCounter counter;
        TimeAttention(s, watch, precision);
        s.attention_gflop = 2e-9 * static_cast<double>(counter.macs());
      }
    }
    // Where the attention modules' time goes, from one more pass under the profiler (CPU: the
    // profiler sees CUDA kernels only as their launches).
    for (Subject& s : subjects) {
      if (s.variant != Variant::kAct && !device.is_cuda()) {
        s.attention_op_ms = OpSelfTimes([&] { TimeAttention(s, watch, precision); });
      }
    }
  }
  out << std::fixed << std::setprecision(1);
  for (const Subject& s : subjects) {
    out << std::left << std::setw(6) << ToString(s.variant) << std::right << " forward p50 "
        << Percentile(s.forward_ms, 50) << " ms, p99 " << Percentile(s.forward_ms, 99)
        << " ms, mean " << Mean(s.forward_ms) << " ms";
    if (!s.train_step_ms.empty()) {
      const double step_ms = Median(s.train_step_ms);
      std::vector<double> forward, backward, optimizer;
      for (const StepTimings& p : s.phases) {
        forward.push_back(p.forward_ms);
        backward.push_back(p.backward_ms);
        optimizer.push_back(p.optimizer_ms);
      }
      out << "; train step " << step_ms << " ms (" << std::setprecision(3) << 1000.0 / step_ms
          << std::setprecision(1) << " steps/s)\n"
          << "       step: forward " << Median(forward) << " ms, backward " << Median(backward)
          << " ms, optimizer " << Median(optimizer) << " ms";
      if (!s.attention_ms.empty()) {
        out << "; attention modules fwd+bwd " << Median(s.attention_ms) << " ms ("
            << 100.0 * Median(s.attention_ms) / step_ms << "% of the step), allocating "
            << s.attention_peak_mb << " MiB";
      }
      if (s.step_gflop > 0) {
        out << "\n       step arithmetic (convolutions and matrix products): "
            << Gflop(s.step_gflop) << ", " << Gflop(s.step_gflop / (step_ms / 1000.0)) << "/s";
        if (s.attention_gflop > 0) {
          out << "; attention modules " << Gflop(s.attention_gflop) << ", "
              << Gflop(s.attention_gflop / (Median(s.attention_ms) / 1000.0)) << "/s";
        }
      }
      if (!s.attention_op_ms.empty()) {
        const double total_ms = OpTimeMs(s.attention_op_ms);
        out << "\n       attention modules by op (self time of one profiled pass):";
        for (const auto& [name, ms] : ByOpClass(s.attention_op_ms)) {
          out << " " << name << " " << std::setprecision(0) << 100.0 * ms / total_ms << "%"
              << std::setprecision(1);
        }
        out << "\n       largest ops:";
        constexpr size_t kLargestOps = 6;
        for (size_t i = 0; i < std::min(kLargestOps, s.attention_op_ms.size()); ++i) {
          const auto& [name, ms] = s.attention_op_ms[i];
          out << (i == 0 ? " " : ", ") << name << " " << std::setprecision(0)
              << 100.0 * ms / total_ms << "%" << std::setprecision(1);
        }
      }
      if (s.step_peak_mb > 0) {
        out << "\n       step: CPU tensor memory peak " << s.step_peak_mb << " MiB: " << s.held_mb
            << " MiB held between steps (model, batch, gradients, optimizer state), "
            << s.step_peak_mb - s.held_mb
            << " MiB allocated by the step (activations, temporaries)";
      }
    }
    out << "\n";
  }
  if (!batch_ms.empty()) {
    out << "batch assembly from the dataset " << Median(batch_ms) << " ms per batch of "
        << options.train_batch_size << " (built by background threads during the step)\n";
  }
  if (subjects.size() == 2) {
    const Subject &act = subjects[0], &variant = subjects[1];
    out << std::setprecision(3) << ToString(options.variant)
        << "/act ratio (median over back-to-back passes): forward "
        << PairedRatio(act.forward_ms, variant.forward_ms);
    if (!act.train_step_ms.empty()) {
      out << ", train step " << PairedRatio(act.train_step_ms, variant.train_step_ms);
    }
    out << "\n";
  }
  PrintTargets(subjects, out);
  out << "process peak resident memory " << PeakResidentMemoryMb() << " MiB\n";
  return 0;
}

}  // namespace msact::policy
