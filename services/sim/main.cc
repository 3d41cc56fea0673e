// msact-sim: the MuJoCo ALOHA simulator service (run), scripted demonstrations
// (record-scripted), policy evaluation (eval) and benchmarks (bench).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include "services/arm_control/gate_flags.h"
#include "services/common/atomic_file.h"
#include "services/common/build_info.h"
#include "services/common/exit_codes.h"
#include "services/common/flag_vocabulary.h"
#include "services/common/image_size.h"
#include "services/common/lcm_node.h"
#include "services/common/logging.h"
#include "services/common/progress.h"
#include "services/common/service_options.h"
#include "services/common/shutdown.h"
#include "services/sim/bench.h"
#include "services/sim/episode_trace.h"
#include "services/sim/scripted_recording.h"
#include "services/sim/scripted_teleop.h"
#include "services/sim/sim_service.h"

namespace msact::sim {
namespace {

struct Flags {
  CommonOptions common;
  std::string task = "transfer_cube";
  std::string scene;
  std::vector<std::string> cameras = {"top"};
  int msaa_samples = -1;
  std::string image = "480x640";
  bool jpeg = false;
  std::string mode = "realtime";
  std::string eval_mode = "lockstep";
  int64_t lockstep_timeout_us = 2'000'000;
  uint64_t seed = 0;
  arm_control::CommandGateOptions gate = SimGateDefaults();
  arm_control::GateFlags gate_flags;
  std::string disturbance = "none";
  int episodes = 1;
  int episode_ticks = ScriptedTrajectory::kEpisodeTicks;
  std::string out_dir;
  std::string json_path;
  std::string results_dir;
  std::string trace_dir;
  double wait_for_policy_s = 120;
  int bench_seeds = 50;
  bool control_recorder = false;
};

/// --image as the sim's config takes it.
void ParseImageFlag(const std::string& text, int* height, int* width) {
  try {
    ParseImageSize(text, height, width);
  } catch (const std::invalid_argument& error) {
    throw ConfigError(std::string("--image: ") + error.what());
  }
}

SimServiceConfig ServiceConfig(const Flags& f) {
  SimServiceConfig c;
  c.task = ParseTaskId(f.task);
  c.scene_file = f.scene;
  c.cameras = f.cameras;
  ParseImageFlag(f.image, &c.image_height_px, &c.image_width_px);
  c.msaa_samples = f.msaa_samples;
  c.jpeg = f.jpeg;
  c.mode = ParseStepMode(f.mode);
  c.lockstep_timeout_us = f.lockstep_timeout_us;
  c.seed = f.seed;
  c.gate = f.gate;
  arm_control::ApplyGateFlags(f.gate_flags, &c.gate);
  try {
    c.disturbance = ParseDisturbance(f.disturbance);
  } catch (const std::invalid_argument& error) {
    throw ConfigError(std::string("--disturbance: ") + error.what());
  }
  return c;
}

int Run(const Flags& f) {
  LcmNode node(ResolveLcmUrl(f.common.lcm_url), "msact-sim");
  SimService service(ServiceConfig(f), LoadRobotConfig(f.common), &node, &DefaultClock());
  spdlog::info("running {} in {} mode on {}", f.task, f.mode, node.url());
  service.Run(ShutdownRequested);
  return 0;
}

int RecordScripted(const Flags& f) {
  ScriptedRecordingConfig c;
  c.task = ParseTaskId(f.task);
  c.cameras = f.cameras;
  ParseImageFlag(f.image, &c.image_height_px, &c.image_width_px);
  c.msaa_samples = f.msaa_samples;
  c.storage = f.jpeg ? ImageStorage::kJpeg : ImageStorage::kRaw;
  c.episode_ticks = f.episode_ticks;
  std::filesystem::create_directories(f.out_dir);
  ScriptedRecorder recorder(c, LoadRobotConfig(f.common));
  ProgressBar progress("record-scripted " + f.task, f.episodes, stderr, &DefaultClock(), 2.0);
  int successes = 0;
  for (int i = 0; i < f.episodes && !ShutdownRequested(); ++i) {
    const std::string path = f.out_dir + "/episode_" + std::to_string(i) + ".hdf5";
    const int stage = recorder.Record(f.seed + i, path);
    successes += stage == kMaxRewardStage ? 1 : 0;
    progress.Update(i + 1, std::to_string(successes) + " succeeded");
  }
  progress.Finish(std::to_string(successes) + " succeeded");
  std::printf("scripted %s: %d/%d episodes succeeded (failures flagged scripted_success=0) in %s\n",
              f.task.c_str(), successes, f.episodes, f.out_dir.c_str());
  return 0;
}

int Eval(const Flags& f) {
  SimServiceConfig config = ServiceConfig(f);
  config.mode = ParseStepMode(f.eval_mode);
  if (config.mode == StepMode::kFast) {
    throw ConfigError("eval --mode must be lockstep or realtime (fast waits for no policy)");
  }
  LcmNode node(ResolveLcmUrl(f.common.lcm_url), "msact-sim-eval");
  SimService service(config, LoadRobotConfig(f.common), &node, &DefaultClock());
  spdlog::info("waiting up to {:.0f} s for a policy to answer on {}", f.wait_for_policy_s,
               node.url());
  if (!service.WaitForResponder(static_cast<int64_t>(f.wait_for_policy_s * 1e6),
                                ShutdownRequested)) {
    throw std::runtime_error("no policy answered ALOHA_STATE on " + node.url());
  }
  std::unique_ptr<EpisodeTracer> tracer;
  if (!f.trace_dir.empty()) {
    tracer = std::make_unique<EpisodeTracer>(&node, config.cameras.front());
    service.set_tracer(tracer.get());
  }
  std::vector<EpisodeOutcome> outcomes;
  ProgressBar progress("eval " + f.task, f.episodes, stderr, &DefaultClock(), 2.0);
  if (!f.results_dir.empty()) std::filesystem::create_directories(f.results_dir);
  for (int i = 0; i < f.episodes && !ShutdownRequested(); ++i) {
    const uint64_t seed = f.seed + i;
    const std::filesystem::path kept =
        f.results_dir.empty()
            ? std::filesystem::path()
            : std::filesystem::path(f.results_dir) / ("episode_" + std::to_string(seed) + ".json");
    if (!kept.empty() && std::filesystem::exists(kept)) {
      // An earlier run finished this episode: its result stands (seeded, so rerunning it
      // would give the same episode).
      std::ifstream in(kept);
      outcomes.push_back(EpisodeFromJson(std::string(std::istreambuf_iterator<char>(in), {})));
    } else {
      outcomes.push_back(service.RunEpisode(seed, f.episode_ticks, ShutdownRequested));
      if (ShutdownRequested()) {  // cut short: not a result
        outcomes.pop_back();
        break;
      }
      if (tracer) {
        tracer->WriteEpisode(
            (std::filesystem::path(f.trace_dir) / ("episode_" + std::to_string(seed))).string());
      }
      if (!kept.empty()) {
        WriteFileAtomically(kept, EpisodeToJson(outcomes.back()) + "\n");
      }
    }
    progress.Update(i + 1, "last: stage " + std::to_string(outcomes.back().max_stage));
  }
  progress.Finish();
  if (ShutdownRequested()) {
    throw std::runtime_error("evaluation interrupted after " + std::to_string(outcomes.size()) +
                             " episodes; no report written");
  }
  const EvalReport report = Summarize(config.task, outcomes);
  std::printf("%s", FormatTable(report).c_str());
  if (!f.json_path.empty()) std::ofstream(f.json_path) << ToJson(report) << "\n";
  return 0;
}

}  // namespace
}  // namespace msact::sim

int main(int argc, char** argv) {
  using namespace msact::sim;
  Flags f;
  CLI::App app("msact-sim: MuJoCo ALOHA simulator, scripted demonstrations, evaluation");
  app.require_subcommand(1);
  // What a record of results names (msact-experiment asks each child it runs).
  app.set_version_flag("--version", std::string(msact::BuildCommit()),
                       "print the commit this binary was built from and exit");
  app.fallthrough();  // common flags (--lcm-url, ...) may follow the subcommand
  msact::AddCommonOptions(&app, &f.common);
  auto scene_flags = [&f](CLI::App* cmd) {
    cmd->add_option("--task", f.task, "transfer_cube or insertion")->capture_default_str();
    cmd->add_option("--cameras", f.cameras, "cameras to render: top front left_wrist right_wrist")
        ->delimiter(',')
        ->capture_default_str();
    cmd->add_option("--image", f.image, "image size HEIGHTxWIDTH")
        ->check(msact::ImageSizeCheck())
        ->capture_default_str();
    cmd->add_option("--msaa", f.msaa_samples,
                    "anti-aliasing samples per pixel (default: the scene's; 0 renders ACT's "
                    "scene about 2.5x faster on a CPU)")
        ->check(CLI::Range(0, 16));
    cmd->add_flag("--jpeg", f.jpeg, "JPEG images instead of raw RGB");
    cmd->add_option("--seed", f.seed, "first episode seed")->capture_default_str();
  };
  auto disturbance_flag = [&f](CLI::App* cmd) {
    cmd->add_option("--disturbance", f.disturbance,
                    "what the cameras see besides the task, drawn from each episode's seed: none, "
                    "distractor, tint, low_light, occluder")
        ->capture_default_str();
  };
  CLI::App* run = app.add_subcommand("run", "publish CAMERA_*/ALOHA_STATE, obey ALOHA_COMMAND");
  scene_flags(run);
  disturbance_flag(run);
  run->add_option("--scene", f.scene,
                  "MJCF file to run instead of the built-in scene "
                  "(e.g. ACT's bimanual_viperx_transfer_cube.xml)");
  run->add_option("--mode", f.mode, "realtime, lockstep or fast")->capture_default_str();
  msact::AddDurationOption(run, "--lockstep-timeout", &f.lockstep_timeout_us,
                           "lockstep: hold after waiting this long for the answer");
  msact::arm_control::AddGateFlags(run, &f.gate, &f.gate_flags);
  CLI::App* record = app.add_subcommand("record-scripted", "write scripted ACT-format episodes");
  scene_flags(record);
  record->add_option("--episodes", f.episodes)->capture_default_str();
  record->add_option("--episode-ticks", f.episode_ticks)->capture_default_str();
  record->add_option("--out", f.out_dir, "output directory")->required();
  CLI::App* eval = app.add_subcommand("eval", "evaluate the policy over LCM");
  scene_flags(eval);
  disturbance_flag(eval);
  eval->add_option("--mode", f.eval_mode,
                   "lockstep (each tick waits for its answer) or realtime (50 Hz wall clock; "
                   "unanswered ticks hold the last command)")
      ->capture_default_str();
  eval->add_option("--scene", f.scene, "MJCF file instead of the built-in scene");
  eval->add_option("--episodes", f.episodes)->capture_default_str();
  eval->add_option("--episode-ticks", f.episode_ticks)->capture_default_str();
  eval->add_option("--json", f.json_path, "also write the report as JSON");
  eval->add_option("--results-dir", f.results_dir,
                   "keep each episode's result here (episode_<seed>.json) as it finishes; "
                   "episodes already there are not run again (resuming an evaluation)");
  eval->add_option("--trace-dir", f.trace_dir,
                   "also record each episode for the attention analyses: per tick the stage, "
                   "object and gripper pixels in the first camera, the policy's points and "
                   "modality attention, and frames where stages are reached "
                   "(<dir>/episode_<seed>/trace.json)");
  msact::AddDurationOption(eval, "--wait-for-policy", &f.wait_for_policy_s,
                           "give up when no policy answers within this");
  msact::AddDurationOption(eval, "--lockstep-timeout", &f.lockstep_timeout_us,
                           "lockstep: hold after waiting this long for the answer");
  msact::arm_control::AddGateFlags(eval, &f.gate, &f.gate_flags);
  CLI::App* teleop =
      app.add_subcommand("scripted-teleop", "act as a teleoperator: scripted commands over LCM");
  teleop->add_option("--task", f.task)->capture_default_str();
  teleop->add_option("--episodes", f.episodes)->capture_default_str();
  teleop->add_option("--seed", f.seed)->capture_default_str();
  teleop->add_option("--episode-ticks", f.episode_ticks)->capture_default_str();
  teleop->add_flag("--control-recorder", f.control_recorder,
                   "send RECORDER_CONTROL start/stop around each episode");
  CLI::App* bench = app.add_subcommand("bench", "print physics, rendering and scripted figures");
  bench->add_option("--seeds", f.bench_seeds, "scripted episodes per task (0: none)")
      ->capture_default_str();
  std::vector<std::string> bench_scenes;
  bench
      ->add_option("--scene", bench_scenes,
                   "also measure these MJCF files (e.g. ACT's bimanual_viperx_transfer_cube.xml)")
      ->check(CLI::ExistingFile);
  bench->add_option("--cameras", f.cameras, "cameras rendered each tick")
      ->delimiter(',')
      ->capture_default_str();
  bench->add_option("--image", f.image, "image size HEIGHTxWIDTH")
      ->check(msact::ImageSizeCheck())
      ->capture_default_str();
  bench->add_option("--msaa", f.msaa_samples, "anti-aliasing samples (default: each scene's)")
      ->check(CLI::Range(0, 16));
  if (const auto status = msact::ParseFlags(&app, argc, argv)) return *status;

  return msact::RunMain("msact-sim", [&] {
    msact::SetupLogging("msact-sim", f.common.log_level);
    msact::InstallShutdownHandlers();
    if (*run) return Run(f);
    if (*record) return RecordScripted(f);
    if (*eval) return Eval(f);
    if (*teleop) {
      msact::LcmNode node(msact::ResolveLcmUrl(f.common.lcm_url), "msact-sim-scripted-teleop");
      ScriptedTeleop dut(
          {ParseTaskId(f.task), f.seed, f.episodes, f.episode_ticks, f.control_recorder},
          msact::LoadRobotConfig(f.common), &node);
      return dut.Run(msact::ShutdownRequested);
    }
    BenchConfig bench_config;
    bench_config.scene_files = bench_scenes;
    bench_config.cameras = f.cameras;
    ParseImageFlag(f.image, &bench_config.image_height_px, &bench_config.image_width_px);
    bench_config.scripted_seeds = f.bench_seeds;
    bench_config.msaa_samples = f.msaa_samples;
    return RunBenchmarks(bench_config);
  });
}
