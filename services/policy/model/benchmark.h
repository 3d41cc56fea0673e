#pragma once

#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "services/policy/model/model_config.h"
#include "services/policy/model/precision.h"

namespace msact::policy {

/// Settings of `msact-policy bench`: times the model on random inputs (weights random; speed
/// does not depend on them). Sizes in pixels; the model otherwise has the paper's defaults.
struct BenchOptions {
  Variant variant = Variant::kMsact;
  int num_cameras = 1;  ///< 1..4: top, front, left_wrist, right_wrist
  int image_height_px = 480;
  int image_width_px = 640;
  std::string device = "cpu";  ///< "cpu", "cuda" or "cuda:N"
  int threads = 2;             ///< torch intra-op threads (CPU)
  int warmup_iterations = 3;
  int iterations = 20;  ///< timed inference forward passes
  int train_batch_size = 8;
  int train_iterations = 2;                   ///< timed training steps (after one warm-up step)
  Precision precision = Precision::kFloat32;  ///< autocast of forward passes and training steps
  /// A ModelConfig JSON (e.g. a checkpoint's or a protocol's model) whose sizes replace the
  /// paper's defaults; variant, cameras and image size still come from the fields above.
  std::string model_config_json;
  /// Times one training batch's assembly from a real dataset [ms] when set (the dataset
  /// pipeline lives in the training library; `msact-policy bench --episodes DIR` passes it).
  std::function<double()> time_batch_ms;
  bool tracking = false;  ///< instead: tracking figure with L_att, detached targets, no L_att
  int tracking_steps = 600;
};

/// Runs the benchmark, printing to `out`: the BLAS libraries loaded, then for ACT and (unless the
/// variant is ACT) the chosen variant, inference p50/p99/mean [ms], the training step time [ms] at
/// the batch size with its breakdown (batch assembly when time_batch_ms is set, forward, backward,
/// optimizer; the attention modules' forward + backward share) and the CPU tensor memory the step
/// allocates (TensorMemoryMeter) [MiB], and the arithmetic of a step and of the attention modules'
/// pass (MacCounter) [GFLOP, GFLOP/s]; on CPU where the attention modules' time goes, by op class,
/// from one profiled pass; then the variant/ACT ratios, the throughput targets (variant/ACT step <=
/// 1.25, step tensor memory <= 4 GiB), each "met" or "short" with its measured cause (for the step
/// ratio: the ratio of the two steps' arithmetic, the floor it cannot go below at ACT's FLOP rate),
/// and the process's peak resident memory. The two models are timed in alternation, pass by pass,
/// and the ratio is the median over back-to-back pairs, so that it holds on a loaded machine. With
/// `tracking`, instead trains a small model on the synthetic scene with L_att, with L_att on
/// detached targets and without L_att, and prints the tracking figure of each (see
/// MeasureTracking). Returns a process exit code; configuration errors throw PolicyConfigError.
/// Sets torch's global thread count. Call from one thread.
int RunBench(const BenchOptions& options, std::ostream& out);

/// The model `variant` the benchmark times: the paper's sizes (or model_config_json's) with
/// options' cameras (top, front, left_wrist, right_wrist: the first num_cameras) and image size.
/// @throws PolicyConfigError.
ModelConfig BenchModelConfig(Variant variant, const BenchOptions& options);

/// Median over i of b[i] / a[i], for timings a[i] and b[i] taken back to back (pass i of two
/// subjects timed in alternation): the ratio of b to a that a drifting machine load leaves
/// intact. Pairs beyond the shorter vector are ignored; 0 when there are none.
double PairedRatio(const std::vector<double>& a, const std::vector<double>& b);

/// The files mapped into this process (from /proc/self/maps) whose names contain one of
/// `name_parts`, comma-separated: e.g. {"blas", "lapack"} gives
/// "/usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3, ..."; "none" when none is.
std::string LoadedLibraries(const std::vector<std::string>& name_parts);

}  // namespace msact::policy
